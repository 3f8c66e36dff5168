"""Frozen-time linear models of ``FlexRocket-v0`` about its nominal trajectory (python-control).

Launch-vehicle autopilots are designed on linear models frozen at a flight time t: mass,
thrust, dynamic pressure and bending frequencies are held at their values of t and the
dynamics are expanded to first order about the nominal state of t.  This module builds those
models as :class:`control.StateSpace` objects with named states, inputs and outputs.

Nominal trajectory
------------------
:func:`nominal_trajectory` is the dispersion-off (no wind, no noise, nominal vehicle) flight
of the env along its pitch program, flown in ``angle`` mode by the reference PD law of the
env's tests, ``theta2_cmd = -1.0 e + 0.3 theta1_dot`` (e = theta_ref - theta1, from the true
state), sampled at every control step and cached per set of env keyword arguments.  Any
autopilot that tracks the program closely flies nearly the same states (the PID baseline of
``agents.controllers.pid`` stays within 0.3 deg of it); the operating point of time t is the linear
interpolation of the recorded states.

Linearisation
-------------
:func:`linear_model` takes :func:`flexrocket_env.dynamics.linearize.jacobians` (central
differences of :func:`flexrocket_env.dynamics.kernel.rhs`) at the nominal state of t, and the
same central differences of the env's sensor model (IMU attitude and rate gyro at the sensor
station, lateral accelerometer, see :mod:`flexrocket_env.envs._kernels`) for C and D.
Positions X and Y are dropped (they enter only through the density, frozen with t), so the
states are ``theta1, u1, u2, theta1_rate, theta2, theta2_rate`` and, with bending, ``q_i``
then ``q_i_rate``.  Inputs (choose with ``input``):

* ``"angle"`` (default): the commanded nozzle angle through the env's ``angle``-mode servo,
  theta2_ddot = wn^2 (cmd - theta2) - 2 wn theta2_dot with wn = ``servo_bandwidth_radps``
  (its acceleration, rate and angle limits are not in the linear model);
* ``"theta2_ddot"``: the nozzle acceleration itself (prescribed motion; theta2 and its rate
  are states, integrators of the input);
* ``"torque"``: the gimbal torque (N m) of the ``torque`` mode (nozzle free on its hinge).

The second input is always the horizontal wind ``wind_mps`` (m/s, +X).  The rigid model
(``bending=False``) is the linearisation of the same vehicle packed with no modes (not a
truncation of the flexible one, whose rigid rows carry the modal inertia coupling).

The 3-D env's models (both planes, roll, two gimbal axes) are :mod:`flexrocket_env.linear3d`,
built the same way (the servo closure :func:`close_servo` is shared);
:func:`flexrocket_env.linear3d.linear_model_for` answers for either env by its id.

This module may import python-control; :mod:`flexrocket_env.dynamics` never does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .dynamics import layout as ix
from .dynamics.basis import ModeBasis, default_shapes
from .dynamics.kernel import rhs
from .dynamics.linearize import central_jacobian, jacobians, operating_steps
from .dynamics.loads import air_data
from .dynamics.params import ConfigError, model_options, with_overrides
from .records import END_REASONS, ENDS, EPISODE, TASK

__all__ = [
    "INPUTS",
    "OUTPUT_NAMES",
    "NominalTrajectory",
    "nominal_trajectory",
    "linearize",
    "linear_model",
    "model_states",
    "elastic_poles",
    "close_servo",
    "select",
]

#: input choices of :func:`linear_model`
INPUTS = ("angle", "theta2_ddot", "torque")
#: outputs of every linear model (SI): the env's sensor model and a few load quantities
OUTPUT_NAMES = (
    "attitude_rad",
    "gyro_radps",
    "accel_mps2",
    "theta2_rad",
    "theta2_rate_radps",
    "alpha_rad",
    "qbar_alpha_Pa_rad",
    "root_moment_Nm",
    "tip_deflection_m",
)
_INPUT_LABEL = {"angle": "theta2_cmd_rad", "theta2_ddot": "theta2_ddot_radps2", "torque": "tau_Nm"}

#: reference PD law of the nominal flight (rad of nozzle per rad, per rad/s)
NOMINAL_KP, NOMINAL_KD = 1.0, 0.3


def model_states(mu: int) -> list[int]:
    """Indices of the kernel state kept in the linear models (X, Y dropped)."""
    return [ix.TH1, ix.U1, ix.U2, ix.W, ix.TH2, ix.TH2D] + list(range(ix.NQ0, ix.NQ0 + 2 * mu))


@dataclass(frozen=True)
class NominalTrajectory:
    """The nominal flight: states at the control steps, and the packed model it flew.

    Attributes
    ----------
    t : (n,) times (s), 0 to burnout.
    y : (n, 8 + 2 mu) kernel states (layout :mod:`flexrocket_env.dynamics.layout`).
    theta2_ddot : (n,) nozzle acceleration held over the step that starts at t (rad/s^2).
    p : packed parameters (with the task's structural damping).
    d : episode constants of the dispersion-off episode (sensor station, mode slopes).
    task : the env's task (``flexrocket_env.envs.task.AscentTask``).
    basis : the mode basis ``p`` was packed from (None: :func:`.dynamics.basis.default_shapes`).
    """

    t: NDArray[np.float64]
    y: NDArray[np.float64]
    theta2_ddot: NDArray[np.float64]
    p: NDArray[np.float64]
    d: NDArray[np.float64]
    task: Any
    basis: ModeBasis | None = None

    @property
    def mu(self) -> int:
        """Number of bending modes."""
        return int(self.p[ix.MU])

    def state_at(self, t: float) -> NDArray[np.float64]:
        """Kernel state at time t (linear interpolation), shape (8 + 2 mu,)."""
        self._check_time(t)
        return np.array([np.interp(t, self.t, col) for col in self.y.T])

    def theta2_ddot_at(self, t: float) -> float:
        """Nominal nozzle acceleration at time t (rad/s^2)."""
        self._check_time(t)
        return float(np.interp(t, self.t, self.theta2_ddot))

    def _check_time(self, t: float) -> None:
        if not (self.t[0] <= t <= self.t[-1]):
            raise ConfigError(
                f"t: {t!r} s is outside the nominal flight, allowed [{self.t[0]:g}, "
                f"{self.t[-1]:g}] s"
            )

    @property
    def max_q_time(self) -> float:
        """Time of maximum dynamic pressure (s)."""
        q = [air_data(y, self.p, 0.0)[0] for y in self.y]
        return float(self.t[int(np.argmax(q))])


def _task(env_kwargs: dict[str, Any]) -> Any:
    from .envs.task import make_task

    kw = dict(env_kwargs)
    kw["dispersion"] = "off"
    kw["action_mode"] = "angle"
    kw["observation_mode"] = "full_state"
    return make_task(**kw)


def nominal_trajectory(**env_kwargs: Any) -> NominalTrajectory:
    """The nominal (dispersion-off, PD-flown) flight of the env with these keyword arguments.

    ``dispersion``, ``action_mode`` and ``observation_mode`` are ignored (the nominal flight
    is always dispersion-off, in angle mode, from the true state).  Cached.
    """
    for k in ("dispersion", "action_mode", "observation_mode"):
        env_kwargs.pop(k, None)
    return _nominal(tuple(sorted(env_kwargs.items())))


@lru_cache(maxsize=16)
def _nominal(items: tuple[tuple[str, Any], ...]) -> NominalTrajectory:
    from .envs import _kernels as K
    from .envs.core import AscentCore

    task = _task(dict(items))
    core = AscentCore(1, task)
    core.reset_rows([0], [np.random.default_rng(0)])
    lim = float(core.C[TASK.at.theta2_limit_rad])
    ts, ys, accs = [0.0], [core.Y[0].copy()], []
    a = np.zeros((1, 1))
    while True:
        y = core.Y[0]
        t = float(core.T[0])
        e = K.pitch_reference(t, core.C) - y[ix.TH1]
        cmd = min(max(-NOMINAL_KP * e + NOMINAL_KD * y[ix.W], -lim), lim)
        accs.append(K._servo_accel(y[ix.TH2], y[ix.TH2D], cmd, core.C))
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
    accs.append(0.0)
    return NominalTrajectory(
        np.array(ts),
        np.array(ys),
        np.array(accs),
        core.P[0].copy(),
        core.D[0].copy(),
        task,
        core.modes,
    )


def _outputs(
    p: NDArray, d: NDArray, t: float, y: NDArray, mode: int, u: float, wind: float
) -> NDArray[np.float64]:
    """The env's sensor model without noise, plus load outputs (order of OUTPUT_NAMES)."""

    mu = int(p[ix.MU])
    dy = np.empty_like(y)
    rhs(t, y, p, mode, u, wind, dy)
    qbar, alpha, _, _ = air_data(y, p, wind)
    q, qd = y[ix.NQ0 : ix.NQ0 + mu], y[ix.NQ0 + mu :]
    ep = EPISODE.view(d, mu)
    slope, phi, croot = ep.station_slope, ep.station_phi, ep.root_moment_per_q
    tip = p[ix.offsets(mu)["PHI_TIP"]] if mu else np.zeros(0)
    th1, w = y[ix.TH1], y[ix.W]
    defl = float(phi @ q)
    # lateral specific force at the station (the env's accelerometer, _kernels._measure)
    fy = (
        dy[ix.U2]
        + w * y[ix.U1]
        + dy[ix.W] * ep.sensor_station_m
        - w * w * defl
        + float(phi @ dy[ix.NQ0 + mu :])
        + p[ix.G] * np.cos(th1)
    )
    return np.array(
        [
            th1 + float(slope @ q),
            w + float(slope @ qd),
            fy,
            y[ix.TH2],
            y[ix.TH2D],
            alpha,
            qbar * alpha,
            float(croot @ q),
            float(tip @ q),
        ]
    )


def linearize(
    p: NDArray[np.float64],
    d: NDArray[np.float64],
    t: float,
    y: NDArray[np.float64],
    *,
    input: str = "angle",
    servo_bandwidth_radps: float = 20.0,
    u0: float = 0.0,
    wind: float = 0.0,
    eps: float = 1e-6,
    name: str | None = None,
) -> Any:
    """Linear model at an explicit operating point ``(t, y, u0, wind)``.

    Parameters
    ----------
    p : packed parameters, shape (param_size(mu),).
    d : episode constants (sensor station and mode shapes), the env's ``D`` row.
    t : frozen flight time (s).
    y : kernel state (8 + 2 mu,).
    input : one of :data:`INPUTS`.
    servo_bandwidth_radps : wn of the angle servo (``input="angle"``).
    u0 : operating input: theta2_ddot (rad/s^2) for ``angle``/``theta2_ddot``, torque (N m)
        for ``torque``.
    wind : operating wind (m/s).

    Returns
    -------
    control.StateSpace
        Continuous-time, inputs ``(input, wind_mps)``, outputs :data:`OUTPUT_NAMES`.
    """
    import control

    if input not in INPUTS:
        raise ConfigError(f"input: must be one of {list(INPUTS)}, got {input!r}")
    mu = int(p[ix.MU])
    mode = ix.MODE_TORQUE if input == "torque" else ix.MODE_ACCEL
    y = np.asarray(y, dtype=float)
    Af, Bf, _ = jacobians(p, t, y, mode, u0, wind, eps)
    # outputs: the same central differences on the sensor model
    n = y.size
    z0 = np.concatenate([y, [u0, wind]])
    J = central_jacobian(
        lambda z: _outputs(p, d, t, z[:n].copy(), mode, float(z[n]), float(z[n + 1])),
        z0,
        operating_steps(p, z0, eps),
    )
    Cf, Df = J[:, :n], J[:, n:]
    keep = model_states(mu)
    A = Af[np.ix_(keep, keep)]
    B = Bf[keep]
    C = Cf[:, keep]
    D = Df.copy()
    names = [ix.state_names(mu)[i] for i in keep]
    if input == "angle":
        wn = servo_bandwidth_radps
        A, B, C, D = close_servo(A, B, C, D, names, 0, "theta2_rad", "theta2_rate_radps", wn)
    return control.ss(
        A,
        B,
        C,
        D,
        states=names,
        inputs=[_INPUT_LABEL[input], "wind_mps"],
        outputs=list(OUTPUT_NAMES),
        name=name,
    )


def close_servo(
    A: NDArray[np.float64],
    B: NDArray[np.float64],
    C: NDArray[np.float64],
    D: NDArray[np.float64],
    names: Sequence[str],
    col: int,
    angle: str,
    rate: str,
    wn: float,
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Attach the env's angle-mode servo to the acceleration input ``col``: that input becomes
    the commanded angle, theta_ddot = wn^2 (cmd - theta) - 2 wn theta_dot, with theta, its
    rate the states named ``angle``, ``rate`` (new arrays; the servo's limits are not in the
    linear model).  Shared by the planar and the 3-D models (one call per gimbal axis)."""
    row = np.zeros(len(names))
    row[list(names).index(angle)] = -(wn**2)
    row[list(names).index(rate)] = -2.0 * wn
    A = A + np.outer(B[:, col], row)
    C = C + np.outer(D[:, col], row)
    B = B.copy()
    D = D.copy()
    B[:, col] *= wn**2
    D[:, col] *= wn**2
    return A, B, C, D


def _rigid(nom: NominalTrajectory) -> tuple[NDArray, NDArray, NDArray]:
    """Packed rigid vehicle, its D row and the rigid part of the nominal states."""
    from .config import load_vehicle

    task = nom.task
    veh = load_vehicle(task.vehicle)
    if veh.body.n_modes:
        veh = with_overrides(veh, {"body.n_modes": 0, "body.modal_damping": [0.0]})
    p = ix.pack(veh, model_options(task.model), theta2_limit_rad=np.radians(task.theta2_limit_deg))
    d = nom.d[: EPISODE.size(0)].copy()
    return p, d, nom.y[:, : ix.NQ0]


def linear_model(
    t: float,
    *,
    bending: bool = True,
    input: str = "angle",
    sensor_station: float | None = None,
    nominal: NominalTrajectory | None = None,
    **env_kwargs: Any,
) -> Any:
    """Frozen-time linear model of the env at flight time ``t`` about the nominal flight.

    Parameters
    ----------
    t : flight time (s), within [0, burnout].
    bending : include the bending modes (else the rigid vehicle, no modal states).
    input : ``"angle"`` (commanded angle through the angle-mode servo), ``"theta2_ddot"`` or
        ``"torque"``; see the module docstring.
    sensor_station : IMU station x_s / L (default: the task's ``sensor_station``).
    nominal : a precomputed :func:`nominal_trajectory` (default: computed from
        ``env_kwargs`` and cached).
    **env_kwargs : keyword arguments of ``FlexRocket-v0`` (vehicle, model, ...).

    Returns
    -------
    control.StateSpace
        Named states (SI suffixes), inputs ``(input, "wind_mps")``, outputs
        :data:`OUTPUT_NAMES`.

    Examples
    --------
    >>> from flexrocket_env.linear import linear_model
    >>> sys = linear_model(30.0, bending=False)
    >>> sys.input_labels, sys.nstates
    (['theta2_cmd_rad', 'wind_mps'], 6)
    """

    nom = nominal or nominal_trajectory(**env_kwargs)
    task = nom.task
    y = nom.state_at(t)
    p, d = nom.p, nom.d.copy()
    mu = nom.mu
    if sensor_station is not None:
        if not 0.0 <= sensor_station <= 1.0:
            raise ConfigError(f"sensor_station: {sensor_station!r} is out of range, allowed [0, 1]")
        L = float(p[ix.L])
        ep = EPISODE.view(d, mu)
        ep.sensor_station_m = sensor_station * L
        if mu:
            modes = default_shapes(mu, L) if nom.basis is None else nom.basis
            ep.station_slope = modes.phi(sensor_station * L, deriv=1)
            ep.station_phi = modes.phi(sensor_station * L)
    if not bending and mu:
        p, _, _ = _rigid(nom)
        d = d[: EPISODE.size(0)]
        y = y[: ix.NQ0]
    u0 = nom.theta2_ddot_at(t) if input != "torque" else 0.0
    label = f"{'flex' if bending and mu else 'rigid'}_t{t:g}".replace(".", "p")
    return linearize(
        p,
        d,
        t,
        y,
        input=input,
        servo_bandwidth_radps=task.servo_bandwidth_radps,
        u0=u0,
        name=label,
    )


def elastic_poles(sys: Any, min_hz: float = 0.5) -> list[tuple[float, float]]:
    """(frequency Hz, damping ratio) of the lightly damped poles above ``min_hz``, ascending.

    Poles with a damping ratio of 0.9 or more (the critically damped servo) are left out.
    """
    out = []
    for lam in np.linalg.eigvals(sys.A):
        if lam.imag > 0 and abs(lam) / (2 * np.pi) > min_hz and -lam.real / abs(lam) < 0.9:
            wn = abs(lam)
            out.append((wn / (2 * np.pi), -lam.real / wn))
    return sorted(out)


def select(sys: Any, outputs: Sequence[str], inputs: Sequence[str] | None = None) -> Any:
    """Sub-system with the named outputs (and inputs), keeping the state names."""
    import control

    oi = [sys.output_labels.index(o) for o in outputs]
    ii = [sys.input_labels.index(i) for i in (inputs or sys.input_labels[:1])]
    return control.ss(
        sys.A,
        sys.B[:, ii],
        sys.C[oi],
        sys.D[np.ix_(oi, ii)],
        states=sys.state_labels,
        inputs=[sys.input_labels[i] for i in ii],
        outputs=[sys.output_labels[i] for i in oi],
        dt=sys.dt,
    )
