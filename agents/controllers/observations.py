"""The controllers' one reader of the env's scaled observations, by name.

The env scales every observation entry (``flexrocket_env.envs.flex_rocket_v0``, Observation
Space table); the autopilots need them back in SI units.  :func:`sensors` and
:func:`full_state` undo the scaling of an (N, k) observation batch once, here, so no
controller re-types a scale.  The products are written as the controllers always computed
them (``o * 0.5 * pi`` is ``(o * 0.5) * pi``), which keeps their actions bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["SensorsObs", "FullStateObs", "sensors", "full_state", "N_SENSORS", "N_SENSORS_3D"]

#: entries of the planar ``sensors`` observation and of the 3-D one
N_SENSORS = 11
N_SENSORS_3D = 17
#: scale of an attitude entry (rad per unit)
_ATT = 0.5 * math.pi
_RATE = 0.1  # rad/s per unit (gyro); also rad per unit of the pitch error
_G0 = 9.80665  # m/s^2 per unit (accelerometer)

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SensorsObs:
    """A ``sensors`` observation batch in SI units; every field has shape (N,).

    ``theta2_scaled`` and ``theta2_rate_scaled`` stay in units of the gimbal angle and rate
    limits (the actuator scales them, :func:`agents.controllers.base.output_stage`).
    """

    attitude_rad: Array
    gyro_radps: Array
    accel_mps2: Array
    theta2_scaled: Array
    theta2_rate_scaled: Array
    pitch_error_rad: Array
    burn_fraction: Array


def sensors(obs: NDArray[np.floating]) -> SensorsObs:
    """Unscale an (N, 11) planar ``sensors`` observation batch (float64 results)."""
    o = np.asarray(obs, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != N_SENSORS:
        raise ValueError(
            f"obs: a batch of planar sensors observations of shape (N, {N_SENSORS}), got {o.shape}"
        )
    return SensorsObs(
        attitude_rad=o[:, 0] * 0.5 * math.pi,
        gyro_radps=o[:, 1] * _RATE,
        accel_mps2=o[:, 2] * _G0,
        theta2_scaled=o[:, 6],
        theta2_rate_scaled=o[:, 7],
        pitch_error_rad=o[:, 9] * _RATE,
        burn_fraction=1.0 - o[:, 10],
    )


def yaw_view(obs: NDArray[np.floating]) -> NDArray[np.float32]:
    """The mirrored yaw-plane observation of 3-D ``sensors`` observations, (N, 17) ->
    (N, 11) in the planar layout (see :mod:`agents.controllers.pid3d`)."""
    o = np.asarray(obs, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != N_SENSORS_3D:
        raise ValueError(
            f"obs: a batch of FlexRocket3D-v0 sensors observations of shape "
            f"(N, {N_SENSORS_3D}), got {o.shape}"
        )
    v = np.empty((o.shape[0], N_SENSORS))
    v[:, 0] = -o[:, 11] * _RATE / _ATT  # attitude -psi (planar scale pi/2)
    v[:, 1] = -o[:, 12]  # rate -omega_2
    v[:, 2] = o[:, 13]  # specific force along z1
    v[:, 3:6] = o[:, 3:6]  # altitude, speed, dynamic pressure
    v[:, 6] = -o[:, 14]  # gimbal -delta_1
    v[:, 7] = -o[:, 15]
    v[:, 8] = 0.0  # reference: zero yaw
    v[:, 9] = o[:, 11]  # reference - attitude = +psi (scale 0.1)
    v[:, 10] = o[:, 10]
    return v.astype(np.float32)


@dataclass(frozen=True)
class FullStateObs:
    """A planar ``full_state`` observation batch in SI units (fields (N,), modal (N, mu))."""

    x_m: Array
    y_m: Array
    theta1_rad: Array
    u1_mps: Array
    u2_mps: Array
    omega_radps: Array
    theta2_scaled: Array
    theta2_rate_scaled: Array
    q_m: Array
    qdot_mps: Array
    pitch_ref_rad: Array
    burn_fraction: Array


def full_state(obs: NDArray[np.floating], mu: int) -> FullStateObs:
    """Unscale an (N, 11 + 2 mu) planar ``full_state`` observation batch."""
    o = np.asarray(obs, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != 11 + 2 * mu:
        raise ValueError(
            f"obs: a batch of full_state observations of shape (N, {11 + 2 * mu}) for "
            f"{mu} modes, got {o.shape}"
        )
    j = 8 + 2 * mu
    return FullStateObs(
        x_m=o[:, 0] * 5e4,
        y_m=o[:, 1] * 5e4,
        theta1_rad=o[:, 2] * 0.5 * math.pi,
        u1_mps=o[:, 3] * 2e3,
        u2_mps=o[:, 4] * 100.0,
        omega_radps=o[:, 5] * _RATE,
        theta2_scaled=o[:, 6],
        theta2_rate_scaled=o[:, 7],
        q_m=o[:, 8 : 8 + mu] * _RATE,
        qdot_mps=o[:, 8 + mu : 8 + 2 * mu],
        pitch_ref_rad=o[:, j] * 0.5 * math.pi,
        burn_fraction=1.0 - o[:, j + 2],
    )
