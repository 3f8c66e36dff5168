"""The planar env's control step in torch, around the torch RK4, for gradients through a
closed loop (issue 18 item 3).

The torch twin of ``flexrocket_env.envs._kernels._step_one`` for ``FlexRocket-v0`` (v0
options, ``sensors`` observation): the actuator (torque mode ``a * torque_limit_Nm`` with the
rate saturation after every RK4 step; angle mode through the servo model ``_servo_accel``),
the wind profile and gust (``wind_speed``), the torch RK4 (:func:`.integrators.rk4_step`), the
sensors (:func:`.sensors.measure` plus the env's own counter-based noise, the same numbers
as the env draws), the scaled, clipped and float32-rounded observation, and the reward
terms of ``reward_and_end`` with the task's weights (read from the packed task constants
``C``, never retyped).  The pitch program and the noise are functions of time and of the
episode only, so they come from the env's own JIT functions (no gradient flows through
them).  Not mirrored: the divergence and small-deflection checks (a row is assumed to stay
finite; :func:`rollout` reports non-finite rows) and the end codes (reported as flags, not
as ends: a window's cost is the sum of its reward terms).

The controller is any ``policy(obs) -> action`` on torch tensors ((N, 11) float32 ->
(N, 1)); :data:`TORCH_OPS` are the array operations with which the project's controllers
(:class:`agents.controllers.pid.PIDController`, ``ops=TORCH_OPS``) run their one law on
torch tensors.  Episodes (vehicles, winds, noise seeds) are drawn by the env itself: a
:class:`Start` is the env core's arrays at some step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from ..dynamics._jit import njit
from ..envs._kernels import _gauss, pitch_reference
from ..records import REWARDS, SENSORS, TASK
from ._batch import E, S, assemble
from .integrators import rk4_step
from .kernel import MODE_ACCEL, MODE_TORQUE
from .sensors import measure

__all__ = ["TORCH_OPS", "Start", "TorchOps", "rollout", "servo_accel", "wind_speed"]

T = TASK.at
OS = SENSORS.at


class TorchOps:
    """The :class:`agents.controllers.common.ArrayOps` of torch (float64 tensors; gradients
    flow through every operation, the float32 rounding as through an identity)."""

    @staticmethod
    def _as(x: Any, dtype: torch.dtype) -> Tensor:
        return x.to(dtype) if isinstance(x, Tensor) else torch.as_tensor(x, dtype=dtype)

    @staticmethod
    def as_float64(x: Any) -> Tensor:
        return TorchOps._as(x, torch.float64)

    @staticmethod
    def as_float32(x: Any) -> Tensor:
        return TorchOps._as(x, torch.float32)

    @staticmethod
    def clip(x: Tensor, lo: Any, hi: Any) -> Tensor:
        # min(max(x, lo), hi) as numpy's, with the bounds numbers or tensors
        lo_t = torch.as_tensor(lo, dtype=x.dtype)
        hi_t = torch.as_tensor(hi, dtype=x.dtype)
        return torch.minimum(torch.maximum(x, lo_t), hi_t)

    @staticmethod
    def where(cond: Tensor, a: Any, b: Any) -> Tensor:
        return torch.where(cond, a, b)

    @staticmethod
    def interp(s: Any, x: Sequence[float], values: Any) -> Tensor:
        """numpy.interp's formula, slope (f[j+1] - f[j]) / (x[j+1] - x[j]) times (s - x[j])
        plus f[j], differentiable in ``values`` (a tensor or numbers); ``s`` carries no
        gradient (a burn fraction)."""
        xs = np.asarray(x, dtype=np.float64)
        f = torch.as_tensor(values, dtype=torch.float64)
        sn = s.detach().cpu().numpy() if isinstance(s, Tensor) else np.asarray(s, np.float64)
        if xs.size == 1:
            return f[0].expand(sn.shape) if sn.ndim else f[0]
        j = np.clip(np.searchsorted(xs, sn, side="right") - 1, 0, xs.size - 2)
        sc = np.clip(sn, xs[0], xs[-1])
        jt = torch.as_tensor(j)
        slope = (f[jt + 1] - f[jt]) / torch.as_tensor(xs[j + 1] - xs[j])
        out = slope * torch.as_tensor(sc - xs[j]) + f[jt]
        # numpy returns the end values exactly at and beyond the last breakpoint
        return torch.where(torch.as_tensor(sn >= xs[-1]), f[-1], out)


#: the torch :class:`TorchOps`
TORCH_OPS = TorchOps()


def wind_speed(height: Tensor, t: Tensor, d: Tensor) -> Tensor:
    """The env's wind (``_kernels.wind_speed``): a Gaussian-in-height profile plus a
    1-cosine gust in time (m/s, +X), for rows (N,) of heights (m), times (s) and episode
    constants ``d`` (N, nd)."""
    width = d[:, E.wind_width_m]
    safe = torch.where(width > 0.0, width, torch.ones_like(width))
    z = (height - d[:, E.wind_peak_height_m]) / safe
    w = torch.where(width > 0.0, d[:, E.wind_peak_mps] * torch.exp(-0.5 * z * z), 0.0 * z)
    gd = d[:, E.gust_duration_s]
    dt = t - d[:, E.gust_start_s]
    on = (gd > 0.0) & (dt >= 0.0) & (dt < gd)
    gsafe = torch.where(gd > 0.0, gd, torch.ones_like(gd))
    gust = d[:, E.gust_amplitude_mps] * 0.5 * (1.0 - torch.cos(2.0 * torch.pi * dt / gsafe))
    return torch.where(on, w + gust, w)


def servo_accel(th2: Tensor, th2d: Tensor, cmd: Tensor, C: NDArray[np.float64]) -> Tensor:
    """theta2_ddot of the env's angle servo (``_kernels._servo_accel``), held over one
    control step (rad/s^2): critically damped second order towards ``cmd``, limited in
    acceleration, in the rate at the end of the step and so that the angle at the end of
    the step stays inside the stops."""
    dt, wn = float(C[T.dt_s]), float(C[T.servo_bandwidth_radps])
    a = wn * wn * (cmd - th2) - 2.0 * wn * th2d
    amax = float(C[T.servo_accel_limit_radps2])
    a = torch.clamp(a, -amax, amax)
    rl = float(C[T.rate_limit_radps])
    a = torch.minimum(torch.maximum(a, (-rl - th2d) / dt), (rl - th2d) / dt)
    lim = float(C[T.theta2_limit_rad])
    hi = 2.0 * (lim - th2 - th2d * dt) / (dt * dt)
    lo = 2.0 * (-lim - th2 - th2d * dt) / (dt * dt)
    return torch.minimum(torch.maximum(a, lo), hi)


def _pitch_refs(t: NDArray[np.float64], C: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([pitch_reference(float(x), C) for x in t])


@dataclass(frozen=True)
class Start:
    """The env core's arrays of N rows at some control step (``AscentCore`` fields): states
    ``Y`` (N, n), times ``T`` (N,) s, packed vehicles ``P`` (N, np), episode constants ``D``
    (N, nd), noise seeds (N,) uint64, step counters (N,) and the observation there (N, 11)
    float32."""

    Y: NDArray[np.float64]
    T: NDArray[np.float64]
    P: NDArray[np.float64]
    D: NDArray[np.float64]
    seeds: NDArray[np.uint64]
    steps: NDArray[np.int64]
    obs: NDArray[np.float32]

    @classmethod
    def from_core(cls, core: Any, rows: Any = slice(None)) -> Start:
        """A copy of the ``rows`` of an :class:`flexrocket_env.envs.core.AscentCore`."""
        return cls(*(np.array(getattr(core, k)[rows]) for k in cls.__dataclass_fields__))


def _set_column(y: Tensor, j: int, col: Tensor) -> Tensor:
    n = y.shape[1]
    pieces = {0: y[:, :j], j: col[:, None]} if j else {0: col[:, None]}
    if j + 1 < n:
        pieces[j + 1] = y[:, j + 1 :]
    return assemble(n, {k: v for k, v in pieces.items() if v.shape[1]})


def rollout(
    C: NDArray[np.float64],
    start: Start,
    policy: Callable[[Tensor], Tensor],
    n_steps: int,
    detach_every: int = 0,
    on_chunk: Callable[[Tensor], None] | None = None,
    round_obs: bool = True,
) -> dict[str, Tensor]:
    """Fly ``n_steps`` control steps of the env from ``start`` with ``policy``.

    Parameters
    ----------
    C : the env's packed task constants (``core.C``; a v0 ``sensors`` task).
    start : the rows' env arrays at the first step (:class:`Start`).
    policy : observation batch (N, 11) float32 tensor -> actions (N, 1) (or (N,)).
    n_steps : control steps to fly.
    detach_every : truncated backpropagation: every that many steps the state is cut from
        the graph (0: never); ``on_chunk(cost)`` is called at each cut with the reward-term
        sum of the chunk (N,) so the caller can back-propagate it and free the graph (and
        detach its policy's state, e.g. the PID's integrator and filter states).
    round_obs : round the observation to float32 as the env does (the gradient passes the
        rounding as an identity); False keeps it float64, a smooth loop whose gradient
        central differences can check (the rounding makes the cost a staircase at the
        1e-7 level).

    Returns
    -------
    ``{"terms": (n_steps, N, len(REWARDS)) reward terms (the success term 0),
    "y": (N, n) final states, "ended": (N,) bool, a limit (attitude, q-alpha, bending) crossed
    on some step, "finite": (N,) bool}``; ``terms`` kept only without ``on_chunk``.
    """
    if C[T.full_state] != 0.0:
        raise ValueError("C: the torch closed loop flies the sensors observation")
    if C[T.station_loads] != 0.0 or C[T.accel_deformed_axis] != 0.0:
        raise NotImplementedError("C: the torch closed loop flies FlexRocket-v0 (v0 task)")
    y = torch.as_tensor(start.Y, dtype=torch.float64)
    p = torch.as_tensor(start.P, dtype=torch.float64)
    d = torch.as_tensor(start.D, dtype=torch.float64)
    t = np.array(start.T, dtype=np.float64)
    steps = np.array(start.steps, dtype=np.int64)
    N = y.shape[0]
    obs = torch.as_tensor(start.obs, dtype=torch.float32)
    angle = C[T.angle_mode] != 0.0
    mode = MODE_ACCEL if angle else MODE_TORQUE
    h, nsub, dt = float(C[T.substep_s]), int(C[T.substeps]), float(C[T.dt_s])
    rl, lim, tlim = (
        float(C[T.rate_limit_radps]),
        float(C[T.theta2_limit_rad]),
        float(C[T.torque_limit_Nm]),
    )
    tb, clip = float(C[T.burn_time_s]), float(C[T.clip])
    w = {f.name: float(C[TASK.index(f.weight)]) for f in REWARDS.fields if f.weight}
    noise = np.empty((N, 3))
    ended = torch.zeros(N, dtype=torch.bool)
    terms_all: list[Tensor] = []
    chunk: Tensor | None = None
    sc = SENSORS.scales(0, {"theta2_limit_rad": lim, "rate_limit_radps": rl, "burn_time_s": tb})
    for k in range(n_steps):
        a = policy(obs).reshape(N).to(torch.float64)
        a = torch.clamp(a, -1.0, 1.0)
        t0 = torch.as_tensor(t)
        wind = wind_speed(y[:, S.y_m], t0, d)
        if angle:
            u = servo_accel(y[:, S.theta2_rad], y[:, S.theta2_rate_radps], a * lim, C)
        else:
            u = a * tlim
        acc = None
        for s in range(nsub):
            y, tau_s = rk4_step(t0 + s * h, y, p, mode, u, u, u, wind, h)
            acc = tau_s if acc is None else acc + tau_s
            if not angle:  # actuator rate saturation (inelastic, like the stop)
                j = S.theta2_rate_radps
                y = _set_column(y, j, torch.clamp(y[:, j], -rl, rl))
        tau = acc / nsub
        t = t + dt
        steps = steps + 1
        tt = torch.as_tensor(t)
        m = measure(tt, y, p, d, mode, u, wind)
        _noise_rows(start.seeds, steps, noise)
        nz = torch.as_tensor(noise)
        att = m["attitude_at_sensor"] + d[:, E.attitude_noise_rad] * nz[:, 0]
        gyro = m["rate_gyro_at_sensor"] + d[:, E.gyro_noise_radps] * nz[:, 1]
        fy = m["lateral_accelerometer"] + d[:, E.accel_noise_mps2] * nz[:, 2]
        ref_np = _pitch_refs(t, C)
        ref = torch.as_tensor(ref_np)
        th1 = y[:, S.theta1_rad]
        entries = {
            OS.attitude_at_sensor: att,
            OS.rate_gyro_at_sensor: gyro,
            OS.lateral_accelerometer: fy,
            OS.altitude: y[:, S.y_m],
            OS.speed: m["speed_mps"],
            OS.dynamic_pressure: m["qbar_Pa"],
            OS.nozzle_angle: y[:, S.theta2_rad],
            OS.nozzle_rate: y[:, S.theta2_rate_radps],
            OS.pitch_reference: ref,
            OS.pitch_error_measured: ref - att,
            OS.time_to_burnout_fraction: torch.as_tensor(tb - t),
        }
        cols = [entries[i] / float(sc[i]) for i in range(len(SENSORS))]
        obs = torch.clamp(torch.stack(cols, dim=1), -clip, clip)
        if round_obs:
            obs = obs.to(torch.float32)
        # reward terms of reward_and_end (the success term, an end bonus, is left out)
        err = ref - th1
        e = err / float(C[T.tracking_scale_rad])
        qal = m["qalpha_Pa_rad"] / float(C[T.qalpha_limit_Pa_rad])
        bend = torch.abs(m["root_moment_Nm"]) / float(C[T.bending_limit_Nm])
        x = torch.abs(tau) / tlim
        cols_r = {
            REWARDS.index("reward_tracking"): w["reward_tracking"] * torch.exp(-e * e),
            REWARDS.index("reward_load"): -w["reward_load"] * torch.clamp(qal, max=10.0) ** 2,
            REWARDS.index("reward_bending"): -w["reward_bending"]
            * torch.clamp(bend, max=10.0) ** 2,
            REWARDS.index("reward_effort"): -w["reward_effort"] * torch.clamp(x * x, max=100.0),
        }
        tm = torch.stack(
            [cols_r.get(j, torch.zeros(N, dtype=torch.float64)) for j in range(len(REWARDS))], 1
        )
        ended = (
            ended
            | (bend > 1.0)
            | (qal > 1.0)
            | (torch.abs(err) > float(C[T.attitude_error_limit_rad]))
        )
        if on_chunk is None:
            terms_all.append(tm)
        else:
            chunk = tm.sum(1) if chunk is None else chunk + tm.sum(1)
            last = k == n_steps - 1
            if last or (detach_every and (k + 1) % detach_every == 0):
                on_chunk(chunk)
                chunk = None
                y, obs = y.detach(), obs.detach()
        if on_chunk is None and detach_every and (k + 1) % detach_every == 0:
            y, obs = y.detach(), obs.detach()
    out = {"y": y, "ended": ended, "finite": torch.isfinite(y).all(1)}
    if terms_all:
        out["terms"] = torch.stack(terms_all)
    return out


@njit
def _noise_rows(
    seeds: NDArray[np.uint64], steps: NDArray[np.int64], out: NDArray[np.float64]
) -> None:
    """The env's sensor noise (unit normal) of each row's control step, channels 0-2."""
    for r in range(seeds.shape[0]):
        for c in range(3):
            out[r, c] = _gauss(seeds[r], steps[r], c)
