"""The one interface every flexrocket controller implements: batch-first.

A controller flies N rockets at once.  ``act(obs)`` maps an (N, k) observation batch to an
(N, m) float32 action batch in the env's action space ``Box(-1, 1)``: the scaled gimbal
torque (``action_mode="torque"``) or the scaled gimbal-angle command (``action_mode="angle"``),
m = 1 for ``FlexRocket-v0`` and 2 for ``FlexRocket3D-v0``.  ``reset(mask)`` clears the
internal state (integrators, filters) of the rows in the boolean mask (all rows when None) at
the start of their episodes.  A single env is the case N = 1
(:func:`agents.rollout.rollout` adds and removes the batch axis).  Each row is independent of
the others, so a rocket's actions do not depend on the batch it is flown in.

Classical baselines (PID, LQR), the zero controller and trained SB3 policies all follow it;
:mod:`agents.controllers.registry` builds them by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["Controller", "ZeroController", "check_controller", "reset_rows"]


class Controller(Protocol):
    """``reset(mask)`` at episode starts, then ``act(obs) -> action`` once per control step."""

    #: number of rows N
    n: int

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """Clear the internal state of the rows in ``mask`` (shape (N,), default all)."""

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Actions (N, m) float32 in [-1, 1] for observations (N, k)."""


def reset_rows(n: int, mask: NDArray[np.bool_] | None) -> NDArray[np.bool_]:
    """The boolean row mask of ``reset(mask)``: all N rows for None, else checked (N,)."""
    if mask is None:
        return np.ones(n, dtype=bool)
    m = np.asarray(mask, dtype=bool)
    if m.shape != (n,):
        raise ValueError(f"mask: one bool per row, shape ({n},), got {m.shape}")
    return m


class ZeroController:
    """Holds the action at zero (no torque, or nozzle commanded to 0): the rocket tumbles.

    ``n_actions``: 1 for ``FlexRocket-v0``, 2 for ``FlexRocket3D-v0``; ``n``: rows N.
    """

    name = "zero"
    observation_mode = None

    def __init__(self, n_actions: int = 1, n: int = 1) -> None:
        self.n_actions = int(n_actions)
        self.n = int(n)

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        """Nothing to clear."""
        reset_rows(self.n, mask)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """Always zeros, shape (N, n_actions)."""
        return np.zeros((np.shape(obs)[0], self.n_actions), dtype=np.float32)


def check_controller(
    make: Callable[[int], Controller], obs: NDArray[np.floating], steps: int = 3
) -> None:
    """Check that controllers built by ``make(n)`` follow the :class:`Controller` protocol,
    by behaviour (the controllers' analogue of Gymnasium's ``check_env``).

    ``obs``: an (N, k) batch of valid observations (N >= 2), flown for ``steps`` steps.
    Raises ``AssertionError`` naming the broken rule: the action batch's shape, dtype and
    range; rows flown together equal rows flown alone (bit for bit); ``reset(mask)`` restarts
    exactly the masked rows; a mask of the wrong shape is refused.
    """
    o = np.asarray(obs, dtype=np.float32)
    n = o.shape[0]
    assert o.ndim == 2 and n >= 2, f"obs: an (N, k) batch with N >= 2, got {o.shape}"
    batch = make(n)
    assert batch.n == n, f"n: make({n}) built {batch.n} rows"
    singles = [make(1) for _ in range(n)]
    batch.reset()
    for c in singles:
        c.reset()
    for k in range(steps):
        a = batch.act(o)
        assert a.ndim == 2 and a.shape[0] == n, f"act: shape (N, m) expected, got {a.shape}"
        assert a.dtype == np.float32, f"act: float32 expected, got {a.dtype}"
        assert np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0), "act: outside [-1, 1]"
        alone = np.concatenate([c.act(o[i : i + 1]) for i, c in enumerate(singles)])
        assert np.array_equal(a, alone), f"step {k}: rows flown together differ from alone"
    mask = np.zeros(n, dtype=bool)
    mask[0] = True
    batch.reset(mask)
    singles[0] = make(1)
    singles[0].reset()
    a = batch.act(o)
    alone = np.concatenate([c.act(o[i : i + 1]) for i, c in enumerate(singles)])
    assert np.array_equal(a, alone), "reset(mask): must restart exactly the masked rows"
    try:
        batch.reset(np.ones(n + 1, dtype=bool))
    except ValueError:
        pass
    else:
        raise AssertionError("reset(mask): a mask of the wrong shape must raise ValueError")
