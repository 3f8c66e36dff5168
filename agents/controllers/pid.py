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
(:func:`agents.controllers.common.servo_torque`).  Works with ``observation_mode="sensors"``.

The law is written once, over the rows of an (N, 11) observation batch (one integrator and
one set of filter states per row); a single env is N = 1.  Row by row the floating-point
operations are those of a scalar implementation, so a rocket's actions do not depend on its
batch (tests/test_montecarlo.py checks a batch against single rockets bit for bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field

from ..filters import Biquad, bending_filter_tf
from .base import reset_rows
from .common import NUMPY_OPS, Actuator, ArrayOps, check_dt, load_config, output_stage
from .observations import sensors

__all__ = ["PIDConfig", "PIDController", "bending_filter"]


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
    torque = action_mode == "torque"
    hz = cfg.torque_mode_filter_hz if torque else cfg.filter_hz
    zeta = cfg.torque_mode_filter_zeta if torque else cfg.filter_zeta
    return bending_filter_tf(cfg.filter_type, hz, zeta, cfg.notch_depth, dt)


class PIDController:
    """Gain-scheduled PID pitch autopilots on N rockets (see the module docstring).

    Parameters
    ----------
    config : gains and filter.
    actuator : action mode, limits and nozzle inertia (:meth:`Actuator.from_task`).
    dt : control interval (s), finite and in (0, 1]; must equal the env's.
    n : number of rows N (rockets flown at once).
    ops : the array operations of the law (default numpy).  With another library's
        (:class:`~agents.controllers.common.ArrayOps`; torch in
        :mod:`flexrocket_env.torchdyn.closed_loop`) the same law runs on its tensors, with
        ``gain_table`` (kp, ki, kd at the schedule's breakpoints) replaceable by tensors to
        differentiate through; the state (``xi``, the filters') is then set from a numpy
        controller's mid-flight state (a first step, which starts the filters, is numpy only).
    """

    name = "pid"
    observation_mode = "sensors"

    def __init__(
        self,
        config: PIDConfig,
        actuator: Actuator,
        dt: float,
        n: int = 1,
        ops: ArrayOps = NUMPY_OPS,
    ) -> None:
        self.config = config
        self.ops = ops
        #: (kp, ki, kd) at the breakpoints of ``schedule_burn_fraction`` (the config's)
        self.gain_table: tuple[Any, Any, Any] = (config.kp, config.ki, config.kd)
        self.actuator = actuator
        self.dt = check_dt(dt)
        if actuator.observation_mode != "sensors":
            raise ConfigError(
                f"observation_mode: the PID autopilot reads the sensors observation, got "
                f"{actuator.observation_mode!r}"
            )
        if isinstance(n, bool) or int(n) != n or n < 1:
            raise ConfigError(f"n: the number of rows must be a whole number >= 1, got {n!r}")
        self.n = int(n)
        self.filter_tf = bending_filter(config, self.dt, actuator.action_mode)
        #: the accelerometer's filter (the bending filter; pid_lr adds a low-pass)
        self.accel_tf = self.accel_filter_tf()
        self.gyro_filter = Biquad(self.filter_tf, self.n)
        self.accel_filter = Biquad(self.accel_tf, self.n)
        self.attitude_filter = Biquad(self.filter_tf, self.n)
        self.integrator_limit_rad = math.radians(config.integrator_limit_deg)
        self.limit_rad = actuator.theta2_limit_rad
        self.xi = np.zeros(self.n)
        self.last_cmd = np.zeros(self.n)
        self._first = np.ones(self.n, dtype=bool)

    @classmethod
    def from_env(cls, env: Any, config: PIDConfig | None = None) -> PIDController:
        """For a (possibly wrapped) ``FlexRocket-v0`` env, or its vector env (one row per
        sub-env); config default: built-in ``pid``."""
        task = env.unwrapped.task
        n = getattr(env, "num_envs", 1)
        return cls(config or PIDConfig.load(), Actuator.from_task(task), task.dt, n)

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """Zero the integrator and restart the filters of the rows in ``mask`` (default all)."""
        rows = reset_rows(self.n, mask)
        self.xi[rows] = 0.0
        self._first[rows] = True
        self.last_cmd[rows] = 0.0

    def command(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """Nozzle-angle commands (N,) in rad, within the limit, for (N, 11) sensors
        observations; advances the integrators and filters (also sets ``last_cmd``)."""
        cfg, ops = self.config, self.ops
        o = sensors(obs, self.actuator, ops)
        att = o["attitude_at_sensor"]
        if att.shape[0] != self.n:
            raise ValueError(f"obs: {self.n} rows expected, got {att.shape[0]}")
        gyro, accel = o["rate_gyro_at_sensor"], o["lateral_accelerometer"]
        e, s = o["pitch_error_measured"], o["burn_fraction"]
        first = self._first.copy()
        if first.any():
            self.gyro_filter.reset(gyro, first)
            self.accel_filter.reset(accel, first)
            self.attitude_filter.reset(att, first)
            self._first[:] = False
        g_f = self.gyro_filter(gyro)
        a_f = self.accel_filter(accel)
        off = self.attitude_offset(o, s, a_f, first)
        if off is not None:  # pid_lr: the load-relief offset of the attitude error
            e = e + off
        if cfg.filter_attitude:
            e = e + att - self.attitude_filter(att)
        x = cfg.schedule_burn_fraction
        kp = ops.interp(s, x, self.gain_table[0])
        ki = ops.interp(s, x, self.gain_table[1])
        kd = ops.interp(s, x, self.gain_table[2])
        base = -kp * e + kd * g_f + self.load_relief(s) * a_f
        xlim, lim = self.integrator_limit_rad, self.limit_rad
        xi = self.xi + ki * e * self.dt
        xi = ops.clip(xi, -xlim, xlim)
        cmd = base - xi
        # conditional integration (anti-windup): do not wind further into saturation
        hold = ((cmd > lim) & (xi < self.xi)) | ((cmd < -lim) & (xi > self.xi))
        xi = ops.where(hold, self.xi, xi)
        cmd = ops.where(hold, base - xi, cmd)
        self.xi = xi
        cmd = ops.clip(cmd, -lim, lim)
        self.last_cmd = cmd
        return cmd

    def accel_filter_tf(self) -> Any:
        """The filter of the accelerometer path: the bending filter."""
        return self.filter_tf

    def attitude_offset(self, o: dict[str, Any], s: Any, a_f: Any, first: NDArray[np.bool_]) -> Any:
        """Offset added to the pitch error before the PID (rad, (N,)), from the sensors
        ``o``, the burn fraction ``s``, the filtered accelerometer ``a_f`` and the rows
        restarting this step ``first``; None in the plain PID (pid_lr: load relief)."""
        return None

    def load_relief(self, s: Any) -> Any:
        """Load-relief gain on the filtered accelerometer at burn fraction ``s`` (rad per
        m/s^2): the config's constant ``load_relief_gain`` (scheduled in ``pid_lr``)."""
        return self.config.load_relief_gain

    def output(self, cmd: NDArray[np.float64], obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Scaled actions (N, 1) float32 of nozzle-angle commands ``cmd`` (N,), rad, clipped
        to the limit (``angle``: cmd / limit; ``torque``: the inner servo on the measured
        nozzle angle and rate of ``obs``)."""
        cfg, ops = self.config, self.ops
        lim = self.limit_rad
        cmd = ops.clip(ops.as_float64(cmd), -lim, lim)
        o = sensors(obs, self.actuator, ops)
        a = output_stage(
            cmd,
            o["nozzle_angle"],
            o["nozzle_rate"],
            self.actuator,
            cfg.servo_wn_radps,
            cfg.servo_zeta,
            ops,
        )
        return ops.as_float32(a).reshape(-1, 1)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Scaled actions, shape (N, 1) float32, for sensors observations of shape (N, 11)."""
        return self.output(self.command(obs), obs)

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
        klr = float(self.load_relief(s))
        dt = self.dt
        z = control.tf([1.0, 0.0], [1.0], dt)
        pi = kp + ki * dt * z / (z - 1) if ki > 0 else control.tf([kp], [1.0], dt)
        F = self.filter_tf
        att = pi * F if cfg.filter_attitude else pi
        parts = [control.ss(att), control.ss(kd * F), control.ss(klr * self.accel_tf)]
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
