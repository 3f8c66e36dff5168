"""Gain-scheduled PID pitch autopilot with a bending filter on the rate gyro.

Control law, once per control step of ``dt`` (s), from the ``sensors`` observation
(:class:`flexrocket_env.envs.flex_rocket_v0.FlexRocketEnv`, entries 0, 1, 2, 6, 7, 9, 10):

    e      = theta_ref - attitude                       (pitch error, rad; obs 9)
    g_f    = F(z) gyro                                   (bending filter, rad/s)
    xi    += ki e dt   (clamped to +-integrator_limit_rad; conditional integration: frozen
                        while the command is saturated in the direction the error drives it)
    cmd    = -(kp e + xi) + kd g_f + k_lr a_f            (nozzle angle command, rad)

with the gains ``kp, ki, kd`` interpolated linearly over the burn fraction s = t / t_burn
(from obs 10), ``a_f`` the lateral accelerometer through the same filter and ``k_lr`` the
optional load-relief gain (rad per m/s^2; 0 by default).  The filter ``F`` is a second-order
low-pass or a notch designed as a continuous transfer function with python-control and
discretised at the control rate (Tustin, prewarped at the filter frequency); with
``filter_attitude`` the attitude goes through it too.  In ``torque`` mode the filter is set
lower (``torque_mode_filter_hz``): there the nozzle is free on its hinge and the sampled inner
servo leaves bending mode 1 with well under 2 % damping, so the loop must attenuate it.

``angle`` mode: the action is cmd / theta2_limit.  ``torque`` mode: an inner gimbal servo
turns the command into torque, tau = J2 wn^2 (cmd - theta2) - 2 zeta J2 wn theta2_dot
(:func:`agents.common.servo_torque`).  Works with ``observation_mode="sensors"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field

from .common import Actuator, check_dt, load_config, output_stage

__all__ = ["PIDConfig", "PIDController", "bending_filter"]

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class PIDConfig:
    """Gains and filter of the PID autopilot (``configs/baselines/pid.yaml``)."""

    schedule_burn_fraction: tuple[float, ...] = config_field(
        (0.0, 1.0), lo=0.0, hi=1.0, doc="breakpoints t / t_burn of the gain schedule"
    )
    kp: tuple[float, ...] = config_field((1.0, 1.0), lo=0.0, hi=20.0, unit="rad/rad")
    ki: tuple[float, ...] = config_field((0.2, 0.2), lo=0.0, hi=20.0, unit="rad/(rad s)")
    kd: tuple[float, ...] = config_field((0.3, 0.3), lo=0.0, hi=20.0, unit="rad/(rad/s)")
    integrator_limit_deg: float = config_field(2.0, lo=0.0, hi=30.0, unit="deg")
    load_relief_gain: float = config_field(0.0, lo=-1.0, hi=1.0, unit="rad/(m/s^2)")
    filter_type: str = config_field("lowpass", choices=("lowpass", "notch", "none"))
    filter_hz: float = config_field(8.0, lo=0.0, lo_open=True, hi=24.0, unit="Hz")
    filter_zeta: float = config_field(
        0.6, lo=0.05, hi=2.0, doc="low-pass damping / notch pole damping"
    )
    notch_depth: float = config_field(0.1, lo=0.0, hi=1.0, doc="notch zero damping / pole damping")
    filter_attitude: bool = config_field(True, doc="also filter the attitude signal")
    torque_mode_filter_hz: float = config_field(
        3.0,
        lo=0.0,
        lo_open=True,
        hi=24.0,
        unit="Hz",
        doc="low-pass/notch frequency in torque mode (the free hinge leaves mode 1 less damped)",
    )
    torque_mode_filter_zeta: float = config_field(
        0.5, lo=0.05, hi=2.0, doc="filter damping, torque mode"
    )
    servo_wn_radps: float = config_field(40.0, lo=0.0, lo_open=True, hi=500.0, unit="rad/s")
    servo_zeta: float = config_field(1.0, lo=0.1, hi=3.0)

    def __post_init__(self) -> None:
        for name in ("schedule_burn_fraction", "kp", "ki", "kd"):
            v = getattr(self, name)
            object.__setattr__(self, name, tuple(v) if isinstance(v, (list, tuple)) else (v,))
        check_fields(self, "")
        n = len(self.schedule_burn_fraction)
        for name in ("kp", "ki", "kd"):
            if len(getattr(self, name)) != n:
                raise ConfigError(
                    f"{name}: needs one value per breakpoint of schedule_burn_fraction "
                    f"({n}), got {len(getattr(self, name))}"
                )
        if any(np.diff(self.schedule_burn_fraction) <= 0):
            raise ConfigError(
                "schedule_burn_fraction: breakpoints must increase strictly, got "
                f"{list(self.schedule_burn_fraction)}"
            )

    @classmethod
    def load(cls, name_or_path: str = "pid", **overrides: Any) -> PIDConfig:
        """Built-in ``pid`` or a YAML path, with keyword overrides."""
        return load_config(cls, name_or_path, overrides)

    def gains(self, s: float) -> tuple[float, float, float]:
        """(kp, ki, kd) at burn fraction ``s`` (linear interpolation, held at the ends)."""
        x = self.schedule_burn_fraction
        return (
            float(np.interp(s, x, self.kp)),
            float(np.interp(s, x, self.ki)),
            float(np.interp(s, x, self.kd)),
        )


def bending_filter(cfg: PIDConfig, dt: float, action_mode: str = "angle") -> Any:
    """The bending filter: continuous prototype discretised at ``dt`` (python-control tf).

    ``action_mode="torque"`` uses ``torque_mode_filter_hz`` / ``torque_mode_filter_zeta``.
    """
    import control

    if cfg.filter_type == "none":
        return control.tf([1.0], [1.0], dt)
    torque = action_mode == "torque"
    w = 2 * math.pi * (cfg.torque_mode_filter_hz if torque else cfg.filter_hz)
    zeta = cfg.torque_mode_filter_zeta if torque else cfg.filter_zeta
    if cfg.filter_type == "lowpass":
        # F(s) = w^2 / (s^2 + 2 zeta w s + w^2)
        F = control.tf([w * w], [1.0, 2 * zeta * w, w * w])
    else:
        # notch: F(s) = (s^2 + 2 zeta d w s + w^2) / (s^2 + 2 zeta w s + w^2)
        z = zeta
        F = control.tf([1.0, 2 * z * cfg.notch_depth * w, w * w], [1.0, 2 * z * w, w * w])
    return control.c2d(F, dt, method="tustin", prewarp_frequency=min(w, 0.99 * math.pi / dt))


class _Biquad:
    """Direct form II transposed realisation of a discrete tf of order <= 2 (floats)."""

    def __init__(self, tf: Any) -> None:
        num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
        den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
        n = max(num.size, den.size)
        num = np.concatenate([np.zeros(n - num.size), num]) / den[0]
        den = np.concatenate([np.zeros(n - den.size), den]) / den[0]
        num = np.concatenate([num, np.zeros(3 - n)])
        den = np.concatenate([den, np.zeros(3 - n)])
        self.b = [float(v) for v in num]
        self.a = [float(v) for v in den]
        self.s1 = self.s2 = 0.0

    def reset(self, x0: float = 0.0) -> None:
        """Start at the steady state of a constant input ``x0``."""
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        dc = (b0 + b1 + b2) / (1.0 + a1 + a2)
        y = dc * x0
        self.s2 = b2 * x0 - a2 * y
        self.s1 = b1 * x0 - a1 * y + self.s2

    def __call__(self, x: float) -> float:
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        y = b0 * x + self.s1
        self.s1 = b1 * x - a1 * y + self.s2
        self.s2 = b2 * x - a2 * y
        return y


class PIDController:
    """Gain-scheduled PID pitch autopilot (see the module docstring).

    Parameters
    ----------
    config : gains and filter.
    actuator : action mode, limits and nozzle inertia (:meth:`Actuator.from_task`).
    dt : control interval (s), finite and in (0, 1]; must equal the env's.
    """

    name = "pid"
    observation_mode = "sensors"

    def __init__(self, config: PIDConfig, actuator: Actuator, dt: float) -> None:
        self.config = config
        self.actuator = actuator
        self.dt = check_dt(dt)
        if actuator.observation_mode != "sensors":
            raise ConfigError(
                f"observation_mode: the PID autopilot reads the sensors observation, got "
                f"{actuator.observation_mode!r}"
            )
        self._filter_tf = bending_filter(config, self.dt, actuator.action_mode)
        self._fg = _Biquad(self._filter_tf)
        self._fa = _Biquad(self._filter_tf)
        self._fatt = _Biquad(self._filter_tf)
        self._xlim = math.radians(config.integrator_limit_deg)
        self._lim = actuator.theta2_limit_rad
        self.reset()

    @classmethod
    def from_env(cls, env: Any, config: PIDConfig | None = None) -> PIDController:
        """For a (possibly wrapped) ``FlexRocket-v0`` env; config default: built-in ``pid``."""
        task = env.unwrapped.task
        return cls(config or PIDConfig.load(), Actuator.from_task(task), task.dt)

    def reset(self) -> None:
        """Zero the integrator and the filters."""
        self.xi = 0.0
        self._first = True
        self.last_cmd = 0.0

    def act(
        self, obs: NDArray[np.float32], info: dict[str, Any] | None = None
    ) -> NDArray[np.float32]:
        """Scaled action (shape (1,), float32) for one sensors observation."""
        cfg, act = self.config, self.actuator
        att = float(obs[0]) * 0.5 * math.pi
        gyro = float(obs[1]) * 0.1
        accel = float(obs[2]) * 9.80665
        e = float(obs[9]) * 0.1
        s = 1.0 - float(obs[10])
        if self._first:
            self._fg.reset(gyro)
            self._fa.reset(accel)
            self._fatt.reset(att)
            self._first = False
        g_f = self._fg(gyro)
        a_f = self._fa(accel)
        if cfg.filter_attitude:
            e = e + att - self._fatt(att)
        kp, ki, kd = cfg.gains(s)
        base = -kp * e + kd * g_f + cfg.load_relief_gain * a_f
        xi = self.xi + ki * e * self.dt
        xi = min(max(xi, -self._xlim), self._xlim)
        cmd = base - xi
        lim = self._lim
        if (cmd > lim and xi < self.xi) or (cmd < -lim and xi > self.xi):
            xi = self.xi  # conditional integration (anti-windup): do not wind further
            cmd = base - xi
        self.xi = xi
        cmd = min(max(cmd, -lim), lim)
        self.last_cmd = cmd
        a = output_stage(cmd, obs, act, cfg.servo_wn_radps, cfg.servo_zeta)
        return np.array([a], dtype=np.float32)

    # -- linear analysis ------------------------------------------------------------------
    def linear_controller(self, s: float) -> Any:
        """Frozen-gain discrete controller at burn fraction ``s`` as a python-control ss.

        Inputs (attitude_rad, gyro_radps, accel_mps2), output theta2_cmd_rad: the small-signal
        law d(cmd) = (kp + ki dt z/(z-1)) d(att) + kd F d(gyro) + k_lr F d(accel), about the
        nominal (the pitch error is e = ref - att, so d(e) = -d(att)).
        """
        import control

        cfg = self.config
        kp, ki, kd = cfg.gains(s)
        dt = self.dt
        z = control.tf([1.0, 0.0], [1.0], dt)
        pi = kp + ki * dt * z / (z - 1) if ki > 0 else control.tf([kp], [1.0], dt)
        F = self._filter_tf
        att = pi * F if cfg.filter_attitude else pi
        parts = [control.ss(att), control.ss(kd * F), control.ss(cfg.load_relief_gain * F)]
        # one input per part, summed output: block-diagonal realisation (no slycot needed)
        from scipy.linalg import block_diag

        A = block_diag(*[p.A for p in parts])
        B = block_diag(*[p.B for p in parts])
        C = np.hstack([p.C for p in parts])
        D = np.hstack([p.D for p in parts])
        return control.ss(
            A,
            B,
            C,
            D,
            dt,
            inputs=["attitude_rad", "gyro_radps", "accel_mps2"],
            outputs=["theta2_cmd_rad"],
            name="pid",
        )
