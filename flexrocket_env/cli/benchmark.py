"""``flexrocket benchmark``: the benchmark table, learners x tasks x training seeds.

Examples::

    flexrocket benchmark --force                       # docs/benchmark.md at the default budget
    flexrocket benchmark --budget 2000000 --run runs/bench2m --out bench2m.md \\
        --images-dir bench2m_images
    flexrocket benchmark --algorithms ppo sac --tasks v0_torque --seeds 0 --budget 20000 \\
        --eval-episodes 5 --run /tmp/b --out /tmp/b.md --no-images

Every (algorithm, task, seed) cell trains with the same env-step budget (``flexrocket train``'s
pipeline, hyperparameters ``configs/sb3/benchmark/``), then its final deterministic policy and
the references (PID, PID with load relief, LQR) fly the same evaluation episodes.  The run
folder is resumable: a second call with the same settings keeps the finished cells (its
``manifest.json`` is checked; other settings are refused unless ``--force`` starts afresh).
See :mod:`flexrocket_env.experiments.benchmark`.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path

from flexrocket_env.experiments.benchmark import (
    ALGORITHMS,
    DEFAULT_BUDGET,
    EVAL_SEED,
    TASKS,
    BenchmarkSpec,
    run_benchmark,
    write_outputs,
)

from .args import Parser, UsageError, check_output_dir, check_output_file, command, integer

__all__ = ["MAX_BUDGET", "MAX_EPISODES", "build_parser", "main"]

#: the largest ``--budget`` (env steps per training run) and ``--eval-episodes``
MAX_BUDGET = 10**9
MAX_EPISODES = 10_000


def _names(table: dict, flag: str):  # type: ignore[no-untyped-def]
    def convert(text: str) -> str:
        if text not in table:
            import argparse

            raise argparse.ArgumentTypeError(f"must be one of {list(table)}, got {text!r}")
        return text

    convert.__name__ = flag
    return convert


def build_parser() -> Parser:
    """The argument parser of ``flexrocket benchmark``."""
    ap = Parser(prog="flexrocket benchmark", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--algorithms",
        nargs="+",
        type=_names(ALGORITHMS, "algorithm"),
        default=list(ALGORITHMS),
        help=f"learners: {', '.join(ALGORITHMS)}",
    )
    ap.add_argument(
        "--tasks",
        nargs="+",
        type=_names(TASKS, "task"),
        default=list(TASKS),
        help=f"tasks: {', '.join(TASKS)}",
    )
    ap.add_argument(
        "--seeds",
        nargs="+",
        type=integer(0, 999_999),
        default=[0, 1, 2],
        help="training seeds",
    )
    ap.add_argument(
        "--budget",
        type=integer(100, MAX_BUDGET),
        default=DEFAULT_BUDGET,
        help="env steps per training run (every algorithm and task)",
    )
    ap.add_argument(
        "--eval-episodes",
        type=integer(1, MAX_EPISODES),
        default=BenchmarkSpec.eval_episodes,
        help="evaluation episodes of every policy and reference",
    )
    ap.add_argument(
        "--eval-seed",
        type=integer(3_000_000, 2**31 - 1 - MAX_EPISODES),
        default=EVAL_SEED,
        help="seed of the first evaluation episode (training uses seeds below 3,000,000)",
    )
    ap.add_argument(
        "--curve-points",
        type=integer(1, 100),
        default=BenchmarkSpec.curve_points,
        help="periodic evaluations per training run (the learning curves)",
    )
    ap.add_argument(
        "--curve-episodes",
        type=integer(1, 64),
        default=BenchmarkSpec.curve_episodes,
        help="episodes per periodic evaluation",
    )
    ap.add_argument("--run", default="runs/benchmark", help="run folder (resumable)")
    ap.add_argument("--out", default="docs/benchmark.md", help="the markdown table")
    ap.add_argument(
        "--images-dir",
        default="docs/benchmark",
        help="learning-curve PNGs, one per task",
    )
    ap.add_argument("--no-images", action="store_true", help="no learning-curve PNGs")
    ap.add_argument(
        "--table-only",
        action="store_true",
        help="train nothing: write the table and figures from the finished cells of --run "
        "(a grid stopped part way; the cells not run are shown so)",
    )
    ap.add_argument(
        "--force",
        action="store_true",
        help="replace the markdown and PNGs; a run folder made with other settings is "
        "started afresh",
    )
    return ap


@command("benchmark")
def main(argv: list[str]) -> int:
    """Entry point of ``flexrocket benchmark``."""
    a = build_parser().parse_args(argv)
    if len(set(a.seeds)) != len(a.seeds):
        raise UsageError(f"--seeds: must be distinct, got {a.seeds}")
    for flag, v in (("--algorithms", a.algorithms), ("--tasks", a.tasks)):
        if len(set(v)) != len(v):
            raise UsageError(f"{flag}: each name once, got {v}")
    out = check_output_file("--out", a.out, a.force)
    if out.suffix != ".md":
        raise UsageError(f"--out {out}: must be a .md file")
    images = None
    if not a.no_images:
        images = check_output_dir("--images-dir", a.images_dir, True)
        if not a.force:
            for t in a.tasks:
                if (images / f"benchmark_{t}.png").exists():
                    raise UsageError(
                        f"--images-dir {images}: benchmark_{t}.png exists; pass --force to "
                        f"replace it"
                    )
    run = Path(a.run)
    if run.exists() and not run.is_dir():
        raise UsageError(f"--run {run}: is not a folder; it must be a run folder or absent")
    spec = BenchmarkSpec(
        algorithms=tuple(a.algorithms),
        tasks=tuple(a.tasks),
        seeds=tuple(a.seeds),
        budget=a.budget,
        eval_episodes=a.eval_episodes,
        eval_seed=a.eval_seed,
        curve_points=a.curve_points,
        curve_episodes=a.curve_episodes,
    ).check()
    cmd = shlex.join(["flexrocket", "benchmark", *argv])
    data = run_benchmark(spec, run, command=cmd, force=a.force, table_only=a.table_only)
    for p in write_outputs(data, spec, run, out, images, cmd):
        print(os.fspath(p))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
