"""Batched core of ``FlexRocket3D-v0``: :class:`.core.AscentCore` on the spatial model.

The spatial model's data (:data:`.ascent.SPATIAL_ASCENT`): the vehicle's modal table over the
burn (:func:`~flexrocket_env.dynamics.modal_table3d.modal_table`, from the vehicle's own modal
source), built once per env, and the 3-D step kernels (:mod:`._kernels3d`).
"""

from __future__ import annotations

from typing import Any

from ..dynamics.modal_table3d import ModalTable
from .ascent import SPATIAL_ASCENT, TABLE_ROWS
from .core import AscentCore

__all__ = ["AscentCore3D", "TABLE_ROWS"]


class AscentCore3D(AscentCore):
    """N 3-D rockets flying the ascent task: ``AscentCore(num_envs, task, SPATIAL_ASCENT)``."""

    def __init__(self, num_envs: int, task: Any) -> None:
        super().__init__(num_envs, task, SPATIAL_ASCENT)

    @property
    def table(self) -> ModalTable:
        """The modal table over the burn."""
        assert self.prepared.table is not None
        return self.prepared.table

    @property
    def free_flight_hz_max(self) -> float:
        """Highest free-flight frequency at burnout (Hz)."""
        return self.prepared.free_flight_hz_max
