"""``flexrocket evaluate``: fly controllers on the same seeded episodes and compare them.

Episode k uses ``seed = S + k`` for every controller, so all controllers meet the same winds,
gusts, dispersions and sensor noise (the draws do not depend on the observation mode).

Controllers (:mod:`agents.controllers.registry`): ``pid`` (sensors), ``lqr``
(``observation_mode="full_state"``), ``zero`` or any Stable-Baselines3 model: a ``.zip``
(``flexrocket train``'s, plain SB3's, the shipped one), a ``flexrocket train`` run directory
or an rl-zoo3 run folder (loaded with ``agents.controllers.sb3.SB3Controller.load``, which
runs no code from the files; ``--algo`` when the file cannot tell the algorithm; a
``vecnormalize.pkl``, a pickle, only with ``--trust-pickle``).

Examples
--------
::

    flexrocket evaluate --controller pid lqr zero --episodes 20 --dispersion dispersed
    flexrocket evaluate --controller pid --action-mode angle --episodes 100 --out results/eval
    flexrocket evaluate --env flexrocket/FlexRocket3D-v0 --controller pid zero \
        --episodes 100 --dispersion dispersed

The episodes fly ``--batch`` at a time (default min(episodes, 64)) in the env's native vector
env, one controller row per rocket; episode k is the same flight for any batch size.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

try:
    import numba
except ImportError:  # pragma: no cover - numba is the fast extra
    numba = None

from agents.controllers.registry import REGISTRY
from agents.evaluation import (
    DEFAULT_BATCH,
    ENV_IDS,
    MAX_BATCH,
    batch_size,
    evaluate,
    table_text,
    write_results,
)

from .args import Parser, check_output_dir, command, integer, one_line
from .common import add_env_config_args

__all__ = ["MAX_EPISODES", "MAX_SEED", "build_parser", "controller_name", "main"]

#: the most numba threads ``--threads`` may ask for (numba's own limit, this machine's cores)
MAX_THREADS = numba.config.NUMBA_NUM_THREADS if numba is not None else 1
#: the most episodes per controller, and the largest seed (episode k uses seed S + k)
MAX_EPISODES = 1_000_000
MAX_SEED = 2**63 - 1 - MAX_EPISODES


def controller_name(text: str) -> str:
    """A ``type=`` converter: a registered controller name or an existing SB3 model path."""
    if text in REGISTRY or Path(text).exists():
        return text
    raise argparse.ArgumentTypeError(
        f"must be {', '.join(REGISTRY)} or the path of an existing SB3 model (.zip or a "
        f"directory), got {text!r} (no such file)"
    )


def build_parser() -> Parser:
    """The argument parser of ``flexrocket evaluate``."""
    ap = Parser(
        prog="flexrocket evaluate",
        description="Fly controllers on the same seeded episodes and compare them.",
    )
    ap.add_argument(
        "--controller",
        action="extend",
        nargs="+",
        type=controller_name,
        required=True,
        help="pid, lqr, zero, pid_lr or the path of an SB3 model (.zip or directory); repeatable",
    )
    ap.add_argument(
        "--env",
        default=ENV_IDS[0],
        choices=ENV_IDS,
        help="the env (FlexRocket3D-v0: pid or lqr on both axes, zero or an SB3 model)",
    )
    ap.add_argument(
        "--episodes", type=integer(1, MAX_EPISODES), default=10, help="episodes per controller"
    )
    ap.add_argument(
        "--seed", type=integer(0, MAX_SEED), default=0, help="episode k uses seed S + k"
    )
    ap.add_argument(
        "--batch",
        type=integer(1, MAX_BATCH),
        default=None,
        help=f"episodes flown together in one native vector env (default min(episodes, "
        f"{DEFAULT_BATCH})); the results do not depend on it",
    )
    ap.add_argument(
        "--threads",
        type=integer(1, MAX_THREADS),
        default=1,
        help="numba threads of the step kernel for batches of 64 or more (1: best on a loaded "
        "machine); the results do not depend on it",
    )
    ap.add_argument(
        "--dispersion",
        default="nominal",
        choices=("off", "nominal", "dispersed", "severe"),
        help="dispersion level (severe: FlexRocket-v1 only)",
    )
    ap.add_argument(
        "--action-mode", default="torque", choices=("torque", "angle"), help="env action mode"
    )
    add_env_config_args(ap)
    ap.add_argument("--out", default=None, help="write summary.csv, summary.md, ... here")
    ap.add_argument("--force", action="store_true", help="replace files in a non-empty --out")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument(
        "--algo",
        default=None,
        help="algorithm of SB3 model paths (a2c, ddpg, ppo, sac, td3) when neither the file "
        "nor its config tells it",
    )
    ap.add_argument(
        "--trust-pickle",
        action="store_true",
        help="allow loading a vecnormalize.pkl beside an SB3 model (a pickle can run code: "
        "only for files you trust; .npz statistics need no trust)",
    )
    return ap


@command("evaluate")
def main(args: list[str]) -> int:
    """Entry point; returns 0, or 2 on a bad argument."""
    a = build_parser().parse_args(args)
    out = None if a.out is None else check_output_dir("--out", a.out, a.force)
    env_kwargs: dict[str, Any] = {"dispersion": a.dispersion, "action_mode": a.action_mode}
    if a.vehicle:
        env_kwargs["vehicle"] = a.vehicle
    names = list(dict.fromkeys(a.controller))
    try:
        summaries = evaluate(
            names,
            a.episodes,
            a.seed,
            env_kwargs,
            {"pid": a.pid_config, "lqr": a.lqr_config},
            progress=not a.quiet,
            env_id=a.env,
            sb3={"algo": a.algo, "trust_pickle": a.trust_pickle},
            batch=batch_size(a.episodes, a.batch),
            threads=a.threads,
        )
    except (ValueError, FileNotFoundError) as e:  # a model folder without a model
        print(f"flexrocket evaluate: error: {one_line(e)}", file=sys.stderr)
        return 2
    rows = [s.row() for s in summaries]
    print(table_text(rows))
    if out is not None:
        meta = {
            "command": shlex.join(["flexrocket", "evaluate", *args]),
            "episodes": a.episodes,
            "seed": a.seed,
            "env_id": a.env,
            "env_kwargs": env_kwargs,
        }
        paths = write_results(out, summaries, meta)
        print(f"wrote {len(paths)} files to {a.out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
