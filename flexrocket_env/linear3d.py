"""Frozen-time linear models of ``FlexRocket3D-v0`` about its nominal trajectory (python-control).

The 3-D counterpart of :mod:`flexrocket_env.linear`, built the same way (central differences
of the kernel, :func:`flexrocket_env.dynamics.linearize.central_jacobian`, at the nominal
state of a frozen flight time t; C and D from the same differences of the env's sensor model)
and answering the same questions: :func:`linear_model` (frozen-time ``control.StateSpace``
with named states, inputs and outputs), :func:`nominal_trajectory`, and, for either env,
:func:`linear_model_for`.

Nominal trajectory
------------------
The dispersion-off flight of the 3-D env (no wind, no noise, nominal vehicle) along its
pitch program, flown in ``angle`` mode by the planar module's reference PD law on the pitch
axis (``theta2_cmd = -1.0 e + 0.3 omega_3``, e = theta_ref - pitch) and zero yaw command; it
stays in the pitch plane.  It is the env's own step kernel (modal data from the env's modal
table, :mod:`flexrocket_env.envs._kernels3d`), sampled at every control step and cached per
set of env keyword arguments.

States
------
Position is dropped (it enters only through the density, frozen with t).  The attitude is a
small rotation ``phi`` of the body about its own axes relative to the nominal attitude of t,
``C = C_nom(t) (I + skew(phi))`` (the quaternion q = q_nom (x) exp(phi)), with the rate
``phi_dot = omega + phi x omega / 2`` (exact to first order); ``phi = (roll, yaw, pitch)``
are the angles the env's sensors read (``_kernels3d._measure3``: phi_z = pitch - reference,
phi_y = yaw, phi_x = roll).  States, SI, by name::

    roll_rad, yaw_rad, theta1_rad,          phi_x, phi_y, phi_z (pitch: the planar theta1)
    u1_mps, u2_mps, u3_mps,                 velocity of O in frame 1
    omega1_radps, omega2_radps, omega3_radps   body rates (roll, yaw, pitch)
    yaw_gimbal_rad, theta2_rad, yaw_gimbal_rate_radps, theta2_rate_radps
    q1_m.. (pitch plane), q1_yaw_m.. (yaw plane), then their rates

The pitch-plane names are the planar model's except the pitch rate (``omega3_radps`` here,
``theta1_rate_radps`` there; :data:`PLANAR_NAMES` maps them), so the in-plane block of the
3-D model is compared with the planar model by name.

Inputs
------
One per gimbal axis, in the env's action order (pitch, yaw), then the inertial horizontal
wind ``wind_x_mps`` (+X, the planar wind) and ``wind_z_mps`` (crosswind, +Z):

* ``"angle"`` (default): the commanded gimbal angles through the env's angle servo
  (continuous, as :mod:`flexrocket_env.linear`; its limits are not in the linear model);
* ``"gimbal_accel"``: the gimbal accelerations themselves (prescribed motion);
* ``"torque"``: the gimbal torques tau_2 (pitch) and tau_1 (yaw) of the ``torque`` mode.

Outputs (:data:`OUTPUT_NAMES_3D`): the env's noise-free sensors (pitch attitude, gyro and
lateral specific force at the sensor station, the same in yaw, roll rate), the gimbal angles
and rates, the pitch- and yaw-plane angles of attack (alpha, beta) and q alpha, q beta, the
root bending moments and nose deflections of both planes.

This module may import python-control; :mod:`flexrocket_env.dynamics` never does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import ENV_ID, ENV_ID_3D
from . import linear as planar
from .dynamics import layout as ix
from .dynamics import layout3d as lx
from .dynamics.kernel3d import rhs3d
from .dynamics.kinematics3d import euler_from_dcm, quat_to_dcm
from .dynamics.linearize import central_jacobian
from .dynamics.loads import density
from .dynamics.params import ConfigError
from .envs import _kernels as K
from .envs import _kernels3d as K3
from .envs.ascent import SPATIAL_ASCENT
from .envs.core import AscentCore
from .envs.task3d import make_task3d
from .linear import close_servo, elastic_poles, select
from .records import END_REASONS, ENDS, EPISODE_3D, TASK, TASK_3D

__all__ = [
    "ATTITUDE_NAMES",
    "INPUTS_3D",
    "OUTPUT_NAMES_3D",
    "PLANAR_NAMES",
    "NominalTrajectory3D",
    "FrozenModel",
    "elastic_poles",
    "linear_model",
    "linear_model_for",
    "linearize3d",
    "model_state_names",
    "nominal_trajectory",
    "select",
]

#: input choices of :func:`linear_model`
INPUTS_3D = ("angle", "gimbal_accel", "torque")
_INPUT_LABELS = {
    "angle": ("theta2_cmd_rad", "yaw_gimbal_cmd_rad"),
    "gimbal_accel": ("theta2_ddot_radps2", "yaw_gimbal_ddot_radps2"),
    "torque": ("tau_Nm", "yaw_tau_Nm"),
}
WIND_INPUTS = ("wind_x_mps", "wind_z_mps")
#: the small attitude rotation phi (body axes x1, y1, z1) relative to the nominal
ATTITUDE_NAMES = ("roll_rad", "yaw_rad", "theta1_rad")
#: outputs of every 3-D linear model (SI)
OUTPUT_NAMES_3D = (
    "attitude_rad",
    "gyro_radps",
    "accel_mps2",
    "yaw_attitude_rad",
    "yaw_gyro_radps",
    "accel_z_mps2",
    "roll_rate_radps",
    "theta2_rad",
    "theta2_rate_radps",
    "yaw_gimbal_rad",
    "yaw_gimbal_rate_radps",
    "alpha_rad",
    "beta_rad",
    "qbar_alpha_Pa_rad",
    "qbar_beta_Pa_rad",
    "root_moment_Nm",
    "root_moment_yaw_Nm",
    "tip_deflection_m",
    "tip_deflection_z_m",
)
#: 3-D name -> planar name where they differ (pitch-plane states, inputs)
PLANAR_NAMES = {"omega3_radps": "theta1_rate_radps", "wind_x_mps": "wind_mps"}

#: kernel state entries kept after the attitude (velocity, rates, gimbal, modal)
_KEPT = slice(lx.VEL, None)


def model_state_names(mu: int) -> list[str]:
    """Names of the linear model's states for ``mu`` modes (both planes)."""
    return list(ATTITUDE_NAMES) + list(lx.state_names(mu)[lx.VEL :])


def _quat_mul(a: NDArray, b: NDArray) -> NDArray[np.float64]:
    """Hamilton product ``a (x) b`` (scalar first)."""
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.concatenate(([w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)))


def _quat_exp(phi: NDArray) -> NDArray[np.float64]:
    """The unit quaternion of the rotation vector ``phi`` (rad)."""
    a = float(np.linalg.norm(phi))
    if a < 1e-300:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate(([math.cos(a / 2)], math.sin(a / 2) * np.asarray(phi) / a))


@dataclass(frozen=True)
class NominalTrajectory3D:
    """The 3-D nominal flight: kernel states at the control steps and what it flew.

    Attributes
    ----------
    t : (n,) times (s), 0 to burnout.
    y : (n, 17 + 2 mu) kernel states (:mod:`flexrocket_env.dynamics.layout3d`).
    gimbal_accel : (n, 2) gimbal accelerations (pitch, yaw; rad/s^2) held over the step that
        starts at t.
    p, d, C : packed parameters, episode constants and task constants of the env's core.
    tables : the env's modal tables (:class:`flexrocket_env.envs._kernels3d.Tables`).
    task : the env's task (:class:`flexrocket_env.envs.task3d.AscentTask3D`).
    """

    t: NDArray[np.float64]
    y: NDArray[np.float64]
    gimbal_accel: NDArray[np.float64]
    p: NDArray[np.float64]
    d: NDArray[np.float64]
    C: NDArray[np.float64]
    tables: Any
    task: Any

    @property
    def mu(self) -> int:
        """Number of modes (both planes)."""
        return int(self.p[lx.MU3])

    def _check_time(self, t: float) -> None:
        if not (self.t[0] <= t <= self.t[-1]):
            raise ConfigError(
                f"t: {t!r} s is outside the nominal flight, allowed [{self.t[0]:g}, "
                f"{self.t[-1]:g}] s"
            )

    def state_at(self, t: float) -> NDArray[np.float64]:
        """Kernel state at time t (linear interpolation, quaternion renormalised)."""
        self._check_time(t)
        y = np.array([np.interp(t, self.t, col) for col in self.y.T])
        q = y[lx.QUAT : lx.QUAT + 4]
        y[lx.QUAT : lx.QUAT + 4] = q / np.linalg.norm(q)
        return y

    def gimbal_accel_at(self, t: float) -> NDArray[np.float64]:
        """Nominal gimbal accelerations (pitch, yaw) at time t (rad/s^2)."""
        self._check_time(t)
        return np.array([np.interp(t, self.t, c) for c in self.gimbal_accel.T])

    def pitch(self) -> NDArray[np.float64]:
        """(n,) pitch angle (rad) of the nominal states."""
        return np.array([euler_from_dcm(quat_to_dcm(y[lx.QUAT : lx.QUAT + 4]))[0] for y in self.y])

    @property
    def max_q_time(self) -> float:
        """Time of maximum dynamic pressure (s)."""
        q = [
            0.5
            * density(y[lx.POS + 1], self.p)
            * float(y[lx.VEL : lx.VEL + 3] @ y[lx.VEL : lx.VEL + 3])
            for y in self.y
        ]
        return float(self.t[int(np.argmax(q))])


def _task(env_kwargs: dict[str, Any]) -> Any:
    kw = dict(env_kwargs)
    kw.update(dispersion="off", action_mode="angle", observation_mode="full_state")
    return make_task3d(**kw)


def nominal_trajectory(**env_kwargs: Any) -> NominalTrajectory3D:
    """The nominal (dispersion-off, PD-flown) flight of ``FlexRocket3D-v0`` with these
    keyword arguments (``dispersion``, ``action_mode``, ``observation_mode`` ignored). Cached."""
    for k in ("dispersion", "action_mode", "observation_mode"):
        env_kwargs.pop(k, None)
    return _nominal(tuple(sorted(env_kwargs.items())))


@lru_cache(maxsize=8)
def _nominal(items: tuple[tuple[str, Any], ...]) -> NominalTrajectory3D:
    task = _task(dict(items))
    core = AscentCore(1, task, SPATIAL_ASCENT)
    core.reset_rows([0], [np.random.default_rng(0)])
    C = core.C
    lim = float(C[TASK.at.theta2_limit_rad])
    ts, ys, accs = [0.0], [core.Y[0].copy()], []
    a = np.zeros((1, 2))
    while True:
        y = core.Y[0]
        t = float(core.T[0])
        pitch = euler_from_dcm(quat_to_dcm(y[lx.QUAT : lx.QUAT + 4]))[0]
        e = K.pitch_reference(t, C) - pitch
        cmd = min(max(-planar.NOMINAL_KP * e + planar.NOMINAL_KD * y[lx.OMG + 2], -lim), lim)
        accs.append(
            (
                K._servo_accel(y[lx.GPITCH], y[lx.GPITCHD], cmd, C),
                K._servo_accel(y[lx.GYAW], y[lx.GYAWD], 0.0, C),
            )
        )
        a[0, 0] = cmd / lim
        core.step(a)
        code = int(core.code[0])
        if code not in (ENDS.at.none, ENDS.at.success):
            raise RuntimeError(  # pragma: no cover - the reference law flies the default task
                f"nominal flight failed at t = {core.T[0]:.2f} s: {END_REASONS[code]}"
            )
        ts.append(float(core.T[0]))
        ys.append(core.Y[0].copy())
        if code == ENDS.at.success:
            break
    accs.append((0.0, 0.0))
    return NominalTrajectory3D(
        np.array(ts),
        np.array(ys),
        np.array(accs),
        core.P[0].copy(),
        core.D[0].copy(),
        C.copy(),
        core.prepared.extra[0],
        task,
    )


class FrozenModel:
    """The 3-D kernel and the env's sensor model at one frozen time ``t``.

    Parameters
    ----------
    t : flight time (s).
    p : packed 3-D parameters.
    md : modal-data vector at t (:func:`flexrocket_env.dynamics.layout3d.modal_offsets`).
    station_phi, station_slope, tip : (3, mu) mode vectors, their slopes at the sensor
        station, and the mode vectors at the nose.
    root : (mu,) root bending moment per unit q (N m / m).
    station_m : the sensor station (m from O).
    """

    def __init__(
        self,
        t: float,
        p: NDArray[np.float64],
        md: NDArray[np.float64],
        station_phi: NDArray[np.float64],
        station_slope: NDArray[np.float64],
        tip: NDArray[np.float64],
        root: NDArray[np.float64],
        station_m: float,
    ) -> None:
        self.t, self.p, self.md = float(t), p, md
        self.mu = int(p[lx.MU3])
        self.sphi, self.sslp, self.tip, self.root = station_phi, station_slope, tip, root
        self.station = float(station_m)

    @classmethod
    def from_nominal(cls, nom: NominalTrajectory3D, t: float) -> FrozenModel:
        """The env's model at t: modal data and station shapes interpolated from the env's
        tables as the env does (:func:`flexrocket_env.envs._kernels3d.modal_at`)."""
        tabs, mu = nom.tables, nom.mu
        md = np.empty(tabs.TAB.shape[1])
        j, f = K3.modal_at(t, nom.p, nom.d, nom.C, tabs.TAB, md)

        def lerp(tab: NDArray) -> NDArray:
            return tab[j] + f * (tab[j + 1] - tab[j])

        return cls(
            t,
            nom.p,
            md,
            lerp(tabs.SPHI).reshape(3, mu),
            lerp(tabs.SSLP).reshape(3, mu),
            lerp(tabs.TIP).reshape(3, mu),
            lerp(tabs.ROOT) * nom.d[EPISODE_3D.at.ei_factor],
            float(nom.C[TASK_3D.at.sensor_station_m]),
        )

    def rhs(self, y: NDArray, mode: int, u_py: NDArray, wind_xz: NDArray) -> NDArray:
        """dy/dt of the kernel; ``u_py`` (pitch, yaw) in the kernel's order (yaw, pitch)."""
        dy = np.empty(y.size)
        tq = np.empty(2)
        u = np.array([u_py[1], u_py[0]], dtype=float)
        w = np.array([wind_xz[0], 0.0, wind_xz[1]], dtype=float)
        rhs3d(self.t, y, self.p, self.md, mode, u, w, dy, tq)
        return dy

    def outputs(
        self, y: NDArray, dy: NDArray, wind_xz: NDArray, phi: NDArray
    ) -> NDArray[np.float64]:
        """The env's noise-free sensors and the load outputs (order of OUTPUT_NAMES_3D),
        as ``_kernels3d._measure3`` computes them; ``phi`` the attitude relative to the
        nominal (roll, yaw, pitch)."""
        mu = self.mu
        q, qd, qdd = y[lx.NQ0 : lx.NQ0 + mu], y[lx.NQ0 + mu :], dy[lx.NQ0 + mu :]
        Cm = quat_to_dcm(y[lx.QUAT : lx.QUAT + 4])
        w = y[lx.OMG : lx.OMG + 3]
        v = y[lx.VEL : lx.VEL + 3]
        # elastic station quantities: deflections, section rotations (about z1: +w_y',
        # about y1: -w_z')
        dv = self.sphi @ q
        da = self.sphi @ qdd
        rz, rzd = self.sslp[1] @ q, self.sslp[1] @ qd
        ry, ryd = -(self.sslp[2] @ q), -(self.sslp[2] @ qd)
        # specific force at the station r = (x_s, d1, d2): a^O + alpha x r + w x (w x r)
        # + d_ddot - g
        r = np.array([self.station, dv[1], dv[2]])
        aO = dy[lx.VEL : lx.VEL + 3] + np.cross(w, v)
        sf = aO + np.cross(dy[lx.OMG : lx.OMG + 3], r) + np.cross(w, np.cross(w, r)) + da
        g = self.p[ix.G]
        fy = sf[1] + g * Cm[1, 1]
        fz = sf[2] + g * Cm[1, 2]
        # air-relative velocity in frame 1; alpha, beta in the two lateral planes
        ua = v - Cm.T @ np.array([wind_xz[0], 0.0, wind_xz[1]])
        qbar = 0.5 * density(y[lx.POS + 1], self.p) * float(ua @ ua)
        alpha = math.atan2(ua[1], ua[0])
        beta = math.atan2(ua[2], ua[0])
        n_p = mu // 2
        m = self.root * q
        return np.array(
            [
                phi[2] + rz,
                w[2] + rzd,
                fy,
                phi[1] + ry,
                w[1] + ryd,
                fz,
                w[0],
                y[lx.GPITCH],
                y[lx.GPITCHD],
                y[lx.GYAW],
                y[lx.GYAWD],
                alpha,
                beta,
                qbar * alpha,
                qbar * beta,
                float(m[:n_p].sum()),
                float(m[n_p:].sum()),
                float(self.tip[1] @ q),
                float(self.tip[2] @ q),
            ]
        )


def _scales(mu: int) -> NDArray[np.float64]:
    """Typical magnitude of each linear state (floor of the difference step), then inputs."""
    s = [1.0] * 3 + [10.0] * 3 + [0.01] * 3 + [0.01] * 4 + [1e-3] * (2 * mu)
    return np.array(s + [1.0] * 4)


def linearize3d(
    model: FrozenModel,
    y: NDArray[np.float64],
    *,
    input: str = "angle",
    u0: tuple[float, float] = (0.0, 0.0),
    wind: tuple[float, float] = (0.0, 0.0),
    servo_bandwidth_radps: float = 20.0,
    eps: float = 1e-6,
    name: str | None = None,
) -> Any:
    """Linear model of the frozen ``model`` (:class:`FrozenModel`) at an explicit operating
    point: kernel state ``y``, inputs ``u0`` (pitch, yaw) of the mode, wind
    ``(wind_x, wind_z)`` (m/s).

    Returns
    -------
    control.StateSpace
        States :func:`model_state_names`, inputs (pitch, yaw, ``wind_x_mps``,
        ``wind_z_mps``), outputs :data:`OUTPUT_NAMES_3D`.
    """
    import control

    if input not in INPUTS_3D:
        raise ConfigError(f"input: must be one of {list(INPUTS_3D)}, got {input!r}")
    fz = model
    mu = model.mu
    mode = lx.MODE_TORQUE if input == "torque" else lx.MODE_ACCEL
    y0 = np.asarray(y, dtype=float).copy()
    q0 = y0[lx.QUAT : lx.QUAT + 4] / np.linalg.norm(y0[lx.QUAT : lx.QUAT + 4])
    n_kept = y0.size - lx.VEL
    n = 3 + n_kept

    def full(x: NDArray) -> NDArray:
        yy = y0.copy()
        yy[lx.QUAT : lx.QUAT + 4] = _quat_mul(q0, _quat_exp(x[:3]))
        yy[_KEPT] = x[3:n]
        return yy

    def f(z: NDArray) -> NDArray:
        yy = full(z)
        dy = fz.rhs(yy, mode, z[n : n + 2], z[n + 2 : n + 4])
        phi, w = z[:3], yy[lx.OMG : lx.OMG + 3]
        dphi = w + 0.5 * np.cross(phi, w)  # phi_dot = J_r(phi)^-1 omega to first order
        out = fz.outputs(yy, dy, z[n + 2 : n + 4], phi)
        return np.concatenate([dphi, dy[_KEPT], out])

    z0 = np.concatenate([np.zeros(3), y0[_KEPT], u0, wind])
    steps = eps * np.maximum(np.abs(z0), _scales(mu))
    J = central_jacobian(f, z0, steps)
    A, B = J[:n, :n], J[:n, n:]
    Cm, D = J[n:, :n], J[n:, n:]
    names = model_state_names(mu)
    if input == "angle":
        wn = servo_bandwidth_radps
        A, B, Cm, D = close_servo(A, B, Cm, D, names, 0, "theta2_rad", "theta2_rate_radps", wn)
        A, B, Cm, D = close_servo(
            A, B, Cm, D, names, 1, "yaw_gimbal_rad", "yaw_gimbal_rate_radps", wn
        )
    return control.ss(
        A,
        B,
        Cm,
        D,
        states=names,
        inputs=list(_INPUT_LABELS[input]) + list(WIND_INPUTS),
        outputs=list(OUTPUT_NAMES_3D),
        name=name,
    )


def linear_model(
    t: float,
    *,
    input: str = "angle",
    nominal: NominalTrajectory3D | None = None,
    **env_kwargs: Any,
) -> Any:
    """Frozen-time linear model of ``FlexRocket3D-v0`` at flight time ``t`` about the nominal
    flight (see the module docstring).

    Parameters
    ----------
    t : flight time (s), within [0, burnout].
    input : ``"angle"``, ``"gimbal_accel"`` or ``"torque"``.
    nominal : a precomputed :func:`nominal_trajectory` (default: from ``env_kwargs``).
    **env_kwargs : keyword arguments of ``FlexRocket3D-v0`` (vehicle, model, ...).

    Examples
    --------
    >>> from flexrocket_env.linear3d import linear_model
    >>> sys = linear_model(30.0)
    >>> sys.input_labels
    ['theta2_cmd_rad', 'yaw_gimbal_cmd_rad', 'wind_x_mps', 'wind_z_mps']
    >>> sys.nstates, sys.state_labels[:3]
    (21, ['roll_rad', 'yaw_rad', 'theta1_rad'])
    """
    nom = nominal or nominal_trajectory(**env_kwargs)
    y = nom.state_at(t)
    u0 = tuple(nom.gimbal_accel_at(t)) if input != "torque" else (0.0, 0.0)
    return linearize3d(
        FrozenModel.from_nominal(nom, float(t)),
        y,
        input=input,
        u0=u0,
        servo_bandwidth_radps=nom.task.servo_bandwidth_radps,
        name=f"flex3d_t{t:g}".replace(".", "p"),
    )


def linear_model_for(env_id: str, t: float, *, input: str = "angle", **kwargs: Any) -> Any:
    """The frozen-time linear model of either env at flight time t: the planar
    :func:`flexrocket_env.linear.linear_model` (``input`` ``angle``/``theta2_ddot``/``torque``)
    or the 3-D :func:`linear_model` (``angle``/``gimbal_accel``/``torque``; ``theta2_ddot``
    is taken for ``gimbal_accel``)."""
    if env_id == ENV_ID:
        return planar.linear_model(t, input=input, **kwargs)
    if env_id == ENV_ID_3D:
        return linear_model(t, input="gimbal_accel" if input == "theta2_ddot" else input, **kwargs)
    raise ConfigError(f"env_id: must be one of {[ENV_ID, ENV_ID_3D]}, got {env_id!r}")
