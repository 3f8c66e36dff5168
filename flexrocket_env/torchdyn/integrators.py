"""Fixed-step RK4 of the torch kernel (the stage rule of
:func:`flexrocket_env.dynamics.integrators.rk4_step`), batched and differentiable.

The input is taken at the three stage times (t, t + h/2, t + h); after every step a nozzle
beyond its angle stop is put back on the stop with its outward rate removed (an inelastic
stop), exactly as the numba integrator does.
"""

from __future__ import annotations

import torch
from torch import Tensor

from ._batch import P, S, as_batch, assemble
from .kernel import rhs

__all__ = ["apply_stop", "rk4_step", "rk4_steps"]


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
    y, p, _mu, sc = as_batch(y, p, t=t)
    t = sc["t"]
    k1, tau = rhs(t, y, p, mode, u0, wind)
    k2, _ = rhs(t + 0.5 * h, y + 0.5 * h * k1, p, mode, uh, wind)
    k3, _ = rhs(t + 0.5 * h, y + 0.5 * h * k2, p, mode, uh, wind)
    k4, _ = rhs(t + h, y + h * k3, p, mode, u1, wind)
    out = y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return apply_stop(out, p), tau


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
