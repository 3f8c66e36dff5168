"""Learners side by side on one recipe: end-to-end env steps/s, wall time and the result.

Trains a throughput recipe (default ``configs/sb3/throughput/ppo.yml``, the shipped
PID-residual PPO recipe on 256 native envs x 32 steps) once per learner through
:func:`agents.training.train` (``throughput.json`` of each run: env steps, wall and CPU
seconds of the learn loop with its evaluations, load average), then flies every final
``model.zip`` and the PID on the same dispersed episodes from seeds the training never used,
and prints a Markdown table::

    nice -n 5 python -m agents.learner_benchmark --timesteps 3000000 --episodes 100 \\
        --out runs/learners --json docs/measurements/learners.json
    python -m agents.learner_benchmark --learners sbx --timesteps 200000 --episodes 5 --out /tmp/b

``--json`` writes the measurement (machine, date, command, recipe, one entry per learner and
the PID's evaluation) that README's learner table is rendered from
(``python tests/readme_figures.py learners``).  Each run is single-threaded (torch 1 thread,
XLA 1 thread, numba serial); the load average at the start and end of every learn loop and
the rate per CPU-second (less sensitive to the load of a shared machine) are recorded beside
every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

if __name__ == "__main__":  # run as a script: one thread each (set before numba starts any);
    # never on import, where numba may already run threads (it refuses a changed count)
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flexrocket_env import ENV_ID_RESIDUAL  # noqa: E402
from flexrocket_env.atomic import write_atomic  # noqa: E402
from flexrocket_env.config import builtin_config_dir  # noqa: E402
from flexrocket_env.machine import cpu_name  # noqa: E402

from . import training  # noqa: E402
from .evaluation import evaluate  # noqa: E402
from .sbx_learner import single_thread  # noqa: E402

__all__ = ["EVAL_SEED", "LEARNERS", "RECIPE", "main", "markdown", "training_eval"]

#: evaluation episodes start here (training seeds: 0.., its evaluations: 1_000_000..)
EVAL_SEED = 5_000_000
#: the learners compared
LEARNERS = ("sb3", "sbx")
#: the default recipe, relative to the package's configs/sb3
RECIPE = "throughput/ppo.yml"
#: the recipe keys that the table states
_RECIPE_KEYS = ("n_envs", "n_steps", "batch_size", "n_epochs", "learning_rate", "n_timesteps")
_ROW_KEYS = ("success_rate", "pitch_rms_deg", "mean_bending_frac", "mean_qalpha_Pa_rad")
_ROW_KEYS += ("mean_return", "episodes")


def training_eval(run: Path) -> dict[str, Any]:
    """The run's last and best training evaluation (``eval/evaluations.npz``)."""
    d = np.load(run / "eval" / "evaluations.npz")
    means = d["results"].mean(axis=1)
    succ = d["successes"].mean(axis=1) if "successes" in d else np.full(len(means), np.nan)
    best = int(np.argmax(means))
    return {
        "episodes": int(d["results"].shape[1]),
        "last": {"steps": int(d["timesteps"][-1]), "return": float(means[-1])}
        | {"success_rate": float(succ[-1])},
        "best": {"steps": int(d["timesteps"][best]), "return": float(means[best])}
        | {"success_rate": float(succ[best])},
    }


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("stable_baselines3", "torch", "sbx-rl", "jax"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            pass
    return out


def _machine() -> dict[str, Any]:
    return {"cpu": cpu_name() or platform.machine(), "cores": os.cpu_count()}


_NAMES = {"sbx": "SBX PPO (JAX, 1 thread)", "sb3": "SB3 PPO (torch, 1 thread)"}


def markdown(data: Mapping[str, Any]) -> str:
    """The Markdown table of a measurement (one row per learner, the PID as reference)."""
    ev = data["evaluation"]
    head = (
        "| learner | env steps/s (per CPU-s) | learn loop | whole run | load (1 min) | "
        f"{ev['episodes']} unseen dispersed episodes: success, pitch RMS, "
        "mean peak root moment / limit |"
    )
    lines = [head, "|---|---|---|---|---|---|"]
    for r in data["learners"]:
        tp, e = r["throughput"], r["evaluation"]
        load = f"{tp['load_average_1min_start']:.1f}-{tp['load_average_1min']:.1f}"
        lines.append(
            f"| {_NAMES.get(r['learner'], r['learner'])} | {tp['env_steps_per_s']:,.0f} "
            f"({tp['env_steps_per_cpu_s']:,.0f}) | {tp['env_steps']:,} steps in "
            f"{tp['wall_s']:.0f} s | {r['train_call_s']:.0f} s | {load} | "
            f"{e['success_rate'] * e['episodes']:.0f} / {e['episodes']}, "
            f"{e['pitch_rms_deg']:.3f} deg, {e['mean_bending_frac']:.3f} |"
        )
    p = ev["pid"]
    lines.append(
        f"| PID (reference) | | | | | {p['success_rate'] * p['episodes']:.0f} / "
        f"{p['episodes']}, {p['pitch_rms_deg']:.3f} deg, {p['mean_bending_frac']:.3f} |"
    )
    return "\n".join(lines) + "\n"


def _row(s: Any) -> dict[str, Any]:
    r = s.row()
    return {k: r[k] for k in _ROW_KEYS}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m agents.learner_benchmark``: train, fly the models, print the table."""
    ap = argparse.ArgumentParser(
        prog="python -m agents.learner_benchmark", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--learners", nargs="+", default=list(LEARNERS), choices=list(LEARNERS))
    ap.add_argument("--config", default=None, help=f"recipe file (default configs/sb3/{RECIPE})")
    ap.add_argument("--timesteps", type=int, default=None, help="default: the recipe's")
    ap.add_argument("--episodes", type=int, default=100, help="evaluation episodes per model")
    ap.add_argument("--seed", type=int, default=0, help="training seed")
    ap.add_argument("--out", required=True, help="folder of the runs (must not exist)")
    ap.add_argument("--json", default=None, help="write the measurement here (JSON)")
    ap.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    a = ap.parse_args(argv)
    out = Path(a.out)
    err = None
    if out.exists():
        err = f"--out {out} exists"
    elif a.json and Path(a.json).exists() and not a.force:
        err = f"--json {a.json} exists (pass --force to overwrite it)"
    elif a.timesteps is not None and a.timesteps < 1:
        err = f"--timesteps: must be a whole number >= 1, got {a.timesteps}"
    elif a.episodes < 1:
        err = f"--episodes: must be a whole number >= 1, got {a.episodes}"
    elif a.seed < 0:
        err = f"--seed: must be a whole number >= 0, got {a.seed}"
    recipe = Path(a.config) if a.config else builtin_config_dir("sb3") / RECIPE
    if err is None and not recipe.is_file():
        err = f"--config {recipe}: no such file"
    if err is not None:
        print(f"learner_benchmark: error: {err}", file=sys.stderr)
        return 2
    single_thread()
    command = shlex.join(["python", "-m", "agents.learner_benchmark", *(argv or sys.argv[1:])])
    env_kwargs = {"action_mode": "torque", "dispersion": "dispersed"}
    cfgs = {}
    for learner in a.learners:  # every config validated before the first run starts
        try:
            cfgs[learner] = training.resolve_config(
                "ppo",
                env_id=ENV_ID_RESIDUAL,
                config=str(recipe),
                hyperparams={"learner": learner},
                timesteps=a.timesteps,
                seed=a.seed,
                command=f"{command} (learner {learner})",
            )
        except training.ConfigError as e:
            print(f"learner_benchmark: error: {e}", file=sys.stderr)
            return 2
    rows = []
    for learner, cfg in cfgs.items():
        run = out / learner
        t0 = time.perf_counter()
        training.train(cfg, run, progress_bar=False)
        call = time.perf_counter() - t0
        tp = json.loads((run / "throughput.json").read_text())
        rows.append(
            {
                "learner": learner,
                "run": str(run),
                "throughput": tp,
                "train_call_s": call,
                "training_eval": training_eval(run),
            }
        )
    names = ["pid"] + [str(Path(r["run"]) / "model.zip") for r in rows]
    res = evaluate(names, a.episodes, EVAL_SEED, env_kwargs, progress=False)
    for r, s in zip(rows, res[1:]):
        r["evaluation"] = _row(s)
    hp = next(iter(cfgs.values())).hyperparams
    data = {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "command": command,
        "machine": _machine(),
        "versions": _versions(),
        "recipe": {"file": str(a.config or f"configs/sb3/{RECIPE}")}
        | {k: hp.get(k) for k in _RECIPE_KEYS},
        "evaluation": {
            "episodes": a.episodes,
            "seed": EVAL_SEED,
            "env_kwargs": env_kwargs,
            "pid": _row(res[0]),
        },
        "learners": rows,
    }
    table = markdown(data)
    write_atomic(out / "learners.md", table)
    write_atomic(out / "learners.json", json.dumps(data, indent=1) + "\n")
    if a.json:
        write_atomic(Path(a.json), json.dumps(data, indent=1) + "\n")
    print(table)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
