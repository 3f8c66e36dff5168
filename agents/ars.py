"""The step of augmented random search (ARS V1-t, Mania, Guy and Recht 2018), shared by the
searches of :mod:`agents.load_relief` and :mod:`agents.standalone_search`.

Given the scores ``rp``, ``rm`` of ``theta + std d_i`` and ``theta - std d_i`` for the
directions ``d_i`` (rows of ``deltas``), flown on the same episodes (common random numbers),
the step is along the ``n_top`` directions whose better score is highest,
``sum_top (R+ - R-) d_i / (n_top sigma_R)``, with ``sigma_R`` the standard deviation of the
top directions' ``2 n_top`` scores (1 where they are all equal); the caller multiplies it by
its learning rate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["ars_step"]


def ars_step(
    rp: NDArray[np.float64], rm: NDArray[np.float64], deltas: NDArray[np.float64], n_top: int
) -> NDArray[np.float64]:
    """The ARS direction of one iteration (module docstring), shape ``deltas.shape[1:]``."""
    top = np.argsort(-np.maximum(rp, rm))[:n_top]
    sigma = float(np.std(np.concatenate([rp[top], rm[top]]))) or 1.0
    return (rp[top] - rm[top]) @ deltas[top] / (n_top * sigma)
