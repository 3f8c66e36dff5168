"""Noise-free sensor and load outputs of the planar env, batched in torch.

The torch twin of the measurement part of ``flexrocket_env.envs._kernels._measure``: the IMU
at the station x_s (attitude, rate gyro, lateral specific force), the root bending moment,
the nose deflection and the air data, from the state, the input held over the step and the
episode constants (records.EPISODE: station, mode slopes and shapes at the station, root
moment per unit modal coordinate).  The env adds its sensor noise on top; here the outputs
are the noise-free model (a likelihood or a least-squares fit puts the noise in the cost), or
carry a given noise draw (``noise``: standard normal samples scaled by the episode's noise
levels, the env's own with :func:`sensor_noise`).  :func:`observation` is the env's scaled and
clipped ``sensors`` observation vector (records.SENSORS) from the same outputs.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from ..records import INFO, SENSORS, TASK
from ._batch import EPISODE, E, P, S, as_batch, dot, param_block, state_block
from .kernel import rhs
from .loads import aero_air_data, air_data

__all__ = ["OUTPUTS", "NOISE_CHANNELS", "measure", "observation", "pitch_reference", "sensor_noise"]

TK = TASK.at  # task constant indices (records.TASK)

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
#: the noisy outputs, in the order of the env's noise channels (``_kernels._gauss`` channel 0,
#: 1, 2) and of the columns of ``noise``; their levels are the EPISODE fields
#: ``attitude_noise_rad``, ``gyro_noise_radps``, ``accel_noise_mps2``
NOISE_CHANNELS = ("attitude_at_sensor", "rate_gyro_at_sensor", "lateral_accelerometer")
_unknown = [n for n in OUTPUTS if n not in SENSORS.names + INFO.names]
if _unknown:  # pragma: no cover - a renamed record field must be renamed here too
    raise ImportError(f"sensors.OUTPUTS: not in records.SENSORS or records.INFO: {_unknown}")


def _episode(d: Tensor | NDArray[np.float64], mu: int, y: Tensor) -> Tensor:
    """The episode constants as an (N, EPISODE.size(mu)) tensor like ``y``, shape checked."""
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
    return d


def _flag(v: Tensor | bool, y: Tensor, name: str) -> Tensor:
    """A per-row boolean (N,) from a bool or an (N,) tensor."""
    v = torch.as_tensor(v, device=y.device)
    if v.ndim == 0:
        v = v.expand(y.shape[0])
    if v.shape != (y.shape[0],):
        raise ValueError(
            f"{name}: must be a bool or a ({y.shape[0]},) tensor, got {tuple(v.shape)}"
        )
    return v != 0


def measure(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    d: Tensor,
    mode: int,
    u: Tensor | float,
    wind: Tensor | float = 0.0,
    *,
    deformed_axis: Tensor | bool = False,
    noise: Tensor | None = None,
) -> dict[str, Tensor]:
    """Sensor and load outputs of a batch of N rockets, ``{name: (N,) tensor}`` in SI.

    Parameters
    ----------
    t, y, p, mode, u, wind : as :func:`.kernel.rhs` (``u`` the input held over the step: the
        accelerometer sees the state derivative under it).
    d : episode constants, (EPISODE.size(mu),) or (N, EPISODE.size(mu)), layout
        :data:`flexrocket_env.records.EPISODE` (the station entries, and the noise levels if
        ``noise`` is given).
    deformed_axis : the accelerometer reads along the deformed local lateral axis at its
        station (FlexRocket-v1, task flag ``accel_deformed_axis``): the lateral specific
        force turned by the elastic slope, with the axial specific force a_O1 - alpha d -
        w^2 x_s - 2 w d_dot - g_x1 (Eq. 10) tilting in.  A bool or (N,).
    noise : None (noise-free) or (N, 3) standard normal draws of :data:`NOISE_CHANNELS`,
        multiplied by the episode's noise levels and added as the env adds them (the
        accelerometer's before the tilt of ``deformed_axis``).

    Returns
    -------
    ``attitude_at_sensor`` theta1 + sum phi_i'(x_s) q_i (rad), ``rate_gyro_at_sensor``
    theta1_dot + sum phi_i'(x_s) qdot_i (rad/s), ``lateral_accelerometer`` specific force
    along y1 (or the deformed axis) at x_s (m/s^2), ``qbar_Pa`` (at O), ``alpha_rad`` and
    ``qalpha_Pa_rad`` (qbar |alpha|) of the aerodynamic force (at O, or at the deformed
    centre of pressure with the option ``alpha_point``), ``root_moment_Nm`` sum EI
    phi_i''(0) q_i, ``tip_deflection_m`` sum phi_i(L) q_i, ``speed_mps``.
    """
    y, p, mu, sc = as_batch(y, p, t=t, u=u, wind=wind)
    N = y.shape[0]
    d = _episode(d, mu, y)
    deformed = _flag(deformed_axis, y, "deformed_axis")
    if noise is not None:
        noise = torch.as_tensor(noise, dtype=y.dtype, device=y.device)
        if noise.shape != (N, len(NOISE_CHANNELS)):
            raise ValueError(f"noise: must be ({N}, 3) or None, got {tuple(noise.shape)}")
    t, u, wind = sc["t"], sc["u"], sc["wind"]
    # state derivative at the sample for the accelerometer, with the input held over the step
    dy, _tau = rhs(t, y, p, mode, u, wind)
    at_o = air_data(y, p, wind)
    qbar = at_o[0]  # the flight dynamic pressure at O
    qbar_a, alpha = aero_air_data(y, p, wind, at_o)  # the aerodynamic force's air data
    q, qd = state_block(y, "q", mu), state_block(y, "q_rate", mu)
    qdd = state_block(dy, "q_rate", mu)
    slope_x = d[:, EPISODE.slice("station_slope", mu)]
    phi_x = d[:, EPISODE.slice("station_phi", mu)]
    slope = dot(slope_x, q)
    slope_rate = dot(slope_x, qd)
    defl = dot(phi_x, q)  # elastic deflection at the station
    defl_acc = dot(phi_x, qdd)
    th1, w, u1 = y[:, S.theta1_rad], y[:, S.theta1_rate_radps], y[:, S.u1_mps]
    att, gyro = th1 + slope, w + slope_rate
    xs, g = d[:, E.sensor_station_m], p[:, P.gravity_mps2]
    # lateral specific force at the station: a_O2 + alpha x_s - w^2 d + d_ddot - g_y1
    aO2 = dy[:, S.u2_mps] + w * u1
    fy = aO2 + dy[:, S.theta1_rate_radps] * xs - w * w * defl + defl_acc + g * torch.cos(th1)
    if noise is not None:
        att = att + d[:, E.attitude_noise_rad] * noise[:, 0]
        gyro = gyro + d[:, E.gyro_noise_radps] * noise[:, 1]
        fy = fy + d[:, E.accel_noise_mps2] * noise[:, 2]
    # v1: along the deformed local lateral axis (-sin, cos)(slope) at the station, the axial
    # specific force a_O1 - alpha d - w^2 x_s - 2 w d_dot - g_x1 (Eq. 10) tilts in
    aO1 = dy[:, S.u1_mps] - w * y[:, S.u2_mps]
    defl_rate = dot(phi_x, qd)
    fx = (
        aO1
        - dy[:, S.theta1_rate_radps] * defl
        - w * w * xs
        - 2.0 * w * defl_rate
        + g * torch.sin(th1)
    )
    fy = torch.where(deformed, torch.cos(slope) * fy - torch.sin(slope) * fx, fy)
    u2 = y[:, S.u2_mps]
    return {
        "attitude_at_sensor": att,
        "rate_gyro_at_sensor": gyro,
        "lateral_accelerometer": fy,
        "qbar_Pa": qbar,
        "alpha_rad": alpha,
        "qalpha_Pa_rad": qbar_a * torch.abs(alpha),
        "root_moment_Nm": dot(d[:, EPISODE.slice("root_moment_per_q", mu)], q),
        "tip_deflection_m": dot(param_block(p, "phi_tip", mu), q),
        "speed_mps": torch.sqrt(u1 * u1 + u2 * u2),
    }


def _task(C: Tensor | NDArray[np.float64], like: Tensor) -> Tensor:
    """Task constants as an (N, len(TASK)) tensor like ``like`` (N rows), shape checked."""
    N = like.shape[0]
    C = torch.as_tensor(C, dtype=like.dtype, device=like.device)
    if C.ndim == 1:
        C = C.expand(N, -1)
    if C.shape != (N, len(TASK)):
        raise ValueError(
            f"C: must be ({len(TASK)},) or ({N}, {len(TASK)}) (records.TASK), got {tuple(C.shape)}"
        )
    return C


def pitch_reference(t: Tensor, C: Tensor | NDArray[np.float64]) -> Tensor:
    """Pitch program theta_ref(t) (rad), (N,): vertical, a linear kick, then a power-law
    turn (the twin of ``envs._kernels.pitch_reference``; ``C`` the task constants,
    records.TASK, (len(TASK),) or (N, len(TASK)))."""
    t = torch.as_tensor(t)
    C = _task(C, t if t.ndim else t[None])
    tv, tk, tb = C[:, TK.pitch_vertical_s], C[:, TK.pitch_kick_end_s], C[:, TK.burn_time_s]
    kick = C[:, TK.pitch_kick_rad]
    th0 = 0.5 * math.pi
    thk = th0 - kick
    turning = tb > tk
    # (the unselected branches are kept finite: 0^shape, never a negative base)
    s = torch.where(
        turning,
        torch.clamp(
            (t - tk) / torch.where(turning, tb - tk, torch.ones_like(tb)), min=0.0, max=1.0
        ),
        torch.ones_like(tb),
    )
    turn = thk + (C[:, TK.pitch_final_rad] - thk) * s ** C[:, TK.pitch_shape]
    during = th0 - kick * (t - tv) / torch.where(tk > tv, tk - tv, torch.ones_like(tk))
    return torch.where(t < tv, th0 + 0.0 * t, torch.where(t < tk, during, turn))


def observation(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    d: Tensor,
    C: Tensor | NDArray[np.float64],
    mode: int,
    u: Tensor | float,
    wind: Tensor | float = 0.0,
    *,
    noise: Tensor | None = None,
) -> Tensor:
    """The env's ``sensors`` observation of a batch, (N, len(SENSORS)) float64: every entry
    value / scale (records.SENSORS; a symbolic scale is the task constant of that name),
    a NaN set to 0, clipped to +-``clip``, as ``envs._kernels._measure`` writes it.

    ``C``: the env's task constants (records.TASK: the accelerometer axis, the pitch program,
    the limits of the scales, the clip); the other arguments as :func:`measure`.
    """
    y, p, mu, sc = as_batch(y, p, t=t, u=u, wind=wind)
    C = _task(C, y)
    t = sc["t"]
    m = measure(
        t, y, p, d, mode, sc["u"], sc["wind"], deformed_axis=C[:, TK.accel_deformed_axis] != 0.0,
        noise=noise,
    )  # fmt: skip
    ref = pitch_reference(t, C)
    tb = C[:, TK.burn_time_s]
    value = {
        "attitude_at_sensor": m["attitude_at_sensor"],
        "rate_gyro_at_sensor": m["rate_gyro_at_sensor"],
        "lateral_accelerometer": m["lateral_accelerometer"],
        "altitude": y[:, S.y_m],
        "speed": m["speed_mps"],
        "dynamic_pressure": m["qbar_Pa"],
        "nozzle_angle": y[:, S.theta2_rad],
        "nozzle_rate": y[:, S.theta2_rate_radps],
        "pitch_reference": ref,
        "pitch_error_measured": ref - m["attitude_at_sensor"],
        "time_to_burnout_fraction": tb - t,
    }
    cols = []
    for f in SENSORS.fields:
        scale = f.scale if isinstance(f.scale, float | int) else C[:, TASK.index(f.scale)]
        cols.append(value[f.name] / scale)
    obs = torch.stack(cols, dim=1)
    obs = torch.where(torch.isnan(obs), torch.zeros_like(obs), obs)
    clip = C[:, TK.clip][:, None]
    return torch.minimum(torch.maximum(obs, -clip), clip)


_M1, _M2, _M3 = (np.uint64(c) for c in (0xBF58476D1CE4E5B9, 0x94D049BB133111EB, 0x9E3779B97F4A7C15))


def _mix64(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    z = (z ^ (z >> np.uint64(30))) * _M1  # splitmix64 finaliser (uint64 arithmetic wraps)
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def _uniform(seed: NDArray[np.uint64], counter: NDArray[np.uint64]) -> NDArray[np.float64]:
    z = _mix64(seed + counter * _M3)
    return ((z >> np.uint64(11)).astype(np.float64) + 0.5) * (1.0 / 9007199254740992.0)


def sensor_noise(seeds: NDArray[np.uint64], step: NDArray[np.int64] | int) -> NDArray[np.float64]:
    """The env's standard normal sensor-noise draws, (N, 3) in the order of
    :data:`NOISE_CHANNELS`, for the rockets' noise seeds (N,) at control step ``step`` (the
    count after the step, as the env's observation after it; 0 at reset).

    The counter-based generator of ``envs._kernels._gauss`` (splitmix64, Box-Muller) in
    vectorised NumPy: a draw depends on (seed, step, channel) only, so a torch rollout can
    carry the env's own noise.  NumPy, not torch: the integer hash needs unsigned 64-bit
    arithmetic; pass the result as ``noise`` (a constant of the rollout).
    """
    with np.errstate(over="ignore"):
        seeds = np.asarray(seeds, dtype=np.uint64).reshape(-1)
        k = np.broadcast_to(np.asarray(step, dtype=np.uint64), seeds.shape)
        out = np.empty((seeds.size, len(NOISE_CHANNELS)))
        for ch in range(len(NOISE_CHANNELS)):
            base = k * np.uint64(16) + np.uint64(2 * ch)
            u1 = _uniform(seeds, base)
            u2 = _uniform(seeds, base + np.uint64(1))
            out[:, ch] = np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
    return out
