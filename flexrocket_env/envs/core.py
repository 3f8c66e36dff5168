"""Batched core of the ascent envs: N rockets as arrays, shared by the single and vector env.

:class:`AscentCore` holds the (N, n) state, the per-rocket packed parameters and episode
constants drawn at reset, and runs one control step of all rockets in one JIT call.  It is
written against an :class:`~.ascent.AscentModel` (the planar :data:`~.ascent.PLANAR_ASCENT`
by default, the spatial :data:`~.ascent.SPATIAL_ASCENT` for the 3-D env), never against one
model.  The single env is the N = 1 case; the vector env uses N rows.  Neither knows any
physics: the dynamics are :mod:`flexrocket_env.dynamics`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics.params import model_options
from ..records import REWARDS, TASK
from . import _kernels as K
from .ascent import PLANAR_ASCENT, AscentModel

__all__ = ["AscentCore", "PARALLEL_MIN_ROWS"]

#: below this batch size one thread is faster than numba's thread pool
PARALLEL_MIN_ROWS = 64


class AscentCore:
    """N rockets flying the ascent task.

    Parameters
    ----------
    num_envs : number of rockets N.
    task : the task parameters (of ``model.make_task``).
    model : the model the rockets fly (default: the planar one).
    """

    def __init__(self, num_envs: int, task: Any, model: AscentModel = PLANAR_ASCENT) -> None:
        self.task = task
        self.model = model
        self.num_envs = N = int(num_envs)
        prep = model.prepare(task)
        self.prepared = prep
        self.options = model_options(task.model) if prep.options is None else prep.options
        self.vehicle, self.p0, self.mu, self.C = prep.vehicle, prep.p0, prep.mu, prep.C
        self.modes = prep.modes
        self.n_state = model.model.state.size(self.mu)
        self.obs_record = model.observation(task.observation_mode)
        self.n_obs = self.obs_record.size(self.mu)
        self.info_record = model.info
        self.episode_record = model.episode
        #: the model's initial state (built once: the 3-D one composes a quaternion, a third
        #: of a 3-D reset's time when rebuilt per reset)
        self.y_initial = model.model.initial_state(self.mu)
        self.y_initial.setflags(write=False)
        self.Y = np.tile(self.y_initial, (N, 1))
        self.T = np.zeros(N)
        self.P = np.tile(self.p0, (N, 1))
        self.D = np.zeros((N, model.episode.size(self.mu)))
        self.seeds = np.zeros(N, dtype=np.uint64)
        self.steps = np.zeros(N, dtype=np.int64)
        self.obs = np.zeros((N, self.n_obs), dtype=np.float32)
        self.info = np.zeros((N, len(model.info)))
        self.terms = np.zeros((N, len(REWARDS)))
        self.reward = np.zeros(N)
        self.code = np.zeros(N, dtype=np.int8)
        #: the same arrays as one argument of the step kernels
        self.batch = K.Batch(
            self.Y, self.T, self.P, self.D, self.seeds, self.steps, self.obs, self.info,
            self.terms, self.reward, self.code,
        )  # fmt: skip
        # kernel arguments after the action (or rows): the batch's and the model's tables'
        # fields, then C (positional: numba dispatches a namedtuple argument slowly)
        self._args = (*self.batch, *(a for t in prep.extra for a in t), self.C)
        if N >= PARALLEL_MIN_ROWS:
            self._step = model.step_parallel
        elif model.step_rows is not None and N < model.block_rows:
            self._step = model.step_rows
        else:
            self._step = model.step_serial

    @property
    def substeps(self) -> int:
        """RK4 steps per control step."""
        return int(self.C[TASK.at.substeps])

    @property
    def constants(self) -> dict[str, float]:
        """The task constants by name (:data:`flexrocket_env.records.TASK`)."""
        return TASK.unpack(self.C[: len(TASK)])

    @property
    def obs_scales(self) -> NDArray[np.float64]:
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
        P, D, seeds = self.model.sample([rngs[r] for r in rows], self.task, self.prepared, ov)
        self.P[rows] = P
        self.D[rows] = D
        self.seeds[rows] = seeds
        self.Y[rows] = self.y_initial
        self.T[rows] = 0.0
        self.steps[rows] = 0
        self.terms[rows] = 0.0
        self.reward[rows] = 0.0
        self.code[rows] = K.END.none
        self.model.observe_rows(rows, *self._args)

    def step(self, action: NDArray[np.float64]) -> None:
        """Advance every rocket by one control step; results land in obs/reward/terms/code/info.

        ``action`` (N, n_actions) float64, already checked finite; it is clipped to [-1, 1]
        here.
        """
        self._step(action, *self._args)
