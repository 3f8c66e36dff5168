"""Observations: entry = value / scale, clipped to +-10 (scales declared here only).

A string scale is the name of a task constant (:data:`.task.TASK`).  The 3-D ``sensors``
observation extends the planar one (entries 0-10 the pitch plane, same names).
"""

from __future__ import annotations

import math

from .fields import Field, Record
from .state import pitch_yaw_names

__all__ = ["SENSORS", "SENSORS_3D", "FULL_STATE", "FULL_STATE_3D", "G0"]

#: standard gravity (m/s^2), the accelerometer scale
G0 = 9.80665
HALF_PI = 0.5 * math.pi


def _mu(mu: int) -> int:
    return mu


_REF = Field("pitch_reference", unit="rad", scale=HALF_PI, scale_doc="pi/2",
             doc="pitch program reference", typical="0.7 .. 1")  # fmt: skip
_TTB = Field("time_to_burnout_fraction", unit="s", scale="burn_time_s", scale_doc="t_burn",
             doc="time to burnout / burn time", typical="0 .. 1")  # fmt: skip
_LIM = dict(scale="theta2_limit_rad", scale_doc="theta2 limit")
_RATE = dict(scale="rate_limit_radps", scale_doc="rate limit")

SENSORS = Record(
    "sensors",
    (
        Field("attitude_at_sensor", unit="rad", scale=HALF_PI, scale_doc="pi/2",
              doc="IMU attitude theta1 + sum phi_i'(x_s) q_i + noise", typical="0.7 .. 1"),
        Field("rate_gyro_at_sensor", unit="rad/s", scale=0.1,
              doc="gyro theta1_dot + sum phi_i'(x_s) q_i_dot + noise", typical="-1 .. 1"),
        Field("lateral_accelerometer", unit="m/s^2", scale=G0,
              doc="lateral specific force along y1 at x_s", typical="-1 .. 1"),
        Field("altitude", unit="m", scale=5.0e4, scale_doc="5e4", doc="altitude",
              typical="0 .. 1"),
        Field("speed", unit="m/s", scale=2.0e3, scale_doc="2e3",
              doc="speed of the gimbal point", typical="0 .. 1"),
        Field("dynamic_pressure", unit="Pa", scale=6.0e4, scale_doc="6e4",
              doc="dynamic pressure", typical="0 .. 1"),
        Field("nozzle_angle", unit="rad", doc="nozzle angle theta2", typical="-1 .. 1", **_LIM),
        Field("nozzle_rate", unit="rad/s", doc="nozzle rate", typical="-1 .. 1", **_RATE),
        _REF,
        Field("pitch_error_measured", unit="rad", scale=0.1,
              doc="reference - IMU attitude (unscaled)", typical="-3 .. 3"),
        _TTB,
    ),
)  # fmt: skip

SENSORS_3D = SENSORS.extend(
    "sensors_3d",
    (
        Field("yaw_attitude_at_sensor", unit="rad", scale=0.1,
              doc="IMU yaw attitude: phi_y + elastic rotation about y1 + noise"),
        Field("yaw_rate_gyro_at_sensor", unit="rad/s", scale=0.1,
              doc="yaw gyro omega_2 + elastic rotation rate + noise"),
        Field("lateral_accelerometer_z", unit="m/s^2", scale=G0,
              doc="specific force along z1 at the IMU"),
        Field("yaw_nozzle_angle", unit="rad", doc="yaw gimbal angle delta_1", **_LIM),
        Field("yaw_nozzle_rate", unit="rad/s", doc="yaw gimbal rate", **_RATE),
        Field("roll_rate", unit="rad/s", scale=0.1, doc="roll rate omega_1"),
    ),
)  # fmt: skip

_TAIL_2D = (_REF, Field("pitch_error", unit="rad", scale=0.1, doc="true pitch error"), _TTB)

FULL_STATE = Record(
    "full_state",
    (
        Field("x", unit="m", scale=5.0e4, doc="downrange position"),
        Field("y", unit="m", scale=5.0e4, doc="height"),
        Field("theta1", unit="rad", scale=HALF_PI, scale_doc="pi/2", doc="pitch"),
        Field("u1", unit="m/s", scale=2.0e3, doc="velocity along x1"),
        Field("u2", unit="m/s", scale=100.0, doc="velocity along y1"),
        Field("theta1_rate", unit="rad/s", scale=0.1, doc="pitch rate"),
        Field("theta2", unit="rad", doc="nozzle angle", **_LIM),
        Field("theta2_rate", unit="rad/s", doc="nozzle rate", **_RATE),
        Field("q", _mu, unit="m", scale=0.1, doc="modal coordinates", item="q{i}"),
        Field("q_rate", _mu, unit="m/s", scale=1.0, doc="modal rates", item="q{i}_rate"),
    )
    + _TAIL_2D,
)

FULL_STATE_3D = Record(
    "full_state_3d",
    (
        Field("position", 3, unit="m", scale=5.0e4, doc="position of O",
              item=lambda mu: ("x", "y", "z")),
        Field("quat", 4, doc="attitude quaternion",
              item=lambda mu: ("quat0", "quat1", "quat2", "quat3")),
        Field("u1", unit="m/s", scale=2.0e3, doc="velocity along x1"),
        Field("u2", unit="m/s", scale=100.0, doc="velocity along y1"),
        Field("u3", unit="m/s", scale=100.0, doc="velocity along z1"),
        Field("omega", 3, unit="rad/s", scale=0.1, doc="angular velocity (body)",
              item="omega{i}"),
        Field("theta2", unit="rad", doc="pitch gimbal angle delta_2", **_LIM),
        Field("yaw_gimbal", unit="rad", doc="yaw gimbal angle delta_1", **_LIM),
        Field("theta2_rate", unit="rad/s", doc="delta_2 rate", **_RATE),
        Field("yaw_gimbal_rate", unit="rad/s", doc="delta_1 rate", **_RATE),
        Field("q", _mu, unit="m", scale=0.1, doc="modal coordinates (pitch-plane first)",
              item=lambda mu: pitch_yaw_names(mu, "")),
        Field("q_rate", _mu, unit="m/s", scale=1.0, doc="modal rates",
              item=lambda mu: pitch_yaw_names(mu, "_rate")),
        _REF,
        Field("pitch_error", unit="rad", scale=0.1, doc="true pitch error"),
        Field("yaw_error", unit="rad", scale=0.1, doc="true yaw error"),
        _TTB,
    ),
)  # fmt: skip
