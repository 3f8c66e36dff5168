"""Indices from the declared records and the batching rules shared by the torch modules.

Every index the torch kernel uses is read here, by name, from the same declarations the
numba kernel is generated from (:data:`flexrocket_env.records.STATE`,
:data:`~flexrocket_env.records.PARAMS`, :data:`~flexrocket_env.records.EPISODE`), so the two
implementations cannot disagree about where an entry lives.
"""

from __future__ import annotations

import torch
from torch import Tensor

from ..records import EPISODE, PARAMS, STATE

__all__ = [
    "STATE",
    "PARAMS",
    "EPISODE",
    "P",
    "S",
    "E",
    "n_modes",
    "as_batch",
    "param_block",
    "state_block",
    "assemble",
    "dot",
    "matvec",
]

#: scalar parameter indices (records.PARAMS), e.g. ``P.length_m``
P = PARAMS.at
#: fixed state indices (records.STATE), e.g. ``S.theta1_rad``
S = STATE.at
#: fixed episode-constant indices (records.EPISODE), e.g. ``E.sensor_station_m``
E = EPISODE.at

_NUMBER = (int, float)


def n_modes(n: int) -> int:
    """Number of modes mu of a state of length ``n`` (records.STATE: 8 + 2 mu)."""
    for mu in range(n + 1):
        if STATE.size(mu) == n:
            return mu
        if STATE.size(mu) > n:
            break
    raise ValueError(f"y: a state has length STATE.size(mu) = 8 + 2 mu, got last axis {n}")


def param_block(p: Tensor, name: str, mu: int) -> Tensor:
    """Block ``name`` of the parameter batch (records.PARAMS), shape (N, size)."""
    return p[:, PARAMS.slice(name, mu)]


def state_block(y: Tensor, name: str, mu: int) -> Tensor:
    """Block ``name`` of the state batch (records.STATE), shape (N, size)."""
    return y[:, STATE.slice(name, mu)]


def as_batch(
    y: Tensor, p: Tensor, **scalars: Tensor | float
) -> tuple[Tensor, Tensor, int, dict[str, Tensor]]:
    """Check and broadcast one call's arguments to a batch of N rockets.

    ``y`` must be (N, 8 + 2 mu) floating; ``p`` (PARAMS.size(mu),) or (N, PARAMS.size(mu));
    every scalar argument a number, a 0-d tensor or an (N,) tensor.  Returns ``(y, p, mu,
    scalars)`` with ``p`` (N, np) and every scalar (N,), all on ``y``'s device and dtype.
    """
    if not isinstance(y, Tensor) or y.ndim != 2 or not y.is_floating_point():
        shape = tuple(y.shape) if isinstance(y, Tensor) else type(y).__name__
        raise ValueError(f"y: must be a floating tensor of shape (N, 8 + 2 mu), got {shape}")
    N, n = y.shape
    mu = n_modes(n)
    npar = PARAMS.size(mu)
    p = torch.as_tensor(p, dtype=y.dtype, device=y.device)
    if p.ndim == 1:
        p = p.expand(N, -1)
    if p.ndim != 2 or p.shape != (N, npar):
        raise ValueError(
            f"p: must be ({npar},) or ({N}, {npar}) for mu = {mu} (records.PARAMS), "
            f"got {tuple(p.shape)}"
        )
    out: dict[str, Tensor] = {}
    for name, v in scalars.items():
        v = torch.as_tensor(v, dtype=y.dtype, device=y.device)
        if v.ndim == 0:
            v = v.expand(N)
        if v.shape != (N,):
            raise ValueError(f"{name}: must be a number or a ({N},) tensor, got {tuple(v.shape)}")
        out[name] = v
    return y, p, mu, out


def assemble(n: int, pieces: dict[int, Tensor]) -> Tensor:
    """Concatenate ``{start index: (N, k) tensor}`` into an (N, n) tensor; every entry once."""
    starts = sorted(pieces)
    pos = 0
    for s in starts:
        if s != pos:
            raise ValueError(f"assemble: entry {pos} missing or overlapped (next piece at {s})")
        pos += pieces[s].shape[-1]
    if pos != n:
        raise ValueError(f"assemble: pieces cover {pos} entries, expected {n}")
    return torch.cat([pieces[s] for s in starts], dim=-1)


def dot(a: Tensor, b: Tensor) -> Tensor:
    """sum_i a_i b_i over the last axis of two (N, mu) batches, one term after the other from
    0 (the numba kernel's order: sums of large terms agree to the last bits)."""
    acc = torch.zeros(a.shape[0], dtype=a.dtype, device=a.device)
    for i in range(a.shape[1]):
        acc = acc + a[:, i] * b[:, i]
    return acc


def matvec(K: Tensor, q: Tensor) -> Tensor:
    """(N, mu) products sum_j K_ij q_j of (N, mu, mu) and (N, mu) batches, summed over j in
    order from 0 as the numba kernel does."""
    acc = torch.zeros_like(q)
    for j in range(q.shape[1]):
        acc = acc + K[:, :, j] * q[:, j : j + 1]
    return acc
