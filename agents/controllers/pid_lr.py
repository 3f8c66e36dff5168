"""PID with load relief (``pid_lr``): the gain-scheduled PID plus scheduled accelerometer
feedback that turns the nozzle into the wind where the dynamic pressure is high.

    cmd = -(kp e + xi) + kd F(gyro) + k_lr(s) F(accel)

``F`` is the PID's bending filter on the gyro; the accelerometer goes through a second-order
low-pass at ``accel_filter_hz`` (1 Hz) instead: through the 3 Hz bending filter the
accelerometer loop feeds bending mode 1 back and the frozen-time linear loop at max-q is
unstable (+12.6 dB at mode 1 with a peak gain of 0.005),
``k_lr(s)`` the load-relief gain (rad of nozzle per m/s^2 of lateral specific force) at the
burn fraction s = t / t_burn, interpolated over the PID's breakpoints: zero at lift-off,
largest around max-q (s = 0.48 for ``paper_high_flex``), zero again at burnout, where q is
small and the relief would only erode the margins.  Built-in config:
``configs/baselines/pid_lr.yaml`` (the PID gains of ``pid.yaml``; margins there, from the
planar linear model, :mod:`agents.margins`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flexrocket_env.dynamics.params import ConfigError, check_fields, config_field

from ..filters import bending_filter_tf
from .common import load_config
from .pid import PIDConfig, PIDController

__all__ = ["PIDLRConfig", "PIDLRController"]


@dataclass(frozen=True)
class PIDLRConfig(PIDConfig):
    """The PID's config plus the load-relief schedule (``configs/baselines/pid_lr.yaml``)."""

    load_relief_schedule: tuple[float, ...] = config_field(
        (0.0, 0.0),
        lo=-1.0,
        hi=1.0,
        unit="rad/(m/s^2)",
        doc="load-relief gain at each breakpoint of schedule_burn_fraction",
    )
    accel_filter_hz: float = config_field(
        1.0,
        lo=0.0,
        lo_open=True,
        hi=24.0,
        unit="Hz",
        doc="2nd-order low-pass on the accelerometer (instead of the bending filter: load "
        "relief is a low-frequency loop and must not feed bending mode 1 back)",
    )
    accel_filter_zeta: float = config_field(0.7, lo=0.05, hi=2.0)

    def __post_init__(self) -> None:
        v = self.load_relief_schedule
        object.__setattr__(
            self, "load_relief_schedule", tuple(v) if isinstance(v, (list, tuple)) else (v,)
        )
        super().__post_init__()
        check_fields(self, "")
        n = len(self.schedule_burn_fraction)
        if len(self.load_relief_schedule) != n:
            raise ConfigError(
                f"load_relief_schedule: needs one value per breakpoint of "
                f"schedule_burn_fraction ({n}), got {len(self.load_relief_schedule)}"
            )
        if self.load_relief_gain != 0.0:
            raise ConfigError(
                "load_relief_gain: must be 0 in pid_lr (the gain is load_relief_schedule)"
            )

    @classmethod
    def load(cls, name_or_path: str = "pid_lr", **overrides: Any) -> PIDLRConfig:
        """Built-in ``pid_lr`` or a YAML path, with keyword overrides."""
        return load_config(cls, name_or_path, overrides)


class PIDLRController(PIDController):
    """The PID autopilot with scheduled load relief (see the module docstring)."""

    name = "pid_lr"

    def accel_filter_tf(self) -> Any:
        """The load-relief low-pass (``accel_filter_hz``, Tustin prewarped, at the control
        rate): it replaces the bending filter on this path (at 1 Hz it attenuates mode 1 by
        more than the 3 Hz bending filter)."""
        cfg = self.config
        return bending_filter_tf(
            "lowpass", cfg.accel_filter_hz, cfg.accel_filter_zeta, 0.1, self.dt
        )

    def load_relief(self, s: Any) -> Any:
        """k_lr(s): the schedule interpolated at burn fraction ``s`` (held at the ends)."""
        cfg = self.config
        return np.interp(s, cfg.schedule_burn_fraction, cfg.load_relief_schedule)
