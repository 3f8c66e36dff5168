"""State vectors of the planar and the spatial kernel (SI)."""

from __future__ import annotations

from .fields import Field, Record

__all__ = ["STATE", "STATE_3D", "pitch_yaw_names"]


def _mu(mu: int) -> int:
    return mu


def pitch_yaw_names(mu: int, suffix: str, n_pitch: int | None = None) -> tuple[str, ...]:
    """Modal names of the 3-D state: ``n_pitch`` (default mu // 2) pitch-plane modes
    ``q1..``, then yaw-plane modes ``q1_yaw..``, each followed by ``suffix``."""
    npch = mu // 2 if n_pitch is None else n_pitch
    return tuple(f"q{i + 1}{suffix}" for i in range(npch)) + tuple(
        f"q{i + 1}_yaw{suffix}" for i in range(mu - npch)
    )


#: planar state ``y`` (length 8 + 2 mu), :mod:`flexrocket_env.dynamics.kernel`
STATE = Record(
    "state",
    (
        Field("x_m", unit="m", doc="inertial downrange position of O"),
        Field("y_m", unit="m", doc="inertial height of O"),
        Field("theta1_rad", unit="rad", doc="pitch theta1 of x1 from the horizontal"),
        Field("u1_mps", unit="m/s", doc="velocity of O along x1"),
        Field("u2_mps", unit="m/s", doc="velocity of O along y1"),
        Field("theta1_rate_radps", unit="rad/s", doc="pitch rate theta1_dot"),
        Field("theta2_rad", unit="rad", doc="nozzle angle theta2 relative to body 1"),
        Field("theta2_rate_radps", unit="rad/s", doc="nozzle rate theta2_dot"),
        Field("q", _mu, unit="m", doc="modal coordinates q_1..q_mu", item="q{i}_m"),
        Field("q_rate", _mu, unit="m/s", doc="modal rates", item="q{i}_rate_mps"),
    ),
)

#: spatial state ``y`` (length 17 + 2 mu), :mod:`flexrocket_env.dynamics.kernel3d`
STATE_3D = Record(
    "state_3d",
    (
        Field(
            "position_m",
            3,
            "m",
            doc="position of O: X downrange, Y up, Z = X x Y",
            item=lambda mu: ("x_m", "y_m", "z_m"),
        ),  # fmt: skip
        Field(
            "quat",
            4,
            doc="unit quaternion (scalar first) of frame 1: r = C(q) r_1",
            item=lambda mu: ("quat0", "quat1", "quat2", "quat3"),
        ),  # fmt: skip
        Field(
            "velocity_mps", 3, "m/s", doc="velocity of O in frame 1 (u1-u3)", item="u{i}_mps"
        ),  # fmt: skip
        Field(
            "omega_radps",
            3,
            "rad/s",
            doc="angular velocity of frame 1 in frame 1 (u4-u6)",
            item="omega{i}_radps",
        ),  # fmt: skip
        Field("yaw_gimbal_rad", unit="rad", doc="first gimbal rotation delta_1 about y1"),
        Field("theta2_rad", unit="rad", doc="second gimbal rotation delta_2 (planar theta2)"),
        Field("yaw_gimbal_rate_radps", unit="rad/s", doc="delta_1 rate"),
        Field("theta2_rate_radps", unit="rad/s", doc="delta_2 rate"),
        Field(
            "q",
            _mu,
            unit="m",
            doc="modal coordinates, pitch-plane modes first",
            item=lambda mu: pitch_yaw_names(mu, "_m"),
        ),  # fmt: skip
        Field(
            "q_rate",
            _mu,
            unit="m/s",
            doc="modal rates",
            item=lambda mu: pitch_yaw_names(mu, "_rate_mps"),
        ),  # fmt: skip
    ),
)
