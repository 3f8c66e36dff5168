"""The one interface every flexrocket controller implements.

A controller maps the env's observation (and ``info``) to an action in the env's action
space, ``Box(-1, 1)`` float32 of shape (1,): the scaled gimbal torque (``action_mode="torque"``)
or the scaled gimbal-angle command (``action_mode="angle"``).  ``reset()`` clears internal
state (integrators, filters) at the start of an episode.  Classical baselines (PID, LQR),
the zero controller and trained SB3 policies all satisfy it, so ``flexrocket evaluate`` runs
them on the same seeded episodes.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = ["Controller", "ZeroController"]


@runtime_checkable
class Controller(Protocol):
    """``reset()`` then ``act(obs, info) -> action`` once per control step."""

    def reset(self) -> None:
        """Clear the controller's internal state before an episode."""

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        """Action for the current observation (shape (1,), float32, in [-1, 1])."""


class ZeroController:
    """Holds the action at zero (no torque, or nozzle commanded to 0): the rocket tumbles.

    ``n_actions``: 1 for ``FlexRocket-v0``, 2 for ``FlexRocket3D-v0``.
    """

    name = "zero"

    def __init__(self, n_actions: int = 1) -> None:
        self.n_actions = int(n_actions)

    def reset(self) -> None:
        """Nothing to clear."""

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        """Always zeros, shape (n_actions,)."""
        return np.zeros(self.n_actions, dtype=np.float32)
