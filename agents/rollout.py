"""The one episode loop of the project: N rockets flown to the end of their episodes.

:func:`rollout` flies a batch-first controller (:mod:`agents.controllers.base`) on a native
vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``, one rocket
per sub-env) or on a single env (N = 1: the batch axis is added to the observation and the
``info`` entries and removed from the action).  Every rocket is flown until its episode ends
(terminated or truncated); a vector env's finished sub-envs keep stepping (their next-step
autoreset) but are no longer *active*, and nothing about them is recorded.

What is recorded is up to the *observers* (:class:`Observer`): :class:`EpisodeMetrics`
(pitch-error RMS, peak loads and gimbal use: ``flexrocket evaluate``, Monte Carlo, the
training report), :class:`InfoTrace` (``info`` entries every step: the evaluation plots,
Monte Carlo replays, the closed-loop reproduction), or a caller's own.  The loop itself keeps
the returns, step counts, successes and end reasons (:class:`Episodes`).

Used by :func:`agents.evaluation.run_episode`, :func:`agents.training.evaluate_controller`,
the Monte Carlo batches (:mod:`flexrocket_env.experiments.montecarlo.runner`) and the
closed-loop reproduction (``fly(env, ctrl, seed, observers=[InfoTrace(...)])``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from agents.controllers.base import Controller
from flexrocket_env.records import END_REASONS

__all__ = [
    "EpisodeMetrics",
    "Episodes",
    "EveryStep",
    "InfoTrace",
    "Observer",
    "batch_info",
    "rollout",
]

Info = Mapping[str, Any]


class batch_info(Mapping[str, Any]):  # noqa: N801 (a view, used like a function)
    """A single env's ``info`` seen as a batch of one row: every entry as an array (1,)."""

    def __init__(self, info: Mapping[str, Any]) -> None:
        self._info = info

    def __getitem__(self, key: str) -> NDArray:
        v = self._info[key]
        if isinstance(v, str) or v is None:
            return np.array([v], dtype=object)
        return np.asarray(v)[None] if np.ndim(v) else np.array([v])

    def __iter__(self) -> Iterator[str]:
        return iter(self._info)

    def __len__(self) -> int:
        return len(self._info)


class Observer(Protocol):
    """Records what it needs of a rollout of N rockets (``info`` entries are arrays (N,))."""

    def start(self, info: Info) -> None:
        """After the reset: the first ``info``."""

    def step(self, k: int, info: Info, active: NDArray[np.bool_]) -> None:
        """After control step ``k`` (1, 2, ...); ``active``: the rockets flown in it."""

    def end(self, ended: NDArray[np.bool_], info: Info) -> None:
        """The episodes of the rockets in ``ended`` ended at this step (``info``: its info)."""


@dataclass
class Episodes:
    """What the loop keeps of N episodes; arrays of shape (N,)."""

    seeds: list[int | None]
    steps: NDArray[np.int64]
    returns: NDArray[np.float64]
    success: NDArray[np.bool_]
    reason: NDArray[np.object_]  # termination reason, "time_limit" for a truncation
    t_end_s: NDArray[np.float64]

    @property
    def n(self) -> int:
        """Number of rockets N."""
        return len(self.seeds)


def _seeds(env: Any, seed: int | Sequence[int] | None, n: int) -> list[int | None]:
    if seed is None or isinstance(seed, (int, np.integer)):
        if n == 1:
            return [None if seed is None else int(seed)]
        if seed is None:
            return [None] * n
        return [int(seed) + i for i in range(n)]
    s = [int(x) for x in seed]
    if len(s) != n:
        raise ValueError(f"seed: one seed per rocket ({n}), got {len(s)}")
    return s


def rollout(
    env: Any,
    controller: Controller,
    seed: int | Sequence[int] | None = None,
    *,
    options: Mapping[str, Any] | None = None,
    observers: Sequence[Observer] = (),
) -> Episodes:
    """Fly one episode per rocket of ``env`` (a native vector env of N sub-envs, or a single
    env) with ``controller`` (N rows).

    ``seed``: one per rocket, or an int (sub-env i gets ``seed + i``); ``options`` go to
    ``env.reset`` (a vector env's per-sub-env lists included).  The controller's rows are
    all reset before the first step.
    """
    vector = hasattr(env, "num_envs")
    n = int(env.num_envs) if vector else 1
    if getattr(controller, "n", n) != n:
        raise ValueError(f"controller: {controller.n} rows for {n} rockets")
    seeds = _seeds(env, seed, n)
    if vector:
        obs, info = env.reset(seed=seeds, options=dict(options) if options else None)
    else:
        o, i0 = env.reset(seed=seeds[0], options=dict(options) if options else None)
        obs, info = np.asarray(o)[None], batch_info(i0)
    controller.reset()
    for ob in observers:
        ob.start(info)
    active = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    ret = np.zeros(n)
    success = np.zeros(n, dtype=bool)
    reason = np.array([""] * n, dtype=object)
    t_end = np.zeros(n)
    k = 0
    while active.any():
        a = controller.act(obs)
        if vector:
            obs, r, te, tr, info = env.step(a)
        else:
            o, r1, te1, tr1, i1 = env.step(a[0])
            obs, info = np.asarray(o)[None], batch_info(i1)
            r, te, tr = np.array([float(r1)]), np.array([bool(te1)]), np.array([bool(tr1)])
        k += 1
        steps[active] += 1
        ret[active] += np.asarray(r, dtype=np.float64)[active]
        for ob in observers:
            ob.step(k, info, active)
        ended = active & (np.asarray(te) | np.asarray(tr))
        if ended.any():
            if "termination_code" in info:  # an env made with numeric_info=True
                codes = np.asarray(info["termination_code"])[ended]
                reason[ended] = np.asarray(END_REASONS, dtype=object)[codes]
            else:
                reason[ended] = info["termination_reason"][ended]
            success[ended] = np.asarray(info["is_success"])[ended]
            t_end[ended] = np.asarray(info["time_s"])[ended]
            for ob in observers:
                ob.end(ended, info)
            active = active & ~ended
    reason = np.array([x or "time_limit" for x in reason], dtype=object)
    return Episodes(seeds, steps, ret, success, reason, t_end)


class EpisodeMetrics:
    """Per rocket: sum of squared pitch (and attitude) errors and the peaks of q alpha, the
    root bending moment and the gimbal angle and rate, over the control steps (SI)."""

    def __init__(self, n: int) -> None:
        self.err2, self.att2 = np.zeros(n), np.zeros(n)
        self.max_qalpha_Pa_rad, self.max_root_moment_Nm = np.zeros(n), np.zeros(n)
        self.max_theta2_rad, self.max_theta2_rate_radps = np.zeros(n), np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)

    def start(self, info: Info) -> None:
        """Nothing before the first step."""

    def step(self, k: int, info: Info, active: NDArray[np.bool_]) -> None:
        """Accumulate the active rockets' errors and peaks."""
        a = active
        e = np.asarray(info["pitch_error_rad"], dtype=np.float64)
        ea = np.asarray(info.get("attitude_error_rad", e), dtype=np.float64)
        self.err2[a] += e[a] * e[a]
        self.att2[a] += ea[a] * ea[a]
        self.steps[a] += 1
        qa = np.asarray(info["qalpha_Pa_rad"], dtype=np.float64)  # q |alpha| >= 0
        self.max_qalpha_Pa_rad[a] = np.maximum(self.max_qalpha_Pa_rad[a], qa[a])
        for peak, key in (
            (self.max_root_moment_Nm, "root_moment_Nm"),
            (self.max_theta2_rad, "theta2_rad"),
            (self.max_theta2_rate_radps, "theta2_rate_radps"),
        ):
            v = np.asarray(info[key], dtype=np.float64)
            peak[a] = np.maximum(peak[a], np.abs(v[a]))

    def end(self, ended: NDArray[np.bool_], info: Info) -> None:
        """Nothing at the end."""

    @staticmethod
    def _rms_deg(s2: NDArray[np.float64], steps: NDArray[np.int64]) -> NDArray[np.float64]:
        # math.degrees / math.sqrt row by row: the same floats for any batch
        return np.array([math.degrees(math.sqrt(s / max(int(m), 1))) for s, m in zip(s2, steps)])

    @property
    def pitch_rms_deg(self) -> NDArray[np.float64]:
        """RMS of the pitch error over each episode (deg)."""
        return self._rms_deg(self.err2, self.steps)

    @property
    def attitude_rms_deg(self) -> NDArray[np.float64]:
        """RMS of the attitude error (pitch and yaw in 3-D) over each episode (deg)."""
        return self._rms_deg(self.att2, self.steps)

    @property
    def max_gimbal_deg(self) -> NDArray[np.float64]:
        """Peak |gimbal angle| (deg)."""
        return np.array([math.degrees(x) for x in self.max_theta2_rad])

    @property
    def max_gimbal_rate_degps(self) -> NDArray[np.float64]:
        """Peak |gimbal rate| (deg/s)."""
        return np.array([math.degrees(x) for x in self.max_theta2_rate_radps])


class InfoTrace:
    """``info`` entries of every rocket at the reset and after every step it flew.

    ``columns``: the ``info`` keys; ``every``: keep every ``every``-th step (the reset is
    sample 0).  :meth:`trace` gives one rocket's samples.
    """

    def __init__(self, columns: Sequence[str], every: int = 1) -> None:
        self.columns = tuple(columns)
        self.every = int(every)
        self._samples: list[tuple[NDArray[np.bool_], dict[str, NDArray]]] = []

    def _take(self, info: Info, rows: NDArray[np.bool_]) -> None:
        self._samples.append((rows.copy(), {c: np.asarray(info[c]).copy() for c in self.columns}))

    def start(self, info: Info) -> None:
        """Sample 0: the reset."""
        n = len(np.asarray(info[self.columns[0]]))
        self._take(info, np.ones(n, dtype=bool))

    def step(self, k: int, info: Info, active: NDArray[np.bool_]) -> None:
        """Every ``every``-th step of the active rockets."""
        if k % self.every == 0:
            self._take(info, active)

    def end(self, ended: NDArray[np.bool_], info: Info) -> None:
        """Nothing at the end."""

    def trace(self, i: int = 0) -> dict[str, NDArray]:
        """Rocket ``i``'s samples: column -> array (samples,)."""
        rows = [(m, v) for m, v in self._samples if m[i]]
        return {c: np.array([v[c][i] for _, v in rows]) for c in self.columns}


class EveryStep:
    """Calls ``fn(info, rows)`` at the reset (all rows) and after every step (the rows flown
    in it): an observer for a caller's own records (e.g. the closed-loop reproduction, which
    also reads the env's state)."""

    def __init__(self, fn: Any) -> None:
        self.fn = fn

    def start(self, info: Info) -> None:
        """The reset."""
        n = len(np.asarray(info["time_s"]))
        self.fn(info, np.ones(n, dtype=bool))

    def step(self, k: int, info: Info, active: NDArray[np.bool_]) -> None:
        """Every step."""
        self.fn(info, active)

    def end(self, ended: NDArray[np.bool_], info: Info) -> None:
        """Nothing at the end."""
