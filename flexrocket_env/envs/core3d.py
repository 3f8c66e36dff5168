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

import numpy as np
from numpy.typing import NDArray

from ..dynamics import layout3d as lx
from ..dynamics.frequencies3d import frequencies3d
from ..dynamics.modal3d import modal_source
from ..dynamics.modal_table3d import ModalTable, modal_table
from ..dynamics.params import model_options
from ..dynamics.params3d import Vehicle3D, load_vehicle3d
from . import _kernels as K
from . import _kernels3d as K3
from .core import PARALLEL_MIN_ROWS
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


class AscentCore3D:
    """N 3-D rockets flying the ascent task (the interface of :class:`.core.AscentCore`)."""

    def __init__(self, num_envs: int, task: AscentTask3D) -> None:
        self.task = task
        self.num_envs = N = int(num_envs)
        self.vehicle, self.p0, self.table, self.free_flight_hz_max = _vehicle_data(
            task.vehicle, task.model, task.sensor_station, task.structural_damping
        )
        self.mu = self.vehicle.n_modes_total
        self.C = task_constants3d(task, self.p0, self.free_flight_hz_max, self.table.n)
        self.n_state = lx.state_size(self.mu)
        self.n_obs = (
            K3.n_obs_full3(self.mu) if task.observation_mode == "full_state" else K3.N_OBS_SENSORS3
        )
        t = self.table
        self._tabs = (
            np.ascontiguousarray(t.flat),
            np.ascontiguousarray(t.root),
            np.ascontiguousarray(t.station_phi.reshape(t.n, -1)),
            np.ascontiguousarray(t.station_slope.reshape(t.n, -1)),
            np.ascontiguousarray(t.tip.reshape(t.n, -1)),
        )
        self.Y = np.tile(lx.initial_state(self.mu), (N, 1))
        self.T = np.zeros(N)
        self.P = np.tile(self.p0, (N, 1))
        self.D = np.zeros((N, K3.ND3 + self.mu))
        self.seeds = np.zeros(N, dtype=np.uint64)
        self.steps = np.zeros(N, dtype=np.int64)
        self.obs = np.zeros((N, self.n_obs), dtype=np.float32)
        self.info = np.zeros((N, K3.NI3))
        self.terms = np.zeros((N, K.NR))
        self.reward = np.zeros(N)
        self.code = np.zeros(N, dtype=np.int8)
        self._step = K3.step3d_parallel if N >= PARALLEL_MIN_ROWS else K3.step3d_serial

    @property
    def substeps(self) -> int:
        """RK4 steps per control step."""
        return int(self.C[K.C_NSUB])

    def reset_rows(
        self,
        rows: Sequence[int] | NDArray[np.integer],
        rngs: Sequence[np.random.Generator],
        overrides: Sequence[dict[str, float] | None] | None = None,
    ) -> None:
        """Start new episodes in ``rows``, drawing each from ``rngs[row]`` (``overrides``: one
        mapping or None per row of the batch, as :meth:`.core.AscentCore.reset_rows`)."""
        rows = np.asarray(rows, dtype=np.int64)
        ov = None if overrides is None else [overrides[r] for r in rows]
        P, D, seeds = sample_episodes3d([rngs[r] for r in rows], self.task, self.p0, ov)
        self.P[rows] = P
        self.D[rows] = D
        self.seeds[rows] = seeds
        self.Y[rows] = lx.initial_state(self.mu)
        self.T[rows] = 0.0
        self.steps[rows] = 0
        self.terms[rows] = 0.0
        self.reward[rows] = 0.0
        self.code[rows] = K.END_NONE
        K3.observe_rows3(
            rows, self.Y, self.T, self.P, self.D, *self._tabs, self.seeds, self.steps, self.C,
            self.obs, self.info,
        )  # fmt: skip

    def step(self, action: NDArray[np.float64]) -> None:
        """Advance every rocket by one control step; ``action`` (N, 2) float64 (pitch, yaw),
        already checked finite; clipped to [-1, 1] here."""
        self._step(
            action, self.Y, self.T, self.P, self.D, *self._tabs, self.seeds, self.steps,
            self.C, self.obs, self.info, self.terms, self.reward, self.code,
        )  # fmt: skip
