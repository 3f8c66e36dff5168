"""Batched core of ``FlexRocket3D-v0``: N 3-D rockets as arrays (the 3-D :mod:`.core`).

:class:`AscentCore3D` builds, once per env, the vehicle's modal table over the burn
(:func:`~flexrocket_env.dynamics.modal_table3d.modal_table`, from the vehicle's own modal
source: closed-form, frozen, re-solved or interpolated FE modes), holds the (N, n) states and
the per-rocket parameters drawn at reset, and runs one control step of all rockets in one JIT
call (:mod:`._kernels3d`).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics import layout3d as lx
from ..dynamics.frequencies3d import frequencies3d
from ..dynamics.modal3d import modal_source
from ..dynamics.modal_table3d import ModalTable, modal_table
from ..dynamics.params import model_options
from ..dynamics.params3d import Vehicle3D, load_vehicle3d
from ..records import EPISODE_3D, FULL_STATE_3D, INFO_3D, SENSORS_3D, TASK_3D
from . import _kernels3d as K3
from .core import PARALLEL_MIN_ROWS, AscentCore
from .task3d import AscentTask3D, sample_episodes3d, task_constants3d

__all__ = ["AscentCore3D", "TABLE_ROWS"]

#: rows of the modal table over the burn (interpolation error: tests/test_env3d.py)
TABLE_ROWS = 33


@lru_cache(maxsize=16)
def _vehicle_data(
    vehicle: str, model: str, station: float, damping: float
) -> tuple[Vehicle3D, NDArray[np.float64], ModalTable, float]:
    """(vehicle, packed parameters, modal table, highest free-flight frequency at burnout)."""
    v = load_vehicle3d(vehicle)
    opts = model_options(model)
    p3 = lx.pack3d(v, opts)
    p3.setflags(write=False)
    src = modal_source(v, opts)
    tab = modal_table(src, TABLE_ROWS, station_m=station * v.beam.length_m, damping_add=damping)
    ff = frequencies3d(v, opts, v.propulsion.burn_time_s)["free_flight_hz"]
    return v, p3, tab, float(max(ff)) if ff else 0.0


class AscentCore3D(AscentCore):
    """N 3-D rockets flying the ascent task: :class:`.core.AscentCore` (``reset_rows``,
    the arrays) with the 3-D vehicle, episode draws and step kernel."""

    def __init__(self, num_envs: int, task: AscentTask3D) -> None:
        self.task = task
        self.num_envs = N = int(num_envs)
        self.vehicle, self.p0, self.table, self.free_flight_hz_max = _vehicle_data(
            task.vehicle, task.model, task.sensor_station, task.structural_damping
        )
        self.mu = self.vehicle.n_modes_total
        self.C = task_constants3d(task, self.p0, self.free_flight_hz_max, self.table.n)
        self.n_state = lx.state_size(self.mu)
        full = task.observation_mode == "full_state"
        self.obs_record = FULL_STATE_3D if full else SENSORS_3D
        self.n_obs = self.obs_record.size(self.mu)
        t = self.table
        self._tabs = K3.Tables(
            np.ascontiguousarray(t.flat),
            np.ascontiguousarray(t.root),
            np.ascontiguousarray(t.station_phi.reshape(t.n, -1)),
            np.ascontiguousarray(t.station_slope.reshape(t.n, -1)),
            np.ascontiguousarray(t.tip.reshape(t.n, -1)),
        )
        self.info_record = INFO_3D
        self._allocate(EPISODE_3D.size(self.mu), len(INFO_3D))
        self._step = K3.step3d_parallel if N >= PARALLEL_MIN_ROWS else K3.step3d_serial

    @property
    def substeps(self) -> int:
        """RK4 steps per control step."""
        return int(self.C[TASK_3D.at.substeps])

    def _sample(
        self, rngs: Sequence[np.random.Generator], overrides: Sequence[Any] | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint64]]:
        return sample_episodes3d(rngs, self.task, self.p0, overrides)

    def _initial_state(self) -> NDArray[np.float64]:
        return lx.initial_state(self.mu)

    def _observe(self, rows: NDArray[np.int64]) -> None:
        K3.observe_rows3(rows, self.batch, self._tabs, self.C)

    def step(self, action: NDArray[np.float64]) -> None:
        """Advance every rocket by one control step; ``action`` (N, 2) float64 (pitch, yaw),
        already checked finite; clipped to [-1, 1] here."""
        self._step(action, self.batch, self._tabs, self.C)
