"""Fixed-step RK4 of the torch kernel (the stage rule of
:func:`flexrocket_env.dynamics.integrators.rk4_step`), batched and differentiable.

The input is taken at the three stage times (t, t + h/2, t + h); after every step a nozzle
beyond its angle stop is put back on the stop with its outward rate removed (an inelastic
stop), exactly as the numba integrator does.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from ._batch import P, S, as_batch, assemble
from .kernel import rhs
from .section_loads import max_load, station_moments

__all__ = ["apply_stop", "rk4_step", "rk4_steps", "rk4_steps_loads"]


def apply_stop(y: Tensor, p: Tensor) -> Tensor:
    """The state with a nozzle beyond +-theta2_limit put on the stop, outward rate removed."""
    lim = p[:, P.theta2_limit_rad]
    th2, th2d = y[:, S.theta2_rad], y[:, S.theta2_rate_radps]
    hi, lo = th2 > lim, th2 < -lim
    zero = torch.zeros_like(th2d)
    new_th2 = torch.where(hi, lim, torch.where(lo, -lim, th2))
    new_th2d = torch.where(
        hi & (th2d > 0.0), zero, torch.where(lo & (th2d < 0.0), zero, th2d)
    )  # fmt: skip
    n = y.shape[1]
    pieces = {
        0: y[:, : S.theta2_rad],
        S.theta2_rad: new_th2[:, None],
        S.theta2_rate_radps: new_th2d[:, None],
    }
    if n > S.theta2_rate_radps + 1:
        pieces[S.theta2_rate_radps + 1] = y[:, S.theta2_rate_radps + 1 :]
    return assemble(n, pieces)


def rk4_step(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    mode: int,
    u0: Tensor | float,
    uh: Tensor | float,
    u1: Tensor | float,
    wind: Tensor | float,
    h: float,
) -> tuple[Tensor, Tensor]:
    """One classical RK4 step of :func:`.kernel.rhs` for a batch (N, n).

    ``u0``, ``uh``, ``u1``: the input at t, t + h/2 and t + h (numbers or (N,)).  Returns the
    new states (N, n) and the gimbal torque at the start of the step (N,) (N m).
    """
    out, tau, _k1 = _rk4(t, y, p, mode, u0, uh, u1, wind, h)
    return out, tau


def _rk4(t, y, p, mode, u0, uh, u1, wind, h) -> tuple[Tensor, Tensor, Tensor]:  # noqa: ANN001
    """:func:`rk4_step` and its first stage k1 = rhs(t, y) (the station loads read it)."""
    y, p, _mu, sc = as_batch(y, p, t=t)
    t = sc["t"]
    k1, tau = rhs(t, y, p, mode, u0, wind)
    k2, _ = rhs(t + 0.5 * h, y + 0.5 * h * k1, p, mode, uh, wind)
    k3, _ = rhs(t + 0.5 * h, y + 0.5 * h * k2, p, mode, uh, wind)
    k4, _ = rhs(t + h, y + h * k3, p, mode, u1, wind)
    out = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return apply_stop(out, p), tau, k1


def rk4_steps(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    mode: int,
    u: Tensor | float,
    wind: Tensor | float,
    h: float,
    nsub: int,
) -> tuple[Tensor, Tensor]:
    """``nsub`` RK4 steps of ``h`` with the input held constant (a control interval).

    The torch twin of :func:`flexrocket_env.dynamics.integrators.rk4_batch` (without its
    stop-on-non-finite rule: a non-finite row simply stays non-finite).  Returns the states
    after the interval (N, n) and the mean gimbal torque over it (N,), sampled at the step
    starts (N m).
    """
    if nsub < 1:
        raise ValueError(f"nsub: must be >= 1, got {nsub}")
    acc = None
    for s in range(nsub):
        y, tau = rk4_step(t + s * h, y, p, mode, u, u, u, wind, h)
        acc = tau if acc is None else acc + tau
    return y, acc / nsub


def rk4_steps_loads(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    mode: int,
    u: Tensor | float,
    wind: Tensor | float,
    h: float,
    nsub: int,
    tab: Tensor | NDArray[np.float64],
    allow: Tensor | NDArray[np.float64],
    *,
    rate_limit: Tensor | float | None = None,
) -> tuple[Tensor, Tensor, Tensor]:
    """A control step of the planar env (FlexRocket-v1): ``nsub`` RK4 steps of ``h`` with
    the input held, the station loads at every substep's start.

    As ``envs._kernels._step_one`` integrates: the moments at the stations of ``tab``
    (:func:`.section_loads.station_moments` with k1 = rhs(t, y) of the substep) folded into
    the step's maxima (:func:`.section_loads.max_load` against ``allow``), and, with
    ``rate_limit`` (rad/s, the torque mode's actuator rate saturation), the nozzle rate
    clamped to +-rate_limit after every substep (inelastic, like the stop).  Returns the
    states (N, n), the mean gimbal torque (N,) (N m) and the load maxima (N, 3): (max |M| (N
    m), its station (m), max |M| / M_allow).  The env's divergence rule (a non-finite row
    kept at its start) is not mirrored: a non-finite row stays non-finite.
    """
    if nsub < 1:
        raise ValueError(f"nsub: must be >= 1, got {nsub}")
    y, p, _mu, sc = as_batch(y, p, t=t, u=u, wind=wind)
    t, u, wind = sc["t"], sc["u"], sc["wind"]
    acc = best = None
    for s in range(nsub):
        ts = t + s * h
        y_next, tau, k1 = _rk4(ts, y, p, mode, u, u, u, wind, h)
        M = station_moments(ts, y, k1, p, wind, tab)
        best = max_load(M, allow, tab, best)
        y = y_next
        if rate_limit is not None:
            rl = torch.as_tensor(rate_limit, dtype=y.dtype, device=y.device).expand(y.shape[0])
            th2d = torch.minimum(torch.maximum(y[:, S.theta2_rate_radps], -rl), rl)
            pieces = {0: y[:, : S.theta2_rate_radps], S.theta2_rate_radps: th2d[:, None]}
            if y.shape[1] > S.theta2_rate_radps + 1:
                pieces[S.theta2_rate_radps + 1] = y[:, S.theta2_rate_radps + 1 :]
            y = assemble(y.shape[1], pieces)
        acc = tau if acc is None else acc + tau
    return y, acc / nsub, best
