"""The benchmark table (``docs/benchmark.md``): learners x tasks x training seeds, one command.

``flexrocket benchmark`` trains every (algorithm, task, seed) cell with the same env-step budget
through :func:`agents.training.train` (the learners of ``flexrocket train``: SB3, SBX,
sb3-contrib's RecurrentPPO; the native vector env; the PID residual wrapper), then flies the
final (not the best) deterministic policy of each cell and the reference controllers on the
same evaluation episodes (seeds :data:`EVAL_SEED` + k, which no training uses: training envs
are seeded from the training seed, their periodic evaluations from seed + 1,000,000), through
the one evaluation loop (:func:`agents.evaluation.episode_results`).

The run folder holds one sub-folder per cell (``TASK/ALGO/seed_S``: the training run, whose
``config.yaml`` is the resolved config, and ``cell.json``, the cell's result, written last and
atomically) and ``manifest.json`` (budget, evaluation episodes and seed, the hyperparameters
of every algorithm): a second call with the same settings keeps the finished cells and runs
the rest (a cell without ``cell.json`` is started again), one with other settings is refused
unless ``--force`` starts afresh.  A training that raises is a failed cell (kept, shown in the
table with its error), never dropped.  The hyperparameters are ``configs/sb3/benchmark/``.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
import sys
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents import training
from agents.controllers.residual_env import load_obs_stats, normalize_obs
from agents.evaluation import Summary, episode_results, evaluate
from flexrocket_env import ENV_ID, ENV_ID_3D, ENV_ID_V1
from flexrocket_env.atomic import write_atomic
from flexrocket_env.config import ConfigError, builtin_config_dir
from flexrocket_env.machine import cpu_name

__all__ = [
    "ALGORITHMS",
    "DEFAULT_BUDGET",
    "EVAL_SEED",
    "MANIFEST",
    "REFERENCES",
    "TASKS",
    "Algorithm",
    "BenchmarkSpec",
    "Task",
    "markdown",
    "run_benchmark",
]

#: evaluation episodes start at this seed (training: seed..., its evaluations: seed + 1e6...)
EVAL_SEED = 5_000_000
#: env steps per training run of the committed table
DEFAULT_BUDGET = 100_000
#: the run folder's settings file
MANIFEST = "manifest.json"
_CELL = "cell.json"


@dataclass(frozen=True)
class Task:
    """A benchmark task: an env id and its keyword arguments."""

    name: str
    env_id: str
    env_kwargs: dict[str, Any]
    label: str


@dataclass(frozen=True)
class Algorithm:
    """A benchmark learner: the ``flexrocket train`` algorithm and its config file."""

    name: str
    algo: str
    label: str
    #: task names it cannot train on -> why
    not_on: dict[str, str] = field(default_factory=dict)

    @property
    def config(self) -> Path:
        return Path(str(builtin_config_dir("sb3") / "benchmark" / f"{self.name}.yml"))


TASKS: dict[str, Task] = {
    t.name: t
    for t in (
        Task(
            "v0_torque",
            ENV_ID,
            {"action_mode": "torque", "dispersion": "dispersed"},
            "FlexRocket-v0, torque, dispersed",
        ),
        Task(
            "v0_angle",
            ENV_ID,
            {"action_mode": "angle", "dispersion": "dispersed"},
            "FlexRocket-v0, angle, dispersed",
        ),
        Task(
            "v1_severe",
            ENV_ID_V1,
            {"action_mode": "torque", "dispersion": "severe"},
            "FlexRocket-v1, torque, severe wind",
        ),
        Task(
            "3d",
            ENV_ID_3D,
            {"action_mode": "torque", "dispersion": "dispersed"},
            "FlexRocket3D-v0, torque, dispersed",
        ),
    )
}

_NO_3D_RESIDUAL = "the PID residual (agents.controllers.residual) wraps the planar PID only"
ALGORITHMS: dict[str, Algorithm] = {
    a.name: a
    for a in (
        Algorithm("ppo", "ppo", "PPO (SBX)"),
        Algorithm("sac", "sac", "SAC (SB3)"),
        Algorithm("td3", "td3", "TD3 (SB3)"),
        Algorithm("recurrent_ppo", "recurrentppo", "recurrent PPO (sb3-contrib)"),
        Algorithm("residual_ppo", "ppo", "PPO residual on PID (SBX)", {"3d": _NO_3D_RESIDUAL}),
    )
}

#: reference controllers (registry names) -> label; evaluated once per task
REFERENCES = {"pid": "PID", "pid_lr": "PID with load relief", "lqr": "LQR"}
_REF_NOT_ON = {("pid_lr", "3d"): "the load-relief PID is planar"}


@dataclass(frozen=True)
class BenchmarkSpec:
    """The settings of one benchmark (validated by :meth:`check`)."""

    algorithms: tuple[str, ...] = tuple(ALGORITHMS)
    tasks: tuple[str, ...] = tuple(TASKS)
    seeds: tuple[int, ...] = (0, 1, 2)
    budget: int = DEFAULT_BUDGET
    eval_episodes: int = 20
    eval_seed: int = EVAL_SEED
    curve_points: int = 4
    curve_episodes: int = 5

    def check(self) -> BenchmarkSpec:
        for what, names, table in (
            ("--algorithms", self.algorithms, ALGORITHMS),
            ("--tasks", self.tasks, TASKS),
        ):
            bad = [n for n in names if n not in table]
            if bad or not names:
                raise ConfigError(f"{what}: must be names from {list(table)}, got {list(names)}")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ConfigError(f"--seeds: must be distinct whole numbers, got {list(self.seeds)}")
        if min(self.seeds) < 0 or max(self.seeds) >= 1_000_000:
            raise ConfigError(f"--seeds: must be in [0, 999999], got {list(self.seeds)}")
        # training: seeds below 1,000,000 plus its envs; its evaluations: + 1,000,000
        if not 3_000_000 <= self.eval_seed <= 2**31 - 1 - self.eval_episodes:
            raise ConfigError(
                f"--eval-seed: must be in [3000000, 2**31 - 1 - episodes] (training uses seeds "
                f"below 3,000,000), got {self.eval_seed}"
            )
        return self

    def settings(self) -> dict[str, Any]:
        """What makes two cells comparable (the manifest checks it on resume)."""
        return {
            "budget": self.budget,
            "eval_episodes": self.eval_episodes,
            "eval_seed": self.eval_seed,
            "curve_points": self.curve_points,
            "curve_episodes": self.curve_episodes,
            "hyperparameters": {a: _digest(ALGORITHMS[a].config) for a in ALGORITHMS},
            "tasks": {t.name: [t.env_id, t.env_kwargs] for t in TASKS.values()},
        }


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


# -- the run folder -------------------------------------------------------------------------
def check_run_folder(run: Path, spec: BenchmarkSpec, force: bool) -> None:
    """Create ``run`` with its manifest, or check an existing one (``--force``: start afresh)."""
    m = run / MANIFEST
    want = spec.settings()
    if run.exists() and not run.is_dir():
        raise ConfigError(f"--run {run}: is not a folder")
    if m.is_file():
        try:
            have = json.loads(m.read_text()).get("settings")
        except (json.JSONDecodeError, AttributeError):
            have = None
        if have != want:
            if not force:
                diff = sorted(k for k in want if (have or {}).get(k) != want[k])
                raise ConfigError(
                    f"--run {run}: its manifest was made with other settings ({', '.join(diff)} "
                    f"differ); use another --run, the same settings, or --force to start afresh"
                )
            _clear(run)
    elif run.is_dir() and any(run.iterdir()):
        if not force:
            raise ConfigError(
                f"--run {run}: not empty and has no {MANIFEST}; use another --run or --force"
            )
        _clear(run)
    run.mkdir(parents=True, exist_ok=True)
    if not m.is_file():
        doc = {"settings": want, "created": _now()}
        write_atomic(m, json.dumps(doc, indent=1) + "\n")


def _clear(run: Path) -> None:
    for p in run.iterdir():
        shutil.rmtree(p) if p.is_dir() else p.unlink()


def _now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")


def cell_dir(run: Path, task: str, algo: str, seed: int) -> Path:
    return run / task / algo / f"seed_{seed}"


def _read_json(p: Path) -> dict[str, Any] | None:
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return None


# -- one cell -------------------------------------------------------------------------------
def _metrics(s: Summary) -> dict[str, Any]:
    r = s.row()
    keys = ("episodes", "success_rate", "pitch_rms_deg", "mean_bending_frac")
    keys += ("mean_qalpha_Pa_rad", "mean_return", "failures")
    return {k: r[k] for k in keys}


class RecurrentController:
    """A trained RecurrentPPO policy for the one episode loop (N rows, LSTM state per row)."""

    observation_mode = "sensors"

    def __init__(self, run: Path, n: int) -> None:
        from sb3_contrib import RecurrentPPO

        # our own run folder (trained by this process or an earlier call of this command)
        self.model = RecurrentPPO.load(run / "model.zip", device="cpu")
        npz = run / "vecnormalize.npz"
        self.stats = load_obs_stats(npz) if npz.is_file() else None
        self.n = n
        self.state: Any = None
        self.start = np.ones(n, dtype=bool)

    def reset(self, mask: Any = None) -> None:
        self.start[np.ones(self.n, dtype=bool) if mask is None else np.asarray(mask)] = True

    def act(self, obs: Any) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float32)
        if self.stats is not None:
            o = normalize_obs(o, self.stats)
        a, self.state = self.model.predict(
            o, state=self.state, episode_start=self.start.copy(), deterministic=True
        )
        self.start[:] = False
        return np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)


def _evaluate_recurrent(run: Path, task: Task, spec: BenchmarkSpec) -> Summary:
    import gymnasium as gym

    n = min(spec.eval_episodes, 64)
    venv = gym.make_vec(
        task.env_id, num_envs=n, vectorization_mode="vector_entry_point", **task.env_kwargs
    )
    ctrl = RecurrentController(run, n)
    res = []
    try:
        for start in range(0, spec.eval_episodes, n):
            k = min(n, spec.eval_episodes - start)
            if k != n:  # the last, smaller batch
                venv.close()
                venv = gym.make_vec(
                    task.env_id,
                    num_envs=k,
                    vectorization_mode="vector_entry_point",
                    **task.env_kwargs,
                )
                ctrl = RecurrentController(run, k)
            ctrl.state = None
            res += episode_results(venv, ctrl, [spec.eval_seed + start + i for i in range(k)])
    finally:
        venv.close()
    return Summary("recurrent_ppo", res)


def run_cell(
    run: Path, task: Task, algo: Algorithm, seed: int, spec: BenchmarkSpec, command: str
) -> dict[str, Any]:
    """Train and evaluate one cell into its folder; the result (also in ``cell.json``)."""
    d = cell_dir(run, task.name, algo.name, seed)
    if d.exists():  # an interrupted cell: start it again
        shutil.rmtree(d)
    d.parent.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.perf_counter(), time.process_time()
    out: dict[str, Any] = {"task": task.name, "algorithm": algo.name, "seed": seed}
    try:
        every = max(spec.budget // max(spec.curve_points, 1), 1)
        cfg = training.resolve_config(
            algo.algo,
            env_id=task.env_id,
            config=algo.config,
            env_kwargs=task.env_kwargs,
            hyperparams={
                "eval_freq": every,
                "n_eval_episodes": spec.curve_episodes,
                "checkpoint_freq": spec.budget,
            },
            timesteps=spec.budget,
            seed=seed,
            command=command,
        )
        res = training.train(cfg, d, progress_bar=False)
        if res.interrupted:
            raise KeyboardInterrupt
        tt = _read_json(d / "throughput.json") or {}
        out["train"] = {
            "env_steps": res.num_timesteps,
            "wall_s": res.wall_s,
            "cpu_s": tt.get("cpu_s"),
            "env_steps_per_s": res.env_steps_per_s,
        }
        if algo.algo == "recurrentppo":
            s = _evaluate_recurrent(d, task, spec)
        else:
            (s,) = evaluate(
                [str(d)],
                spec.eval_episodes,
                spec.eval_seed,
                dict(task.env_kwargs),
                progress=False,
                env_id=task.env_id,
            )
        out.update(status="ok", metrics=_metrics(s))
        shutil.rmtree(d / "checkpoints", ignore_errors=True)  # replay buffers: large
    except KeyboardInterrupt:
        raise
    except Exception as e:  # noqa: BLE001 - a failed training is a result, shown in the table
        msg = " ".join(f"{type(e).__name__}: {e}".split())[:300]
        out.update(status="failed", error=msg)
        write_atomic(d / "traceback.txt", traceback.format_exc())
    out["wall_s"] = time.perf_counter() - t0
    out["cpu_s"] = time.process_time() - c0
    write_atomic(d / _CELL, json.dumps(out, indent=1) + "\n")
    return out


def run_references(run: Path, task: Task, spec: BenchmarkSpec) -> dict[str, Any]:
    """The reference controllers on the task's evaluation episodes (``TASK/references.json``)."""
    p = run / task.name / "references.json"
    old = _read_json(p)
    if old is not None:
        return old
    out: dict[str, Any] = {}
    for name in REFERENCES:
        why = _REF_NOT_ON.get((name, task.name))
        if why:
            out[name] = {"status": "n/a", "why": why}
            continue
        c0 = time.process_time()
        (s,) = evaluate(
            [name],
            spec.eval_episodes,
            spec.eval_seed,
            dict(task.env_kwargs),
            progress=False,
            env_id=task.env_id,
        )
        out[name] = {"status": "ok", "metrics": _metrics(s), "cpu_s": time.process_time() - c0}
    write_atomic(p, json.dumps(out, indent=1) + "\n")
    return out


def run_benchmark(
    spec: BenchmarkSpec,
    run: Path,
    *,
    command: str,
    force: bool = False,
    table_only: bool = False,
    log: Callable[[str], None] = lambda m: print(m, file=sys.stderr),
) -> dict[str, Any]:
    """Run the grid of ``spec`` in ``run`` (resumable), return the collected results.

    ``table_only``: train and fly nothing, collect the finished cells of an existing run
    folder made with the same settings (the others are *not run* in the table)."""
    spec.check()
    if table_only:
        if not (run / MANIFEST).is_file():
            raise ConfigError(f"--table-only: --run {run} has no {MANIFEST} (no grid run there)")
        check_run_folder(run, spec, force=False)
        return collect(run, spec)
    check_run_folder(run, spec, force)
    # seed by seed: a grid stopped part way has every (task, algorithm) at the first seeds
    cells = [
        (TASKS[t], ALGORITHMS[a], s)
        for s in spec.seeds
        for t in spec.tasks
        for a in spec.algorithms
    ]
    for t in spec.tasks:
        log(f"references on {t}: {', '.join(REFERENCES)}")
        run_references(run, TASKS[t], spec)
    for i, (task, algo, seed) in enumerate(cells, 1):
        tag = f"[{i}/{len(cells)}] {task.name} {algo.name} seed {seed}"
        if task.name in algo.not_on:
            log(f"{tag}: n/a ({algo.not_on[task.name]})")
            continue
        if (cell_dir(run, task.name, algo.name, seed) / _CELL).is_file():
            log(f"{tag}: done earlier (kept)")
            continue
        log(f"{tag}: training {spec.budget} env steps ...")
        r = run_cell(run, task, algo, seed, spec, command)
        if r["status"] == "ok":
            m = r["metrics"]
            log(
                f"{tag}: {r['cpu_s']:.0f} CPU-s, success {m['success_rate']:.2f}, pitch RMS "
                f"{m['pitch_rms_deg']:.2f} deg, return {m['mean_return']:.0f}"
            )
        else:
            log(f"{tag}: FAILED after {r['cpu_s']:.0f} CPU-s: {r['error']}")
    return collect(run, spec)


def collect(run: Path, spec: BenchmarkSpec) -> dict[str, Any]:
    """Everything the table needs, read from the run folder."""
    cells: dict[str, Any] = {}
    for t in spec.tasks:
        for a in spec.algorithms:
            for s in spec.seeds:
                c = _read_json(cell_dir(run, t, a, s) / _CELL)
                cells[f"{t}/{a}/{s}"] = c
    refs = {t: _read_json(run / t / "references.json") or {} for t in spec.tasks}
    return {"cells": cells, "references": refs}


# -- learning curves ------------------------------------------------------------------------
def curves(run: Path, spec: BenchmarkSpec, task: str, algo: str) -> list[tuple[Any, Any, Any]]:
    """(timesteps, mean return, success rate) of every finished seed's periodic evaluations."""
    out = []
    for s in spec.seeds:
        c = _read_json(cell_dir(run, task, algo, s) / _CELL)
        f = cell_dir(run, task, algo, s) / "eval" / "evaluations.npz"
        if c and c.get("status") == "ok" and f.is_file():
            d = np.load(f)
            succ = d["successes"].mean(axis=1) if "successes" in d else None
            out.append((d["timesteps"], d["results"].mean(axis=1), succ))
    return out


def curve_figure(run: Path, spec: BenchmarkSpec, task: str, refs: Mapping[str, Any]) -> bytes:
    """PNG: eval return and success rate against env steps, mean over seeds and min-max."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6))
    FigureCanvasAgg(fig)
    ax, ax2 = fig.subplots(1, 2)
    for i, a in enumerate(spec.algorithms):
        cs = curves(run, spec, task, a)
        if not cs:
            continue
        n = min(len(c[0]) for c in cs)
        t = cs[0][0][:n]
        for k, axis in ((1, ax), (2, ax2)):
            if any(c[k] is None for c in cs):
                continue
            y = np.array([c[k][:n] for c in cs])
            axis.plot(t, y.mean(axis=0), f"C{i}-o", ms=3, label=f"{a} ({len(cs)} seeds)")
            axis.fill_between(t, y.min(axis=0), y.max(axis=0), color=f"C{i}", alpha=0.15)
    for j, (name, r) in enumerate(refs.items()):
        if r.get("status") == "ok":
            ax.axhline(r["metrics"]["mean_return"], color=f"C{j + 6}", ls=":", lw=1, label=name)
    ax.set_xlabel("env steps")
    ax.set_ylabel("eval mean return")
    ax2.set_xlabel("env steps")
    ax2.set_ylabel("eval success rate")
    ax2.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7, loc="best")
    fig.suptitle(
        f"{TASKS[task].label}: mean over training seeds, band min-max; {spec.curve_episodes} "
        f"eval episodes per point (references: the final evaluation episodes)",
        fontsize=8,
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


# -- the table ------------------------------------------------------------------------------
COLUMNS = (
    "algorithm",
    "seeds ok / failed / not run",
    "success",
    "pitch RMS (deg)",
    "peak bending (frac. of limit)",
    "peak q-alpha (kPa rad)",
    "return",
    "CPU s per seed",
)
_METRICS = (
    ("success_rate", 1.0, "{:.2f}"),
    ("pitch_rms_deg", 1.0, "{:.2f}"),
    ("mean_bending_frac", 1.0, "{:.3f}"),
    ("mean_qalpha_Pa_rad", 1e-3, "{:.1f}"),
    ("mean_return", 1.0, "{:.0f}"),
)


def _stat(values: Sequence[float], fmt: str) -> str:
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return fmt.format(v[0])
    return f"{fmt.format(v.mean())} ± {fmt.format(v.std())}"


def table_rows(data: Mapping[str, Any], spec: BenchmarkSpec, task: str) -> list[list[str]]:
    """One row per algorithm (mean ± std over seeds), then the references."""
    rows = []
    for a in spec.algorithms:
        alg = ALGORITHMS[a]
        if task in alg.not_on:
            rows.append([alg.label, "n/a", *["n/a"] * 5, f"n/a: {alg.not_on[task]}"])
            continue
        cs = [data["cells"].get(f"{task}/{a}/{s}") for s in spec.seeds]
        ok = [c for c in cs if c and c.get("status") == "ok"]
        failed = [c for c in cs if c and c.get("status") == "failed"]
        counts = f"{len(ok)} / {len(failed)} / {len(cs) - len(ok) - len(failed)}"
        if ok:
            vals = [_stat([c["metrics"][k] * sc for c in ok], fmt) for k, sc, fmt in _METRICS]
        else:
            vals = ["—"] * 5
        cpu = [c["cpu_s"] for c in ok + failed]
        cpu_s = f"{np.mean(cpu):.0f}" if cpu else "—"
        rows.append([alg.label, counts, *vals, cpu_s])
    for name, label in REFERENCES.items():
        r = (data["references"].get(task) or {}).get(name)
        if r is None:
            rows.append([f"*{label}* (reference)", "not run", *["—"] * 5, "—"])
        elif r.get("status") != "ok":
            rows.append([f"*{label}* (reference)", "n/a", *["n/a"] * 5, f"n/a: {r.get('why')}"])
        else:
            m = r["metrics"]
            vals = [fmt.format(m[k] * sc) for k, sc, fmt in _METRICS]
            rows.append([f"*{label}* (reference)", "—", *vals, f"{r['cpu_s']:.0f} (eval)"])
    return rows


def failures(data: Mapping[str, Any], spec: BenchmarkSpec, task: str) -> list[str]:
    out = []
    for a in spec.algorithms:
        for s in spec.seeds:
            c = data["cells"].get(f"{task}/{a}/{s}")
            if c and c.get("status") == "failed":
                out.append(f"- {a} seed {s}: {c.get('error')}")
    return out


def _mean_success(data: Mapping[str, Any], spec: BenchmarkSpec, task: str, algo: str) -> Any:
    ok = [data["cells"].get(f"{task}/{algo}/{s}") for s in spec.seeds]
    vals = [c["metrics"]["success_rate"] for c in ok if c and c.get("status") == "ok"]
    return float(np.mean(vals)) if vals else None


def reading(data: Mapping[str, Any], spec: BenchmarkSpec, command: str) -> list[str]:
    """The paragraph under the header: what the figures say at this budget, from the data."""
    cells = [
        (t, a, s)
        for s in spec.seeds
        for t in spec.tasks
        for a in spec.algorithms
        if t not in ALGORITHMS[a].not_on
    ]
    got = [data["cells"].get(f"{t}/{a}/{s}") for t, a, s in cells]
    done = [c for c in got if c]
    failed = [c for c in done if c.get("status") == "failed"]
    cpu = sum(float(c.get("cpu_s", 0.0)) for c in done)
    out = [
        f"**Reading it.** {len(done)} of {len(cells)} training cells ran "
        f"({len(failed)} failed), {cpu / 60:.0f} CPU-minutes in all."
    ]
    if len(done) < len(cells):
        out.append(
            f"{len(cells) - len(done)} cells were not run when this file was written (shown "
            "as *not run*); the grid command (without `--table-only`) finishes them, keeping "
            "the finished cells."
        )
    alone = [a for a in spec.algorithms if a != "residual_ppo"]
    best = {
        a: max(
            (m for t in spec.tasks if (m := _mean_success(data, spec, t, a)) is not None),
            default=None,
        )
        for a in alone
    }
    learned = {a: b for a, b in best.items() if b}
    if best and not learned:
        out.append(
            f"At {spec.budget:,} env steps per run (about {spec.budget / 3500:.0f} burns of "
            "experience) none of the stand-alone learners "
            f"({', '.join(ALGORITHMS[a].label for a in alone)}) brings a rocket to burnout in "
            "any evaluation episode of any task: they are far from the classical references "
            "at this budget, which is what the table shows, not a ranking of the algorithms."
        )
    elif learned:
        out.append(
            "Best mean success of a stand-alone learner over the tasks: "
            + ", ".join(f"{ALGORITHMS[a].label} {b:.2f}" for a, b in learned.items())
            + "."
        )
    if "residual_ppo" in spec.algorithms:
        out.append(
            "The PID residual starts as the PID (zero residual, small initial action noise), "
            "so its row stays close to the PID's at a small budget."
        )
    out.append(
        "The same command with `--budget N` (and its own `--run`, `--out`, `--images-dir`) "
        "reproduces a larger study on the same evaluation episodes."
    )
    return [" ".join(out), ""]


def markdown(
    data: Mapping[str, Any],
    spec: BenchmarkSpec,
    command: str,
    images: Mapping[str, str],
    machine: str = "",
) -> str:
    """The benchmark document."""
    L = [
        "# Benchmark: learned autopilots against the classical references",
        "",
        f"<!-- generated by: {command} -->",
        "",
        f"Generated by `{command}` ({_now()}{', ' + machine if machine else ''}); "
        "do not edit by hand.",
        "",
        f"- **Budget**: {spec.budget:,} env steps per training run, the same for every "
        f"algorithm and task; training seeds {', '.join(map(str, spec.seeds))}.",
        f"- **Evaluation**: the final policy of each run (not the best checkpoint), "
        f"deterministic, on {spec.eval_episodes} episodes with seeds {spec.eval_seed} .. "
        f"{spec.eval_seed + spec.eval_episodes - 1} (no training run uses them); the "
        "references fly the same episodes.",
        "- **Entries**: mean ± std over the training seeds that finished (a failed training "
        "counts in the second column and is listed below its table, never dropped). Success: "
        "fraction of episodes that reach burnout; pitch RMS: per-episode RMS pitch error, "
        "mean over episodes; peak bending: each episode's peak bending load as a fraction of "
        "the env's limit, mean over episodes; peak q-alpha likewise; return: the env's "
        "reward, mean over episodes. CPU s: training and evaluation of one seed "
        "(process CPU time, one thread).",
        "- **Hyperparameters**: `configs/sb3/benchmark/*.yml`, one per algorithm (cheap "
        "settings for a small budget, not tuned per task); learning curves: the periodic "
        f"evaluations of the training runs ({spec.curve_episodes} episodes from seed "
        "training seed + 1,000,000).",
        "",
        *reading(data, spec, command),
    ]
    for t in spec.tasks:
        task = TASKS[t]
        L += [f"## {task.label}", "", f"`{task.env_id}`, `{json.dumps(task.env_kwargs)}`", ""]
        L += ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
        L += ["| " + " | ".join(r) + " |" for r in table_rows(data, spec, t)]
        f = failures(data, spec, t)
        if f:
            L += ["", "Failed trainings:", "", *f]
        if t in images:
            L += ["", f"![learning curves, {task.label}]({images[t]})"]
        L.append("")
    return "\n".join(L)


def parse_markdown(text: str) -> dict[str, list[dict[str, str]]]:
    """The tables of a benchmark document: section title -> rows by column name."""
    out: dict[str, list[dict[str, str]]] = {}
    title = None
    for line in text.splitlines():
        if line.startswith("## "):
            title = line[3:].strip()
        elif title and line.startswith("| ") and not line.startswith("| algorithm"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            out.setdefault(title, []).append(dict(zip(COLUMNS, cells, strict=True)))
    return out


def command_of(text: str) -> str | None:
    """The command recorded in a benchmark document's header."""
    for line in text.splitlines():
        if line.startswith("<!-- generated by: "):
            return line[len("<!-- generated by: ") : -len(" -->")]
    return None


def write_outputs(
    data: Mapping[str, Any],
    spec: BenchmarkSpec,
    run: Path,
    out: Path,
    images_dir: Path | None,
    command: str,
) -> list[Path]:
    """The markdown and (with ``images_dir``) one learning-curve PNG per task, atomically;
    the resolved settings beside the markdown's run folder (``run/benchmark.yaml``)."""
    import os

    written = []
    images: dict[str, str] = {}
    if images_dir is not None:
        for t in spec.tasks:
            png = images_dir / f"benchmark_{t}.png"
            fig = curve_figure(run, spec, t, data["references"].get(t) or {})
            written.append(write_atomic(png, fig))
            images[t] = os.path.relpath(png, out.parent)
    text = markdown(data, spec, command, images, machine=cpu_name())
    written.append(write_atomic(out, text))
    resolved = {"command": command, "settings": spec.settings(), "spec": _spec_dict(spec)}
    written.append(write_atomic(run / "benchmark.yaml", yaml.safe_dump(resolved, sort_keys=False)))
    return written


def _spec_dict(spec: BenchmarkSpec) -> dict[str, Any]:
    return {
        "algorithms": list(spec.algorithms),
        "tasks": list(spec.tasks),
        "seeds": list(spec.seeds),
        "budget": spec.budget,
        "eval_episodes": spec.eval_episodes,
        "eval_seed": spec.eval_seed,
    }
