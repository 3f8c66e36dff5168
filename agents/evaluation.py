"""Evaluating controllers on seeded episodes of ``FlexRocket-v0``: metrics, tables, plots.

The library behind ``flexrocket evaluate`` (``scripts/evaluate.py``) and the Monte Carlo
campaigns (:mod:`flexrocket_env.experiments.montecarlo`); the episodes are flown by the one
loop :func:`agents.rollout.rollout`, batched through the env's native vector env, the
controllers built by name (:func:`agents.controllers.registry.make_controller`).  Episode k
uses ``seed = S + k`` for every controller and any batch size, so all controllers meet the
same winds, gusts, dispersions and sensor noise.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import sys
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexrocket_env import ENV_ID, ENV_ID_3D
from flexrocket_env.atomic import write_atomic

from .controllers.registry import ENV_IDS, label, make_controller
from .rollout import EpisodeMetrics, InfoTrace, rollout

__all__ = [
    "DEFAULT_BATCH",
    "EpisodeResult",
    "MAX_BATCH",
    "Summary",
    "batch_size",
    "ENV_IDS",
    "ENV_ID_3D",
    "episode_figure",
    "episode_results",
    "evaluate",
    "make_controller",
    "run_episode",
    "table_md",
    "table_text",
    "write_results",
]

#: the ``info`` entries of an episode's recorded time history (the episode plots, replays)
TRACE_COLUMNS = (
    "time_s",
    "theta1_rad",
    "pitch_ref_rad",
    "alpha_rad",
    "tip_deflection_m",
    "theta2_rad",
    "gimbal_torque_Nm",
    "qalpha_Pa_rad",
    "root_moment_Nm",
)
SUMMARY_COLUMNS = (
    "controller",
    "episodes",
    "success_rate",
    "pitch_rms_deg",
    "attitude_rms_deg",
    "max_qalpha_Pa_rad",
    "mean_qalpha_Pa_rad",
    "max_bending_frac",
    "mean_bending_frac",
    "max_gimbal_deg",
    "max_gimbal_rate_degps",
    "mean_return",
    "failures",
)


@dataclass
class EpisodeResult:
    """Metrics of one episode (SI unless the name says otherwise)."""

    seed: int
    success: bool
    reason: str
    t_end_s: float
    pitch_rms_deg: float
    max_qalpha_Pa_rad: float
    max_bending_frac: float
    max_gimbal_deg: float
    max_gimbal_rate_degps: float
    ret: float
    trace: dict[str, np.ndarray] | None = None
    attitude_rms_deg: float = float("nan")  # pitch and yaw (3-D); = pitch_rms_deg in the plane


@dataclass
class Summary:
    """One controller over all episodes."""

    controller: str
    episodes: list[EpisodeResult]
    config: dict[str, Any] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        """The summary.csv row (first columns: controller, episodes, success_rate)."""
        e = self.episodes
        fails = Counter(r.reason for r in e if not r.success)
        return {
            "controller": self.controller,
            "episodes": len(e),
            "success_rate": sum(r.success for r in e) / len(e),
            "pitch_rms_deg": float(np.mean([r.pitch_rms_deg for r in e])),
            "attitude_rms_deg": float(np.mean([r.attitude_rms_deg for r in e])),
            "max_qalpha_Pa_rad": max(r.max_qalpha_Pa_rad for r in e),
            # the mean over episodes of each episode's peak (as mean_bending_frac)
            "mean_qalpha_Pa_rad": float(np.mean([r.max_qalpha_Pa_rad for r in e])),
            "max_bending_frac": max(r.max_bending_frac for r in e),
            "mean_bending_frac": float(np.mean([r.max_bending_frac for r in e])),
            "max_gimbal_deg": max(r.max_gimbal_deg for r in e),
            "max_gimbal_rate_degps": max(r.max_gimbal_rate_degps for r in e),
            "mean_return": float(np.mean([r.ret for r in e])),
            "failures": ";".join(f"{k}:{v}" for k, v in sorted(fails.items())),
        }


def episode_results(
    env: Any,
    ctrl: Any,
    seed: int | Sequence[int],
    record: bool = False,
    options: Any = None,
    observers: Sequence[Any] = (),
    trace_rows: Sequence[int] | None = None,
) -> list[EpisodeResult]:
    """Fly one episode per rocket of ``env`` (a single env or a native vector env) with the
    batch-first ``ctrl`` (:func:`agents.rollout.rollout`); metrics from ``info`` (true pitch
    error, loads, gimbal); ``record``: the time history of :data:`TRACE_COLUMNS`;
    ``trace_rows``: the rockets whose time history is kept (default all, with ``record``);
    ``observers``: more observers of the rollout (e.g. a progress bar)."""
    task = env.unwrapped.task
    v1 = "bending_load_frac" in env.unwrapped.core.info_record.names
    n = getattr(env, "num_envs", 1)
    metrics = EpisodeMetrics(n)
    trace = InfoTrace(TRACE_COLUMNS) if record else None
    mine = [metrics] if trace is None else [metrics, trace]
    ep = rollout(env, ctrl, seed, options=options, observers=[*mine, *observers])
    keep = set(range(n) if trace_rows is None else trace_rows)
    pitch, att = metrics.pitch_rms_deg, metrics.attitude_rms_deg
    gim, rate = metrics.max_gimbal_deg, metrics.max_gimbal_rate_degps
    return [
        EpisodeResult(
            seed=ep.seeds[i],
            success=bool(ep.success[i]),
            reason=str(ep.reason[i]),
            t_end_s=float(ep.t_end_s[i]),
            pitch_rms_deg=float(pitch[i]),
            max_qalpha_Pa_rad=float(metrics.max_qalpha_Pa_rad[i]),
            # v1: the station loads' bending_load_frac; v0: |M_root| / bending_limit_Nm
            max_bending_frac=float(metrics.max_bending_load_frac[i])
            if v1
            else float(metrics.max_root_moment_Nm[i]) / task.bending_limit_Nm,
            max_gimbal_deg=float(gim[i]),
            max_gimbal_rate_degps=float(rate[i]),
            ret=float(ep.returns[i]),
            trace=None if trace is None or i not in keep else trace.trace(i),
            attitude_rms_deg=float(att[i]),
        )
        for i in range(n)
    ]


def run_episode(env: Any, ctrl: Any, seed: int, record: bool = False) -> EpisodeResult:
    """Fly one episode of a single env with a one-row controller (:func:`episode_results`)."""
    return episode_results(env, ctrl, seed, record)[0]


#: episodes flown together in one native vector env by default (``min(episodes, 64)``)
DEFAULT_BATCH = 64
#: the largest batch (rows of one vector env and its controller)
MAX_BATCH = 4096


def batch_size(episodes: int, batch: int | None = None) -> int:
    """The rockets per vector env: ``batch`` checked, or ``min(episodes, DEFAULT_BATCH)``."""
    if batch is None:
        return max(1, min(int(episodes), DEFAULT_BATCH))
    if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)):
        raise ValueError(f"batch: must be a whole number in [1, {MAX_BATCH}], got {batch!r}")
    if not 1 <= batch <= MAX_BATCH:
        raise ValueError(f"batch: must be a whole number in [1, {MAX_BATCH}], got {batch}")
    return int(batch)


class _Progress:
    """An observer that counts the episodes of a batch as they end on a tqdm bar."""

    def __init__(self, bar: Any, tag: str) -> None:
        self.bar, self.tag = bar, tag

    def start(self, info: Any) -> None:
        """The controller of the batch."""
        self.bar.set_postfix_str(self.tag, refresh=True)

    def step(self, k: int, info: Any, active: Any) -> None:
        """The control step reached, every 250 steps (5 s of flight)."""
        if k % 250 == 0:
            self.bar.set_postfix_str(f"{self.tag}, step {k}", refresh=True)

    def end(self, ended: Any, info: Any) -> None:
        """One tick per ended episode."""
        self.bar.update(int(np.count_nonzero(ended)))


def evaluate(
    controllers: Sequence[str],
    episodes: int,
    seed: int,
    env_kwargs: dict[str, Any],
    configs: dict[str, str] | None = None,
    progress: bool = True,
    env_id: str = ENV_ID,
    sb3: Mapping[str, Any] | None = None,
    batch: int | None = None,
    threads: int | None = 1,
) -> list[Summary]:
    """Run ``episodes`` seeded episodes (seed + k) for every controller on ``env_id``.

    The episodes fly ``batch`` at a time (default ``min(episodes, 64)``) in the env's native
    vector env (:func:`gymnasium.make_vec` with ``vectorization_mode="vector_entry_point"``),
    one controller row per rocket: sub-env i of a batch starting at episode k is seeded
    ``seed + k + i``, which is the single env's episode ``k + i`` step for step, and the
    controllers act row by row with the same floats for any batch, so the results do not
    depend on ``batch`` (``batch=1`` flies one rocket per vector env).  ``threads``: numba
    threads of a batch of 64 or more rockets (the parallel step kernel; each rocket is
    computed alone, so the results do not depend on it either), 1 by default: on a loaded
    machine a parallel step waits for a busy core (a batch of 64 planar PID episodes took
    17.8 s of CPU with 2 threads at load 15, 2.7 s with 1); None keeps numba's setting.

    ``sb3``: keywords of ``SB3Controller.load`` for model paths (``algo``, ``trust_pickle``).
    """
    b = batch_size(episodes, batch)
    with _numba_threads(threads):
        return _evaluate(controllers, episodes, seed, env_kwargs, configs, progress, env_id, sb3, b)


@contextlib.contextmanager
def _numba_threads(threads: int | None) -> Iterator[None]:
    """numba's thread count for parallel kernels launched from this thread, then restored."""
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is the fast extra
        yield
        return
    if threads is None:
        yield
        return
    top = numba.config.NUMBA_NUM_THREADS
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise ValueError(f"threads: must be a whole number in [1, {top}], got {threads!r}")
    if not 1 <= threads <= top:
        raise ValueError(f"threads: must be a whole number in [1, {top}], got {threads}")
    before = numba.get_num_threads()
    numba.set_num_threads(int(threads))
    try:
        yield
    finally:
        numba.set_num_threads(before)


def _evaluate(
    controllers: Sequence[str],
    episodes: int,
    seed: int,
    env_kwargs: dict[str, Any],
    configs: dict[str, str] | None,
    progress: bool,
    env_id: str,
    sb3: Mapping[str, Any] | None,
    b: int,
) -> list[Summary]:
    import gymnasium as gym

    out = []
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(
                total=episodes * len(controllers), desc="evaluate", unit="ep", file=sys.stderr
            )
        except ImportError:  # pragma: no cover - tqdm is in the plot extra
            bar = None
    try:
        for name in controllers:
            tag = label(name)
            res: list[EpisodeResult] = []
            tools: dict[int, tuple[Any, Any]] = {}  # rows -> (vector env, controller)
            cfg: dict[str, Any] = {}
            kw: dict[str, Any] = {}
            for start in range(0, episodes, b):
                n = min(b, episodes - start)
                if n not in tools:
                    ctrl, kw, cfg = make_controller(
                        name, env_kwargs, configs or {}, env_id, n=n, sb3=sb3
                    )
                    venv = gym.make_vec(
                        env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw
                    )
                    if hasattr(ctrl, "check_env"):
                        ctrl.check_env(venv)  # SB3: same spaces and modes as in training
                    tools[n] = (venv, ctrl)
                venv, ctrl = tools[n]
                extra = [] if bar is None else [_Progress(bar, tag)]
                seeds = [seed + start + i for i in range(n)]
                # episode 0's time history is kept (the episode plot)
                res += episode_results(
                    venv, ctrl, seeds, record=start == 0, observers=extra, trace_rows=[0]
                )
            for venv, _ in tools.values():
                venv.close()
            out.append(Summary(tag, res, {"controller": cfg, "env_kwargs": kw}))
    finally:
        if bar is not None:
            bar.close()
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def table_md(rows: list[dict[str, Any]]) -> str:
    """Markdown table of the summary rows."""
    head = "| " + " | ".join(SUMMARY_COLUMNS) + " |"
    sep = "|" + "---|" * len(SUMMARY_COLUMNS)
    body = ["| " + " | ".join(_fmt(r[c]) for c in SUMMARY_COLUMNS) + " |" for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


def table_text(rows: list[dict[str, Any]]) -> str:
    """Fixed-width table for the terminal."""
    w = [max(len(c), *(len(_fmt(r[c])) for r in rows)) for c in SUMMARY_COLUMNS]
    lines = ["  ".join(c.ljust(n) for c, n in zip(SUMMARY_COLUMNS, w))]
    for r in rows:
        lines.append("  ".join(_fmt(r[c]).ljust(n) for c, n in zip(SUMMARY_COLUMNS, w)))
    return "\n".join(lines)


def episode_figure(s: Summary) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tr = s.episodes[0].trace
    assert tr is not None
    t = tr["time_s"]
    fig = Figure(figsize=(8, 9), constrained_layout=True)
    FigureCanvasAgg(fig)
    axs = fig.subplots(5, 1, sharex=True)
    d = 180 / math.pi
    axs[0].plot(t, tr["theta1_rad"] * d, label="pitch theta1")
    axs[0].plot(t, tr["pitch_ref_rad"] * d, "k--", label="program")
    axs[0].set_ylabel("pitch (deg)")
    axs[0].legend(loc="upper right")
    axs[1].plot(t, tr["alpha_rad"] * d)
    axs[1].set_ylabel("alpha (deg)")
    axs[2].plot(t, tr["tip_deflection_m"])
    axs[2].set_ylabel("tip deflection (m)")
    axs[3].plot(t, tr["theta2_rad"] * d)
    axs[3].set_ylabel("gimbal angle (deg)")
    axs[4].plot(t, tr["gimbal_torque_Nm"] / 1e3)
    axs[4].set_ylabel("gimbal torque (kN m)")
    axs[4].set_xlabel("time (s)")
    e = s.episodes[0]
    fig.suptitle(f"{s.controller}: seed {e.seed}, {e.reason} at {e.t_end_s:.2f} s")
    for ax in axs:
        ax.grid(True, alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def write_results(out: Path, summaries: list[Summary], meta: dict[str, Any]) -> list[Path]:
    """summary.csv, summary.md, episodes.csv, config.yaml and one episode plot per controller."""
    import yaml

    out.mkdir(parents=True, exist_ok=True)
    rows = [s.row() for s in summaries]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(SUMMARY_COLUMNS), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    files = {"summary.csv": buf.getvalue().encode()}
    buf = io.StringIO()
    ecols = [
        "controller",
        "seed",
        "success",
        "reason",
        "t_end_s",
        "pitch_rms_deg",
        "max_qalpha_Pa_rad",
        "max_bending_frac",
        "max_gimbal_deg",
        "max_gimbal_rate_degps",
        "return",
        "attitude_rms_deg",
    ]
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ecols)
    for s in summaries:
        for e in s.episodes:
            w.writerow(
                [
                    s.controller,
                    e.seed,
                    int(e.success),
                    e.reason,
                    f"{e.t_end_s:.4f}",
                    f"{e.pitch_rms_deg:.6g}",
                    f"{e.max_qalpha_Pa_rad:.6g}",
                    f"{e.max_bending_frac:.6g}",
                    f"{e.max_gimbal_deg:.6g}",
                    f"{e.max_gimbal_rate_degps:.6g}",
                    f"{e.ret:.6g}",
                    f"{e.attitude_rms_deg:.6g}",
                ]
            )
    files["episodes.csv"] = buf.getvalue().encode()
    md = [
        "# flexrocket evaluate",
        "",
        f"Command: `{meta['command']}`",
        "",
        f"{meta['episodes']} episodes per controller, seeds {meta['seed']} .. "
        f"{meta['seed'] + meta['episodes'] - 1}, dispersion `{meta['env_kwargs']['dispersion']}`, "
        f"action mode `{meta['env_kwargs']['action_mode']}`.  pitch_rms_deg: RMS of the true "
        "pitch error over each episode, mean over episodes; max_*: worst over all episodes; "
        "max_bending_frac: max |root bending moment| / limit.",
        "",
        table_md(rows),
    ]
    files["summary.md"] = "\n".join(md).encode()
    config = {
        "command": meta["command"],
        "episodes": meta["episodes"],
        "seed": meta["seed"],
        "env_kwargs": meta["env_kwargs"],
        "controllers": {s.controller: s.config for s in summaries},
    }
    files["config.yaml"] = yaml.safe_dump(config, sort_keys=False).encode()
    for s in summaries:
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in s.controller)
        files[f"episode_{safe}.png"] = episode_figure(s)
    paths = []
    # data first, the summaries last
    for name in sorted(files, key=lambda n: n.startswith("summary")):
        write_atomic(out / name, files[name])
        paths.append(out / name)
    return paths
