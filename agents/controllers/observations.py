"""The controllers' one reader of the env's scaled observations: by name, through the
declared records (:mod:`flexrocket_env.records`: :data:`~flexrocket_env.records.SENSORS`,
:data:`~flexrocket_env.records.SENSORS_3D`, :data:`~flexrocket_env.records.FULL_STATE`).

No controller re-types a scale: :func:`sensors` and :func:`full_state` unscale an (N, k)
observation batch with the declared scales (the symbolic ones, gimbal limits and burn time,
from the controller's :class:`~agents.controllers.common.Actuator`) and add the burn
fraction s = t / t_burn read from the scaled time-to-burnout entry.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.records import FULL_STATE, SENSORS, SENSORS_3D

from .common import NUMPY_OPS, Actuator, ArrayOps

__all__ = ["N_SENSORS", "N_SENSORS_3D", "full_state", "sensors", "yaw_view"]

#: entries of the planar ``sensors`` observation and of the 3-D one
N_SENSORS = SENSORS.size()
N_SENSORS_3D = SENSORS_3D.size()
_TTB = SENSORS.index("time_to_burnout_fraction")


def _symbols(act: Actuator) -> dict[str, float]:
    return {
        "theta2_limit_rad": act.theta2_limit_rad,
        "rate_limit_radps": act.rate_limit_radps,
        "burn_time_s": act.burn_time_s,
    }


def _batch(obs: NDArray[np.floating], k: int, what: str) -> NDArray[np.float64]:
    o = np.asarray(obs, dtype=np.float64)
    if o.ndim != 2 or o.shape[1] != k:
        raise ValueError(f"obs: a batch of {what} observations of shape (N, {k}), got {o.shape}")
    return o


def sensors(obs: NDArray[np.floating], act: Actuator, ops: ArrayOps = NUMPY_OPS) -> dict[str, Any]:
    """``{SENSORS field: value (N,) in SI units}`` of an (N, 11) planar ``sensors`` batch,
    plus ``burn_fraction`` (N,); ``obs`` of the array library of ``ops`` (default numpy)."""
    if ops is NUMPY_OPS:
        o = _batch(obs, N_SENSORS, "planar sensors")
        v = SENSORS.unscale(o, 0, _symbols(act))
    else:  # another array library: the same products, entry by entry
        o = ops.as_float64(obs)
        if o.ndim != 2 or o.shape[1] != N_SENSORS:
            raise ValueError(f"obs: planar sensors of shape (N, {N_SENSORS}), got {o.shape}")
        sc = SENSORS.scales(0, _symbols(act))
        v = {n: o[:, i] * float(sc[i]) for i, n in enumerate(SENSORS.names)}
    v["burn_fraction"] = 1.0 - o[:, _TTB]
    return v


def full_state(obs: NDArray[np.floating], act: Actuator, mu: int) -> dict[str, Any]:
    """``{FULL_STATE field: value in SI units}`` of an (N, 11 + 2 mu) planar ``full_state``
    batch (modal blocks (N, mu)), plus ``burn_fraction`` (N,)."""
    o = _batch(obs, FULL_STATE.size(mu), f"full_state ({mu} modes)")
    v = FULL_STATE.unscale(o, mu, _symbols(act))
    v["burn_fraction"] = 1.0 - o[:, FULL_STATE.index("time_to_burnout_fraction", mu)]
    return v


#: the yaw-plane entry of 3-D ``sensors`` each planar entry of the mirrored view takes,
#: with its sign (rotations change sign under the mirror y1 <-> z1, translations do not)
_MIRROR = {
    "rate_gyro_at_sensor": ("yaw_rate_gyro_at_sensor", -1.0),
    "lateral_accelerometer": ("lateral_accelerometer_z", 1.0),
    "nozzle_angle": ("yaw_nozzle_angle", -1.0),
    "nozzle_rate": ("yaw_nozzle_rate", -1.0),
}
_SHARED = ("altitude", "speed", "dynamic_pressure", "time_to_burnout_fraction")
if SENSORS.field("pitch_error_measured").scale != SENSORS_3D.field("yaw_attitude_at_sensor").scale:
    raise ImportError("records: yaw_view needs the yaw attitude scaled like the pitch error")


def yaw_view(obs: NDArray[np.floating]) -> NDArray[np.float32]:
    """The mirrored yaw-plane observation of 3-D ``sensors`` observations, (N, 17) ->
    (N, 11) in the planar layout (see :mod:`agents.controllers.pid3d`): attitude -psi, rate
    -omega_2, gimbal -delta_1, reference zero yaw, so the planar law applies unchanged."""
    o = _batch(obs, N_SENSORS_3D, "FlexRocket3D-v0 sensors")
    at3, at = SENSORS_3D.at, SENSORS.at
    psi_scale = SENSORS_3D.field("yaw_attitude_at_sensor").scale
    att_scale = SENSORS.field("attitude_at_sensor").scale
    v = np.empty((o.shape[0], N_SENSORS))
    # attitude -psi, rescaled from the yaw entry's scale to the planar attitude's
    v[:, at.attitude_at_sensor] = -o[:, at3.yaw_attitude_at_sensor] * psi_scale / att_scale
    for planar, (yaw, sign) in _MIRROR.items():
        v[:, getattr(at, planar)] = sign * o[:, getattr(at3, yaw)]
    for name in _SHARED:
        v[:, getattr(at, name)] = o[:, getattr(at3, name)]
    v[:, at.pitch_reference] = 0.0  # reference: zero yaw
    # reference - attitude = +psi (the yaw entry's scale is the pitch error's, checked below)
    v[:, at.pitch_error_measured] = o[:, at3.yaw_attitude_at_sensor]
    return v.astype(np.float32)
