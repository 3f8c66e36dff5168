"""Noise-free sensor and load outputs of the planar env, batched in torch.

The torch twin of the measurement part of ``flexrocket_env.envs._kernels._measure``: the IMU
at the station x_s (attitude, rate gyro, lateral specific force), the root bending moment,
the nose deflection and the air data, from the state, the input held over the step and the
episode constants (records.EPISODE: station, mode slopes and shapes at the station, root
moment per unit modal coordinate).  The env adds its sensor noise on top; here the outputs
are the noise-free model (a likelihood or a least-squares fit puts the noise in the cost).
"""

from __future__ import annotations

import torch
from torch import Tensor

from ..records import INFO, SENSORS
from ._batch import EPISODE, E, P, S, as_batch, param_block, state_block
from .kernel import rhs
from .loads import air_data

__all__ = ["OUTPUTS", "measure"]

#: names of the outputs of :func:`measure` (the env's observation and info names)
OUTPUTS = (
    "attitude_at_sensor",
    "rate_gyro_at_sensor",
    "lateral_accelerometer",
    "qbar_Pa",
    "alpha_rad",
    "qalpha_Pa_rad",
    "root_moment_Nm",
    "tip_deflection_m",
    "speed_mps",
)
_unknown = [n for n in OUTPUTS if n not in SENSORS.names + INFO.names]
if _unknown:  # pragma: no cover - a renamed record field must be renamed here too
    raise ImportError(f"sensors.OUTPUTS: not in records.SENSORS or records.INFO: {_unknown}")


def measure(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    d: Tensor,
    mode: int,
    u: Tensor | float,
    wind: Tensor | float = 0.0,
) -> dict[str, Tensor]:
    """Sensor and load outputs of a batch of N rockets, ``{name: (N,) tensor}`` in SI.

    Parameters
    ----------
    t, y, p, mode, u, wind : as :func:`.kernel.rhs` (``u`` the input held over the step: the
        accelerometer sees the state derivative under it).
    d : episode constants, (EPISODE.size(mu),) or (N, EPISODE.size(mu)), layout
        :data:`flexrocket_env.records.EPISODE` (only the station entries are read).

    Returns
    -------
    ``attitude_at_sensor`` theta1 + sum phi_i'(x_s) q_i (rad), ``rate_gyro_at_sensor``
    theta1_dot + sum phi_i'(x_s) qdot_i (rad/s), ``lateral_accelerometer`` specific force
    along y1 at x_s (m/s^2), ``qbar_Pa``, ``alpha_rad``, ``qalpha_Pa_rad`` (qbar |alpha|),
    ``root_moment_Nm`` sum EI phi_i''(0) q_i, ``tip_deflection_m`` sum phi_i(L) q_i,
    ``speed_mps``.
    """
    y, p, mu, sc = as_batch(y, p, t=t, u=u, wind=wind)
    N = y.shape[0]
    d = torch.as_tensor(d, dtype=y.dtype, device=y.device)
    if d.ndim == 1:
        d = d.expand(N, -1)
    nd = EPISODE.size(mu)
    if d.shape != (N, nd):
        raise ValueError(
            f"d: must be ({nd},) or ({N}, {nd}) for mu = {mu} (records.EPISODE), "
            f"got {tuple(d.shape)}"
        )
    t, u, wind = sc["t"], sc["u"], sc["wind"]
    # state derivative at the sample for the accelerometer, with the input held over the step
    dy, _tau = rhs(t, y, p, mode, u, wind)
    qbar, alpha, _a1, _a2 = air_data(y, p, wind)
    q, qd = state_block(y, "q", mu), state_block(y, "q_rate", mu)
    qdd = state_block(dy, "q_rate", mu)
    slope_x = d[:, EPISODE.slice("station_slope", mu)]
    phi_x = d[:, EPISODE.slice("station_phi", mu)]
    slope = (slope_x * q).sum(-1)
    slope_rate = (slope_x * qd).sum(-1)
    defl = (phi_x * q).sum(-1)  # elastic deflection at the station
    defl_acc = (phi_x * qdd).sum(-1)
    th1, w, u1 = y[:, S.theta1_rad], y[:, S.theta1_rate_radps], y[:, S.u1_mps]
    # lateral specific force at the station: a_O2 + alpha x_s - w^2 d + d_ddot - g_y1
    aO2 = dy[:, S.u2_mps] + w * u1
    fy = (
        aO2
        + dy[:, S.theta1_rate_radps] * d[:, E.sensor_station_m]
        - w * w * defl
        + defl_acc
        + p[:, P.gravity_mps2] * torch.cos(th1)
    )
    u2 = y[:, S.u2_mps]
    return {
        "attitude_at_sensor": th1 + slope,
        "rate_gyro_at_sensor": w + slope_rate,
        "lateral_accelerometer": fy,
        "qbar_Pa": qbar,
        "alpha_rad": alpha,
        "qalpha_Pa_rad": qbar * torch.abs(alpha),
        "root_moment_Nm": (d[:, EPISODE.slice("root_moment_per_q", mu)] * q).sum(-1),
        "tip_deflection_m": (param_block(p, "phi_tip", mu) * q).sum(-1),
        "speed_mps": torch.sqrt(u1 * u1 + u2 * u2),
    }
