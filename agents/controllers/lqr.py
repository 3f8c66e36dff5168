"""Gain-scheduled discrete LQR pitch autopilot on the frozen-time linear models (full state).

Design, at each scheduled flight time t_j (``configs/baselines/lqr.yaml``):

1. the linear model of :func:`flexrocket_env.linear.linear_model` at t_j with the commanded
   nozzle angle as input (the env's angle servo as actuator dynamics), reduced to the design
   states ``theta1, u2, theta1_rate, theta2, theta2_rate`` and the first ``bending_modes``
   modal coordinates and rates (u1, the other modes and the positions are left out);
2. discretised with a zero-order hold at the control rate (``control.c2d(..., "zoh")``) and
   augmented with the integral of the pitch error, z_{k+1} = z_k + dt (theta1 - theta_ref);
3. ``control.dlqr`` with the diagonal weights of the config (Bryson's rule: 1 / max^2).

In flight the gains are interpolated linearly in time between the t_j and the command is
``theta2_cmd = theta2_nom(t) - K [x - x_nom(t); z]``, with ``x_nom`` the nominal trajectory of
:mod:`flexrocket_env.linear` and theta1 - theta_ref as the attitude deviation.

The design is written by state *name* (:func:`dlqr_design`, :func:`plane_weights`,
:func:`close_inner_servo`) and shared with the two-axis LQR of ``FlexRocket3D-v0``
(:mod:`.lqr3d`), which applies the same weights to each plane.

This controller needs the true state: it runs with ``observation_mode="full_state"``
(:class:`agents.controllers.pid.PIDController` is the one that flies on the sensors).
``angle`` mode commands the nozzle angle; ``torque`` mode closes the same inner gimbal servo
as the PID, and the gains are designed on the torque-input model with that servo closed
(:meth:`LQRController.design_model`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field
from flexrocket_env.linear import model_states

from .base import reset_rows
from .common import Actuator, check_dt, load_config, servo_torque
from .observations import full_state

__all__ = [
    "LQRConfig",
    "LQRController",
    "close_inner_servo",
    "design_gain",
    "dlqr_design",
    "lqr_scalar_closed_form",
]


@dataclass(frozen=True)
class LQRConfig:
    """Weights and schedule of the LQR autopilot (``configs/baselines/lqr.yaml``)."""

    schedule_times_s: tuple[float, ...] = config_field(
        (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0), lo=0.0, unit="s"
    )
    bending_modes: int = config_field(1, lo=0, hi=10, doc="modes kept in the design model")
    max_pitch_error_deg: float = config_field(1.0, lo=0.0, lo_open=True, unit="deg")
    max_pitch_integral_deg_s: float = config_field(2.0, lo=0.0, lo_open=True, unit="deg s")
    max_pitch_rate_degps: float = config_field(2.0, lo=0.0, lo_open=True, unit="deg/s")
    max_lateral_velocity_mps: float = config_field(50.0, lo=0.0, lo_open=True, unit="m/s")
    max_modal_deflection_m: float = config_field(0.05, lo=0.0, lo_open=True, unit="m")
    max_modal_rate_mps: float = config_field(1.0, lo=0.0, lo_open=True, unit="m/s")
    max_nozzle_deg: float = config_field(1.0, lo=0.0, lo_open=True, unit="deg", doc="R = 1/max^2")
    integrator_limit_deg_s: float = config_field(5.0, lo=0.0, hi=100.0, unit="deg s")
    servo_wn_radps: float = config_field(40.0, lo=0.0, lo_open=True, hi=500.0, unit="rad/s")
    servo_zeta: float = config_field(1.0, lo=0.1, hi=3.0)

    def __post_init__(self) -> None:
        v = self.schedule_times_s
        object.__setattr__(
            self, "schedule_times_s", tuple(v) if isinstance(v, (list, tuple)) else (v,)
        )
        if isinstance(self.bending_modes, bool) or int(self.bending_modes) != self.bending_modes:
            raise ConfigError(
                f"bending_modes: must be a whole number in [0, 10], got {self.bending_modes!r}"
            )
        object.__setattr__(self, "bending_modes", int(self.bending_modes))
        check_fields(self, "")
        if len(self.schedule_times_s) < 1 or any(np.diff(self.schedule_times_s) <= 0):
            raise ConfigError(
                f"schedule_times_s: needs increasing times, got {list(self.schedule_times_s)}"
            )

    @classmethod
    def load(cls, name_or_path: str = "lqr", **overrides: Any) -> LQRConfig:
        """Built-in ``lqr`` or a YAML path, with keyword overrides."""
        return load_config(cls, name_or_path, overrides)


def lqr_scalar_closed_form(a: float, b: float, q: float, r: float) -> tuple[float, float]:
    """(k, p) of the scalar continuous LQR: 2 a p - p^2 b^2 / r + q = 0, k = b p / r."""
    p = r * (a + math.sqrt(a * a + b * b * q / r)) / (b * b)
    return b * p / r, p


#: the rigid states the LQR feeds back, in the order of its gain (the linear model's u1 is not)
RIGID_DESIGN_STATES = (
    "theta1_rad",
    "u2_mps",
    "theta1_rate_radps",
    "theta2_rad",
    "theta2_rate_radps",
)


def design_state_names(mu_design: int) -> tuple[str, ...]:
    """Names of the design states, in the order of the gain: the rigid ones, then the first
    ``mu_design`` modal coordinates and their rates (kernel state names)."""
    return (
        RIGID_DESIGN_STATES
        + tuple(f"q{i + 1}_m" for i in range(mu_design))
        + tuple(f"q{i + 1}_rate_mps" for i in range(mu_design))
    )


def design_states(mu_design: int, mu: int) -> list[int]:
    """Indices (in the states of :func:`flexrocket_env.linear.linear_model` with ``mu`` modes)
    of the design states, found by name."""
    names = ix.state_names(mu)
    labels = [names[i] for i in model_states(mu)]
    return [labels.index(n) for n in design_state_names(mu_design)]


def dlqr_design(
    sysc: Any,
    states: Sequence[str],
    inputs: Sequence[str],
    integrals: Sequence[str],
    q_diag: Sequence[float],
    r_diag: Sequence[float],
    dt: float,
) -> NDArray[np.float64]:
    """Discrete LQR gain of the continuous model ``sysc`` on the states and inputs named,
    with the integrals of the states named in ``integrals`` appended to the state.

    The reduced model (``states`` x ``inputs``) is discretised with a zero-order hold at the
    control interval ``dt`` and augmented with z_{k+1} = z_k + dt x_name for each integral;
    ``q_diag`` weights the states then the integrals, ``r_diag`` the inputs
    (``control.dlqr``).  Shared by the planar and the 3-D LQR (the law is designed by
    name, never by a hand-numbered index).  Returns K, shape (len(inputs),
    len(states) + len(integrals)).
    """
    import control

    keep = [list(sysc.state_labels).index(n) for n in states]
    cols = [list(sysc.input_labels).index(n) for n in inputs]
    A = sysc.A[np.ix_(keep, keep)]
    B = sysc.B[np.ix_(keep, cols)]
    n, m, ni = len(keep), len(cols), len(integrals)
    sd = control.c2d(control.ss(A, B, np.eye(n), np.zeros((n, m))), dt, method="zoh")
    Ad = np.zeros((n + ni, n + ni))
    Ad[:n, :n] = sd.A
    for k, name in enumerate(integrals):
        Ad[n + k, list(states).index(name)] = dt
        Ad[n + k, n + k] = 1.0
    Bd = np.vstack([sd.B, np.zeros((ni, m))])
    K, _S, _E = control.dlqr(Ad, Bd, np.diag(q_diag), np.diag(r_diag))
    return np.asarray(K, dtype=float)


def plane_weights(cfg: LQRConfig, md: int) -> list[float]:
    """Bryson weights 1 / max^2 of one plane's design states (attitude, lateral velocity,
    attitude rate, gimbal angle and rate unweighted, then ``md`` modal coordinates and
    rates), in the order of :func:`design_state_names`."""
    deg = math.pi / 180.0
    qd = [
        1 / (cfg.max_pitch_error_deg * deg) ** 2,
        1 / cfg.max_lateral_velocity_mps**2,
        1 / (cfg.max_pitch_rate_degps * deg) ** 2,
        0.0,
        0.0,
    ]
    return qd + [1 / cfg.max_modal_deflection_m**2] * md + [1 / cfg.max_modal_rate_mps**2] * md


def integral_weight(cfg: LQRConfig) -> float:
    """Bryson weight of an attitude-error integral."""
    return 1 / (cfg.max_pitch_integral_deg_s * math.pi / 180.0) ** 2


def nozzle_weight(cfg: LQRConfig) -> float:
    """Bryson weight R of a nozzle command."""
    return 1 / (cfg.max_nozzle_deg * math.pi / 180.0) ** 2


def design_gain(sysc: Any, cfg: LQRConfig, dt: float, mu: int) -> NDArray[np.float64]:
    """Discrete LQR gain on the design states plus the pitch integral, shape (1, n + 1)."""
    md = min(cfg.bending_modes, mu)
    return dlqr_design(
        sysc,
        design_state_names(md),
        sysc.input_labels[:1],
        ("theta1_rad",),
        plane_weights(cfg, md) + [integral_weight(cfg)],
        [nozzle_weight(cfg)],
        dt,
    )


def close_inner_servo(
    sys: Any, act: Actuator, cfg: LQRConfig, axes: Sequence[tuple[int, str, str, str]]
) -> Any:
    """A torque-input model with the controller's inner gimbal servo closed on each axis
    (continuous form): for each ``(input column, angle state, rate state, command name)``,
    tau = J2 wn^2 (cmd - theta) - 2 zeta J2 wn theta_dot, and that input becomes the command.
    """
    import control

    j2 = act.nozzle_inertia_kgm2
    wn, z = cfg.servo_wn_radps, cfg.servo_zeta
    A, B = sys.A, sys.B.copy()
    inputs = list(sys.input_labels)
    labels = list(sys.state_labels)
    for col, angle, rate, cmd in axes:
        row = np.zeros(sys.nstates)
        row[labels.index(angle)], row[labels.index(rate)] = -j2 * wn * wn, -2 * z * j2 * wn
        A = A + np.outer(B[:, col], row)
        B[:, col] *= j2 * wn * wn
        inputs[col] = cmd
    return control.ss(
        A, B, sys.C, sys.D, states=sys.state_labels, inputs=inputs, outputs=sys.output_labels
    )


class LQRController:
    """Gain-scheduled discrete LQR with integral action (see the module docstring).

    Parameters
    ----------
    config : weights and schedule.
    actuator : action/observation mode and limits (:meth:`Actuator.from_task`).
    dt : control interval (s); must equal the env's.
    env_kwargs : the env's keyword arguments (vehicle, model, ...) for the linear models.
    """

    name = "lqr"
    observation_mode = "full_state"

    def __init__(
        self, config: LQRConfig, actuator: Actuator, dt: float, n: int = 1, **env_kwargs: Any
    ) -> None:
        from flexrocket_env.linear import nominal_trajectory

        self.n = int(n)
        self.z = np.zeros(self.n)
        self.last_cmd = np.zeros(self.n)
        self.config = config
        self.actuator = actuator
        self.dt = check_dt(dt)
        if actuator.observation_mode != "full_state":
            raise ConfigError(
                "observation_mode: the LQR autopilot needs observation_mode='full_state', got "
                f"{actuator.observation_mode!r}"
            )
        self.nominal = nominal_trajectory(**env_kwargs)
        mu = self.nominal.mu
        self.mu = mu
        self.md = min(config.bending_modes, mu)
        # thrust stops at burnout: the last design point is 0.1 s before it; at t = 0 the
        # vehicle is at rest (lateral velocity a pure integrator, almost unweighted, which
        # the Riccati solver refuses), so the first design point is 0.5 s after lift-off
        t_end = float(self.nominal.t[-1]) - 0.1
        self.times = np.array(sorted({min(max(t, 0.5), t_end) for t in config.schedule_times_s}))
        gains = []
        for t in self.times:
            # rigid design model when no mode is kept (the rigid vehicle, not a truncation)
            flex = self.md > 0
            sysc = self.design_model(float(t), flex)
            gains.append(design_gain(sysc, config, self.dt, mu if flex else 0)[0])
        self.gains = np.array(gains)  # (n_times, n_design + 1)
        names = ix.state_names(mu)
        self._kernel_idx = [names.index(n) for n in design_state_names(self.md)]
        self._zlim = math.radians(config.integrator_limit_deg_s)
        self.reset()

    def design_model(self, t: float, bending: bool) -> Any:
        """Linear model the gains are designed on, with the command as input.

        ``angle`` mode: the env's angle servo.  ``torque`` mode: the torque-input model with
        the controller's inner servo closed (continuous form).
        """
        from flexrocket_env.linear import linear_model

        if self.actuator.action_mode == "angle":
            return linear_model(t, bending=bending, input="angle", nominal=self.nominal)
        sys = linear_model(t, bending=bending, input="torque", nominal=self.nominal)
        axis = (0, "theta2_rad", "theta2_rate_radps", "theta2_cmd_rad")
        return close_inner_servo(sys, self.actuator, self.config, [axis])

    @classmethod
    def from_env(cls, env: Any, config: LQRConfig | None = None) -> LQRController:
        """For a (possibly wrapped) ``FlexRocket-v0`` env with ``observation_mode="full_state"``
        or its vector env (one row per sub-env)."""
        return cls.for_task(env.unwrapped.task, config, getattr(env, "num_envs", 1))

    @classmethod
    def for_task(cls, task: Any, config: LQRConfig | None = None, n: int = 1) -> LQRController:
        """For the env of ``task`` (:class:`flexrocket_env.envs.task.AscentTask`), ``n`` rows."""
        # every task field shapes the nominal flight (pitch program, actuator limits, ...);
        # the nominal is always dispersion-off, in angle mode, from the true state
        skip = ("dispersion", "action_mode", "observation_mode")
        kw = {f.name: getattr(task, f.name) for f in fields(task) if f.name not in skip}
        return cls(config or LQRConfig.load(), Actuator.from_task(task), task.dt, n, **kw)

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """Zero the pitch-error integral of the rows in ``mask`` (default all)."""
        rows = reset_rows(self.n, mask)
        self.z[rows] = 0.0
        self.last_cmd[rows] = 0.0

    def gain_at(self, t: Any) -> NDArray[np.float64]:
        """Interpolated gain row at flight time t (s): shape (n_design + 1,) for a number,
        (N, n_design + 1) for N times."""
        k = np.array([np.interp(t, self.times, col) for col in self.gains.T])
        return np.ascontiguousarray(k.T) if np.ndim(t) else k

    def state_from_obs(
        self, obs: NDArray[np.float32]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(kernel states (N, 8 + 2 mu), theta_ref (N,), t (N,)) of full_state observations
        (N, 11 + 2 mu)."""
        mu = self.mu
        o = full_state(obs, self.actuator, mu)
        y = np.empty((o["x"].shape[0], ix.state_size(mu)))
        y[:, ix.X], y[:, ix.Y] = o["x"], o["y"]
        y[:, ix.TH1] = o["theta1"]
        y[:, ix.U1], y[:, ix.U2] = o["u1"], o["u2"]
        y[:, ix.W] = o["theta1_rate"]
        y[:, ix.TH2] = o["theta2"]
        y[:, ix.TH2D] = o["theta2_rate"]
        y[:, ix.NQ0 : ix.NQ0 + mu] = o["q"]
        y[:, ix.NQ0 + mu : ix.NQ0 + 2 * mu] = o["q_rate"]
        return y, o["pitch_reference"], o["burn_fraction"] * self.actuator.burn_time_s

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Scaled actions (N, 1) float32 for full_state observations (N, 11 + 2 mu)."""
        act, nom = self.actuator, self.nominal
        y, ref, t = self.state_from_obs(obs)
        if y.shape[0] != self.n:
            raise ValueError(f"obs: {self.n} rows expected, got {y.shape[0]}")
        t = np.minimum(np.maximum(t, 0.0), float(nom.t[-1]))
        ynom = np.array([np.interp(t, nom.t, col) for col in nom.y.T]).T  # (N, n_state)
        dx = y[:, self._kernel_idx] - ynom[:, self._kernel_idx]
        dx[:, 0] = y[:, ix.TH1] - ref
        self.z = np.minimum(np.maximum(self.z + self.dt * dx[:, 0], -self._zlim), self._zlim)
        k = self.gain_at(t)
        # one dot product per row (a batched matmul may round differently)
        kx = np.array([kr[:-1] @ dr for kr, dr in zip(k, dx)])
        cmd = ynom[:, ix.TH2] - kx - k[:, -1] * self.z
        lim = act.theta2_limit_rad
        cmd = np.minimum(np.maximum(cmd, -lim), lim)
        self.last_cmd = cmd
        if act.action_mode == "angle":
            a = cmd / lim
        else:
            cfg = self.config
            a = servo_torque(
                cmd, y[:, ix.TH2], y[:, ix.TH2D], act, cfg.servo_wn_radps, cfg.servo_zeta
            )
        return np.asarray(a, dtype=np.float32).reshape(-1, 1)

    # -- linear analysis ------------------------------------------------------------------
    def linear_controller(self, t: float, state_labels: list[str]) -> Any:
        """Discrete controller from the linear model's states to theta2_cmd at time t.

        The integral of the pitch error is the controller's state; d(cmd) = -K_x dx - K_z z.
        """
        import control

        k = self.gain_at(t)
        labels = list(state_labels)
        mu_sys = (len(labels) - len(model_states(0))) // 2
        md = min(self.md, mu_sys)
        gain_names = design_state_names(self.md)  # the order of k
        Kx = np.zeros((1, len(labels)))
        for name in design_state_names(md):
            Kx[0, labels.index(name)] = k[gain_names.index(name)]
        dt = self.dt
        # z_{k+1} = z_k + dt th1_k ; u = -Kz z - Kx x
        B = np.zeros((1, len(labels)))
        B[0, labels.index("theta1_rad")] = dt
        return control.ss(
            [[1.0]],
            B,
            [[-k[-1]]],
            -Kx,
            dt,
            inputs=list(state_labels),
            outputs=["theta2_cmd_rad"],
            name="lqr",
        )
