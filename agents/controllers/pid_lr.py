"""PID with load relief (``pid_lr``): the gain-scheduled PID whose attitude command turns the
vehicle into the relative wind where the dynamic pressure is high (alpha feedback into the
attitude loop, the drift/load trade-off of launch-vehicle autopilots, e.g. NASA SP-8036).

Control law, once per control step, from the ``sensors`` observation (entries 0, 1, 2, 6,
7, 9, 10: attitude, rate gyro, lateral accelerometer, nozzle angle and rate, measured pitch
error, burn fraction; no true state)::

    r       = accel - c_delta(s) theta2             (aerodynamic part of the lateral
                                                     specific force at the IMU, m/s^2)
    alpha^  = F_lr(z) F(z) r / c_alpha(s)           (angle-of-attack estimate, rad)
    e'      = e + k_lr(s) alpha^                    (relieved pitch error, rad)
    cmd     = the PID of :mod:`.pid` on e'          (bending filter on gyro and attitude,
                                                     integrator on e')

The lateral specific force is the aerodynamic normal force plus the thrust's lateral
component over the mass; at quasi-static trim it is a_y = c_alpha alpha + c_delta theta2,
with c_alpha (N_alpha / m plus the lever-arm term of the aero moment at the IMU) and c_delta
(T / m plus its lever-arm term) read off the frozen rigid linear model
(:func:`flexrocket_env.linear.linear_model`; the flexible model with its modes statically
condensed gives them within 0.3 %), so alpha^ removes the thrust part and scales the rest:
accelerometer and nozzle angle measure alpha without knowing the wind.  With the offset in
the error (before the integrator) the loop holds theta = theta_ref + k_lr alpha in steady
state (alpha is atan(u2 / u1), so a larger pitch angle lowers it: the body turns into the
relative wind); as the body turns by dtheta, alpha falls by dtheta, so a wind angle alpha_w
leaves alpha = alpha_w / (1 + k_lr) (quasi-static) and the attitude gives way by
k_lr alpha_w / (1 + k_lr) (the drift of load relief: the pitch-tracking error grows where
k_lr is on).  The sign was checked in flight (the opposite one raises q alpha and ends the
severe episodes) and on the linear loop (tests/test_pid_lr.py).  ``k_lr(s)``, ``c_alpha(s)``,
``c_delta(s)`` are interpolated linearly over ``relief_burn_fraction`` (s = t / t_burn):
k_lr is zero at lift-off and burnout (low dynamic pressure, no load to relieve and an
ill-conditioned alpha^) and largest around max-q.  ``F_lr`` is a second-order low-pass at
``accel_filter_hz`` (0.1 Hz; Tustin, prewarped) in series with the PID's bending filter
``F``.  Why so slow (the diagnosis in the config file): the v1 peak bending load sits at
mid-body around max-q and is about 90 % the nozzle's side force (trim theta2 follows
alpha), so the relief helps through the trim alpha (the pitch program's own 1.5-2 deg and
the quasi-steady wind); a relief that follows the 2-4 s gusts must swing the nozzle to turn
the vehicle, and with the lag of a 0.4 Hz estimate (55-108 deg over 0.25-0.5 Hz) it swung
it out of phase with the gust and raised the dispersed peak load.  At 0.1 Hz the estimate
is -16 to -28 dB in the gust band: the gust is left to the attitude loop.  The slower
estimate costs lower gain margin, hence k_lr = 0.45 at max-q; pid_lr's torque-mode bending
filter is at 2.5 Hz (the PID's 3 Hz lets more attitude and gyro noise on the nozzle, about
a sixth of the PID's dispersed peak load).  The accelerometer also reads bending mode 1
(4.1 Hz at max-q) and the nozzle's inertial reaction, which F_lr removes.

Built-in config: ``configs/baselines/pid_lr.yaml`` (the PID gains of ``pid.yaml``; design,
margins and the evaluation there).  Batch-first like the PID (one filter state per row).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field

from ..filters import Biquad, bending_filter_tf
from .common import load_config
from .pid import PIDConfig, PIDController

__all__ = ["PIDLRConfig", "PIDLRController", "RELIEF_SCHEDULES", "MIN_ALPHA_ACCEL"]

#: the schedules over ``relief_burn_fraction`` (one value per breakpoint each)
RELIEF_SCHEDULES = ("load_relief_schedule", "alpha_accel_schedule", "nozzle_accel_schedule")
#: where k_lr > 0, |c_alpha| must be at least this (m/s^2 per rad): alpha^ divides by it
MIN_ALPHA_ACCEL = 0.5


@dataclass(frozen=True)
class PIDLRConfig(PIDConfig):
    """The PID's config plus the load-relief schedules (``configs/baselines/pid_lr.yaml``)."""

    relief_burn_fraction: tuple[float, ...] = config_field(
        (0.0, 1.0), lo=0.0, hi=1.0, doc="breakpoints t / t_burn of the load-relief schedules"
    )
    load_relief_schedule: tuple[float, ...] = config_field(
        (0.0, 0.0),
        lo=0.0,
        hi=20.0,
        unit="rad/rad",
        doc="k_lr: attitude given way per rad of estimated angle of attack",
    )
    alpha_accel_schedule: tuple[float, ...] = config_field(
        (-1.0, -1.0),
        lo=-1.0e3,
        hi=0.0,
        unit="m/s^2/rad",
        doc="c_alpha: lateral specific force at the IMU per rad of angle of attack (trim)",
    )
    nozzle_accel_schedule: tuple[float, ...] = config_field(
        (0.0, 0.0),
        lo=0.0,
        hi=1.0e3,
        unit="m/s^2/rad",
        doc="c_delta: lateral specific force at the IMU per rad of nozzle angle (trim)",
    )
    accel_filter_hz: float = config_field(
        1.0,
        lo=0.0,
        lo_open=True,
        hi=24.0,
        unit="Hz",
        doc="2nd-order low-pass on the accelerometer and nozzle angle of the alpha estimate",
    )
    accel_filter_zeta: float = config_field(0.7, lo=0.05, hi=2.0)

    def __post_init__(self) -> None:
        for name in ("relief_burn_fraction", *RELIEF_SCHEDULES):
            v = getattr(self, name)
            object.__setattr__(self, name, tuple(v) if isinstance(v, (list, tuple)) else (v,))
        super().__post_init__()
        check_fields(self, "")
        n = len(self.relief_burn_fraction)
        for name in RELIEF_SCHEDULES:
            if len(getattr(self, name)) != n:
                raise ConfigError(
                    f"{name}: needs one value per breakpoint of relief_burn_fraction ({n}), "
                    f"got {len(getattr(self, name))}"
                )
        if any(np.diff(self.relief_burn_fraction) <= 0):
            raise ConfigError(
                "relief_burn_fraction: breakpoints must increase strictly, got "
                f"{list(self.relief_burn_fraction)}"
            )
        for k, c in zip(self.load_relief_schedule, self.alpha_accel_schedule):
            if k > 0 and c > -MIN_ALPHA_ACCEL:
                raise ConfigError(
                    f"alpha_accel_schedule: must be <= -{MIN_ALPHA_ACCEL} where "
                    f"load_relief_schedule > 0 (the alpha estimate divides by it), got {c}"
                )
        if self.load_relief_gain != 0.0:
            raise ConfigError(
                "load_relief_gain: must be 0 in pid_lr (the relief is load_relief_schedule)"
            )

    @classmethod
    def load(cls, name_or_path: str = "pid_lr", **overrides: Any) -> PIDLRConfig:
        """Built-in ``pid_lr`` or a YAML path, with keyword overrides."""
        return load_config(cls, name_or_path, overrides)

    def relief(self, s: Any) -> tuple[Any, Any, Any]:
        """(k_lr, c_alpha, c_delta) at burn fraction ``s`` (linear interpolation, held at the
        ends; ``s`` a number or an array)."""
        x = self.relief_burn_fraction
        return (
            np.interp(s, x, self.load_relief_schedule),
            np.interp(s, x, self.alpha_accel_schedule),
            np.interp(s, x, self.nozzle_accel_schedule),
        )


class PIDLRController(PIDController):
    """The PID autopilot with scheduled load relief (see the module docstring)."""

    name = "pid_lr"
    #: the sensors the small-signal law reads (:meth:`linear_controller`; agents.margins)
    LINEAR_INPUTS = ("attitude_rad", "gyro_radps", "accel_mps2", "theta2_rad")

    def __init__(self, config: PIDLRConfig, *args: Any, **kwargs: Any) -> None:
        super().__init__(config, *args, **kwargs)
        self.relief_lowpass = Biquad(self.accel_tf, self.n)
        self.relief_bending = Biquad(self.filter_tf, self.n)
        #: the last angle-of-attack estimate alpha^ (rad, (N,))
        self.alpha_hat = np.zeros(self.n)

    def accel_filter_tf(self) -> Any:
        """F_lr: the low-pass of the alpha estimate (``accel_filter_hz``, Tustin prewarped, at
        the control rate)."""
        cfg = self.config
        return bending_filter_tf(
            "lowpass", cfg.accel_filter_hz, cfg.accel_filter_zeta, 0.1, self.dt
        )

    def load_relief(self, s: Any) -> Any:
        """No direct accelerometer term (the relief enters through the pitch error)."""
        return 0.0

    def attitude_offset(
        self, o: dict[str, Any], s: Any, a_f: Any, first: NDArray[np.bool_]
    ) -> NDArray[np.float64]:
        """k_lr(s) alpha^ (rad, (N,)); advances the relief filters, sets ``alpha_hat``."""
        k, c_alpha, c_delta = self.config.relief(s)
        # the aerodynamic part of the lateral specific force (m/s^2), then F_lr and F
        r = o["lateral_accelerometer"] - c_delta * o["nozzle_angle"]
        if first.any():
            self.relief_lowpass.reset(r, first)
            self.relief_bending.reset(r, first)
        r_f = self.relief_bending(self.relief_lowpass(r))
        # c_alpha <= -MIN_ALPHA_ACCEL wherever k > 0 (config check): only there it divides
        safe = np.where(k > 0.0, c_alpha, -1.0)
        self.alpha_hat = np.where(k > 0.0, r_f / safe, 0.0)
        return k * self.alpha_hat

    def linear_controller(self, s: float) -> Any:
        """Frozen-gain discrete controller at burn fraction ``s`` (python-control ss).

        Inputs :data:`LINEAR_INPUTS`, output theta2_cmd_rad:
        d(cmd) = PI (F d(att) - (k_lr / c_alpha) F_lr F (d(accel) - c_delta d(theta2)))
        + kd F d(gyro), PI = kp + ki dt z/(z-1) (from e' = e + k_lr alpha^,
        cmd = -(kp e' + xi); one integrator on the sum, as in :meth:`command`).
        """
        import control
        from scipy.linalg import block_diag

        cfg = self.config
        kp, ki, kd = cfg.gains(s)
        k, c_alpha, c_delta = (float(v) for v in cfg.relief(s))
        g = -k / c_alpha if k > 0 else 0.0
        dt = self.dt
        z = control.tf([1.0, 0.0], [1.0], dt)
        pi = kp + ki * dt * z / (z - 1) if ki > 0 else control.tf([kp], [1.0], dt)
        F = self.filter_tf
        Fa = control.ss(F if cfg.filter_attitude else control.tf([1.0], [1.0], dt))
        # the PI acts on the sum of the filtered attitude and the relief signal (one
        # integrator, as in command()): inputs (att, gyro, accel, theta2) -> v -> PI
        r = control.ss(self.accel_tf * F * g)
        mix = np.array([[0.0, 1.0, -c_delta]])  # (att, accel, theta2) -> relief input
        v = control.ss(
            block_diag(Fa.A, r.A),
            block_diag(Fa.B, r.B @ mix[:, 1:]),
            np.hstack([Fa.C, r.C]),
            np.hstack([Fa.D, r.D @ mix[:, 1:]]),
            dt,
        )
        pv = control.series(v, control.ss(pi))  # (att, accel, theta2) -> PI v
        gy = control.ss(kd * F)
        A = block_diag(pv.A, gy.A)
        B = np.zeros((A.shape[0], 4))
        B[: pv.nstates, [0, 2, 3]] = pv.B
        B[pv.nstates :, [1]] = gy.B
        C = np.hstack([pv.C, gy.C])
        D = np.zeros((1, 4))
        D[:, [0, 2, 3]] = pv.D
        D[:, [1]] = gy.D
        return control.ss(
            A,
            B,
            C,
            D,
            dt,
            inputs=list(self.LINEAR_INPUTS),
            outputs=["theta2_cmd_rad"],
            name="pid_lr",
        )
