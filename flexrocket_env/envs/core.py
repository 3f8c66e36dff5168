"""Batched core of ``FlexRocket-v0``: N rockets as arrays, shared by the single and vector env.

:class:`AscentCore` holds the (N, n) state, the per-rocket packed parameters and episode
constants drawn at reset, and runs one control step of all rockets in one JIT call
(:mod:`._kernels`).  The single env is the N = 1 case; the vector env uses N rows.  Neither
knows any physics: the dynamics are :mod:`flexrocket_env.dynamics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import load_vehicle
from ..dynamics import layout as ix
from ..dynamics.modes import cantilever_modes
from ..dynamics.params import model_options
from ..records import EPISODE, FULL_STATE, INFO, REWARDS, SENSORS, TASK
from . import _kernels as K
from .task import AscentTask, sample_episodes, task_constants

__all__ = ["AscentCore"]

#: below this batch size one thread is faster than numba's thread pool
PARALLEL_MIN_ROWS = 64


class AscentCore:
    """N rockets flying the ascent task.

    Parameters
    ----------
    num_envs : number of rockets N.
    task : the task parameters.
    """

    def __init__(self, num_envs: int, task: AscentTask) -> None:
        self.task = task
        self.num_envs = int(num_envs)
        self.vehicle = load_vehicle(task.vehicle)
        self.options = model_options(task.model)
        self.p0 = ix.pack(
            self.vehicle, self.options, theta2_limit_rad=np.radians(task.theta2_limit_deg)
        )
        self.mu = self.vehicle.body.n_modes
        self.modes = cantilever_modes(self.mu, self.vehicle.body.length_m)
        self.C = task_constants(task, self.p0)
        self.n_state = ix.state_size(self.mu)
        self.obs_record = FULL_STATE if task.observation_mode == "full_state" else SENSORS
        self.n_obs = self.obs_record.size(self.mu)
        self.info_record = INFO
        self._allocate(EPISODE.size(self.mu), len(INFO))
        self._step = K.step_parallel if self.num_envs >= PARALLEL_MIN_ROWS else K.step_serial

    def _allocate(self, n_episode: int, n_info: int) -> None:
        """The batch arrays: states at the start, parameters, ``n_episode`` episode constants
        and ``n_info`` diagnostics per rocket, observations, reward terms, end codes."""
        N = self.num_envs
        self.Y = np.tile(self._initial_state(), (N, 1))
        self.T = np.zeros(N)
        self.P = np.tile(self.p0, (N, 1))
        self.D = np.zeros((N, n_episode))
        self.seeds = np.zeros(N, dtype=np.uint64)
        self.steps = np.zeros(N, dtype=np.int64)
        self.obs = np.zeros((N, self.n_obs), dtype=np.float32)
        self.info = np.zeros((N, n_info))
        self.terms = np.zeros((N, len(REWARDS)))
        self.reward = np.zeros(N)
        self.code = np.zeros(N, dtype=np.int8)
        #: the same arrays as one argument of the step kernels
        self.batch = K.Batch(
            self.Y, self.T, self.P, self.D, self.seeds, self.steps, self.obs, self.info,
            self.terms, self.reward, self.code,
        )  # fmt: skip

    @property
    def constants(self) -> dict[str, float]:
        """The task constants by name (:data:`flexrocket_env.records.TASK`)."""
        return TASK.unpack(self.C[: len(TASK)])

    @property
    def obs_scales(self):  # noqa: ANN201
        """Scale of every observation entry: physical value = obs x scale."""
        return self.obs_record.scales(self.mu, self.constants)

    def reset_rows(
        self,
        rows: Sequence[int] | NDArray[np.integer],
        rngs: Sequence[np.random.Generator],
        overrides: Sequence[dict[str, float] | None] | None = None,
    ) -> None:
        """Start new episodes in ``rows``, drawing each from ``rngs[row]``.

        ``overrides``: None, or one ``{episode parameter: value}`` mapping (or None) per row of
        the batch, indexed by row like ``rngs``; it replaces drawn values
        (:func:`~flexrocket_env.envs.task.sample_episodes`).
        """
        rows = np.asarray(rows, dtype=np.int64)
        ov = None if overrides is None else [overrides[r] for r in rows]
        P, D, seeds = self._sample([rngs[r] for r in rows], ov)
        self.P[rows] = P
        self.D[rows] = D
        self.seeds[rows] = seeds
        self.Y[rows] = self._initial_state()
        self.T[rows] = 0.0
        self.steps[rows] = 0
        self.terms[rows] = 0.0
        self.reward[rows] = 0.0
        self.code[rows] = K.END.none
        self._observe(rows)

    # -- what the 3-D core (:mod:`.core3d`) replaces ----------------------------------------
    def _sample(
        self, rngs: Sequence[np.random.Generator], overrides: Sequence[Any] | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.uint64]]:
        return sample_episodes(rngs, self.task, self.p0, self.modes, overrides)

    def _initial_state(self) -> NDArray[np.float64]:
        return ix.initial_state(self.mu)

    def _observe(self, rows: NDArray[np.int64]) -> None:
        K.observe_rows(rows, self.batch, self.C)

    def step(self, action: NDArray[np.float64]) -> None:
        """Advance every rocket by one control step; results land in obs/reward/terms/code/info.

        ``action`` (N,) float64, already checked finite; it is clipped to [-1, 1] here.
        """
        self._step(action, self.batch, self.C)
