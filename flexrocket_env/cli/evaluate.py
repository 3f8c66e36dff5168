"""``flexrocket evaluate``: fly controllers on the same seeded episodes and compare them.

Episode k uses ``seed = S + k`` for every controller, so all controllers meet the same winds,
gusts, dispersions and sensor noise (the draws do not depend on the observation mode).

Controllers (:mod:`agents.controllers.registry`): ``pid`` (sensors), ``lqr``
(``observation_mode="full_state"``), ``zero`` or the path of a Stable-Baselines3 model
(``.zip`` or a directory; loaded with ``agents.controllers.sb3.SB3Controller.load``).

Examples
--------
::

    flexrocket evaluate --controller pid lqr zero --episodes 20 --dispersion dispersed
    flexrocket evaluate --controller pid --action-mode angle --episodes 100 --out results/eval
    flexrocket evaluate --env flexrocket/FlexRocket3D-v0 --controller pid zero \
        --episodes 100 --dispersion dispersed
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents.evaluation import ENV_IDS, evaluate, table_text, write_results
from flexrocket_env.dynamics.params import ConfigError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``flexrocket evaluate``."""
    ap = argparse.ArgumentParser(
        prog="flexrocket evaluate",
        description="Fly controllers on the same seeded episodes and compare them.",
    )
    ap.add_argument(
        "--controller",
        action="extend",
        nargs="+",
        required=True,
        help="pid, lqr, zero, pid_lr or the path of an SB3 model (.zip or directory); repeatable",
    )
    ap.add_argument(
        "--env",
        default=ENV_IDS[0],
        choices=ENV_IDS,
        help="the env (FlexRocket3D-v0: pid on both axes, zero or an SB3 model)",
    )
    ap.add_argument("--episodes", type=int, default=10, help="episodes per controller")
    ap.add_argument("--seed", type=int, default=0, help="episode k uses seed S + k")
    ap.add_argument(
        "--dispersion",
        default="nominal",
        choices=("off", "nominal", "dispersed", "severe"),
        help="dispersion level (severe: FlexRocket-v1 only)",
    )
    ap.add_argument("--action-mode", default="torque", choices=("torque", "angle"))
    ap.add_argument("--vehicle", default=None, help="env vehicle (default: the env's)")
    ap.add_argument("--pid-config", default="pid", help="built-in name or YAML path")
    ap.add_argument("--lqr-config", default="lqr", help="built-in name or YAML path")
    ap.add_argument("--out", default=None, help="write summary.csv, summary.md, ... here")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns 0, or 2 on a bad argument."""
    args = list(sys.argv[1:] if argv is None else argv)
    a = build_parser().parse_args(args)
    if a.episodes < 1:
        print("flexrocket evaluate: error: --episodes: must be >= 1", file=sys.stderr)
        return 2
    if a.seed < 0:
        print(f"flexrocket evaluate: error: --seed: must be >= 0, got {a.seed}", file=sys.stderr)
        return 2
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
        )
    except (ConfigError, ValueError) as e:
        print(f"flexrocket evaluate: error: {e}", file=sys.stderr)
        return 2
    rows = [s.row() for s in summaries]
    print(table_text(rows))
    if a.out:
        meta = {
            "command": shlex.join(["flexrocket", "evaluate", *args]),
            "episodes": a.episodes,
            "seed": a.seed,
            "env_id": a.env,
            "env_kwargs": env_kwargs,
        }
        paths = write_results(Path(a.out), summaries, meta)
        print(f"wrote {len(paths)} files to {a.out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
