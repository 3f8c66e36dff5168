"""The step of augmented random search (ARS V1-t, Mania, Guy and Recht 2018), shared by the
searches of :mod:`agents.load_relief` and :mod:`agents.standalone_search`, and the checks
their configs share (:func:`check_search`).

Given the scores ``rp``, ``rm`` of ``theta + std d_i`` and ``theta - std d_i`` for the
directions ``d_i`` (rows of ``deltas``), flown on the same episodes (common random numbers),
the step is along the ``n_top`` directions whose better score is highest,
``sum_top (R+ - R-) d_i / (n_top sigma_R)``, with ``sigma_R`` the standard deviation of the
top directions' ``2 n_top`` scores (1 where they are all equal); the caller multiplies it by
its learning rate.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.config import ConfigError

__all__ = ["SEARCH_COUNTS", "ars_step", "check_search"]

#: the whole-number fields of every search config and their ranges (inclusive)
SEARCH_COUNTS = (
    ("iterations", 1, 1000),
    ("n_delta", 1, 256),
    ("n_top", 1, 256),
    ("n_seeds", 1, 1024),
    ("seed", 0, 2**31),
)


def check_search(
    cfg: Any, numbers: Iterable[tuple[str, float, float]], weights: Iterable[str]
) -> None:
    """A search config's shared checks, each a :class:`ConfigError` naming the field: the
    :data:`SEARCH_COUNTS`, ``n_top <= n_delta``, the ``numbers`` (name, lo, hi) in (lo, hi]
    and the ``weights`` finite and >= 0."""
    for name, lo, hi in SEARCH_COUNTS:
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ConfigError(f"{name}: must be a whole number in [{lo}, {hi}], got {v!r}")
    if cfg.n_top > cfg.n_delta:
        raise ConfigError(f"n_top: must be <= n_delta ({cfg.n_delta}), got {cfg.n_top}")
    for name, lo, hi in numbers:
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo < v <= hi:
            raise ConfigError(f"{name}: must be a number in ({lo}, {hi}], got {v!r}")
    for name in weights:
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < math.inf:
            raise ConfigError(f"{name}: must be a finite number >= 0, got {v!r}")


def ars_step(
    rp: NDArray[np.float64], rm: NDArray[np.float64], deltas: NDArray[np.float64], n_top: int
) -> NDArray[np.float64]:
    """The ARS direction of one iteration (module docstring), shape ``deltas.shape[1:]``."""
    top = np.argsort(-np.maximum(rp, rm))[:n_top]
    sigma = float(np.std(np.concatenate([rp[top], rm[top]]))) or 1.0
    return (rp[top] - rm[top]) @ deltas[top] / (n_top * sigma)
