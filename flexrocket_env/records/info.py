"""Diagnostics row ``info`` of one rocket (SI); ``info`` dict keys are the field names.

The 3-D row extends the planar one: a name means the same quantity, at the same index, in
both envs.
"""

from __future__ import annotations

from .fields import Field, Record

__all__ = ["INFO", "INFO_3D", "INFO_V1", "INFO_3D_V1", "LOADS_INFO", "RENDER_HISTORY"]

INFO = Record(
    "info",
    (
        Field("time_s", unit="s", doc="time since lift-off"),
        Field("theta1_rad", unit="rad", doc="pitch of the body axis"),
        Field("pitch_ref_rad", unit="rad", doc="pitch program reference"),
        Field("pitch_error_rad", unit="rad", doc="true pitch error (reference - pitch)"),
        Field("qbar_Pa", unit="Pa", doc="dynamic pressure"),
        Field("alpha_rad", unit="rad", doc="angle of attack (3-D: total)"),
        Field("qalpha_Pa_rad", unit="Pa rad", doc="q alpha"),
        Field("root_moment_Nm", unit="N m", doc="root bending moment (3-D: resultant)"),
        Field("gimbal_torque_Nm", unit="N m", doc="(pitch) gimbal torque, mean over the step"),
        Field("theta2_rad", unit="rad", doc="(pitch) nozzle angle"),
        Field("theta2_rate_radps", unit="rad/s", doc="(pitch) nozzle rate"),
        Field("altitude_m", unit="m", doc="height of O"),
        Field("speed_mps", unit="m/s", doc="speed of O"),
        Field("wind_mps", unit="m/s", doc="horizontal wind speed"),
        Field("tip_deflection_m", unit="m", doc="elastic nose deflection (pitch plane)"),
        Field("downrange_m", unit="m", doc="downrange position of O"),
    ),
)

INFO_3D = INFO.extend(
    "info_3d",
    (
        Field("yaw_rad", unit="rad", doc="yaw of the body axis"),
        Field("yaw_error_rad", unit="rad", doc="true yaw error"),
        Field("roll_rad", unit="rad", doc="roll angle"),
        Field("roll_rate_radps", unit="rad/s", doc="roll rate omega_1"),
        Field("attitude_error_rad", unit="rad", doc="sqrt(pitch error^2 + yaw error^2)"),
        Field("root_moment_pitch_Nm", unit="N m", doc="root moment of the pitch-plane modes"),
        Field("root_moment_yaw_Nm", unit="N m", doc="root moment of the yaw-plane modes"),
        Field("yaw_gimbal_torque_Nm", unit="N m", doc="yaw gimbal torque"),
        Field("yaw_gimbal_rad", unit="rad", doc="yaw gimbal angle delta_1"),
        Field("yaw_gimbal_rate_radps", unit="rad/s", doc="yaw gimbal rate"),
        Field("wind_x_mps", unit="m/s", doc="wind along X"),
        Field("wind_z_mps", unit="m/s", doc="wind along Z"),
        Field("tip_deflection_z_m", unit="m", doc="elastic nose deflection (yaw plane)"),
        Field("crossrange_m", unit="m", doc="crossrange position of O"),
    ),
)

#: the station-load entries of the v1 envs (after the v0 row: a v0 name keeps its slot)
LOADS_INFO = (
    Field(
        "bending_moment_max_Nm",
        unit="N m",
        doc="largest |M(x)| over the stations and the RK4 substeps of the step (force "
        "summation; 3-D: resultant of the two planes)",
    ),
    Field("bending_moment_station_m", unit="m", doc="station of bending_moment_max_Nm from O"),
    Field(
        "bending_load_frac",
        doc="largest |M(x)| / M_allow(x) over the stations and substeps (the v1 limit is 1)",
    ),
)

#: ``FlexRocket-v1`` info row: the v0 row, then the station loads
INFO_V1 = INFO.extend("info_v1", LOADS_INFO)
#: ``FlexRocket3D-v1`` info row: the 3-D v0 row, then the station loads
INFO_3D_V1 = INFO_3D.extend("info_3d_v1", LOADS_INFO)

#: the info fields the renderer plots over time, in its column order
RENDER_HISTORY = ("time_s", "theta1_rad", "pitch_ref_rad", "qalpha_Pa_rad", "root_moment_Nm")
