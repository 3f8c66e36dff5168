"""``flexrocket design``: the autopilot design study over the burn (linear models, margins).

A thin wrapper around :func:`flexrocket_env.experiments.design.design_study`; see there for
the files it writes into ``--out``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flexrocket_env import ENV_ID, ENV_ID_3D
from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.experiments.design import design_study, design_study_3d

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``flexrocket design``."""
    ap = argparse.ArgumentParser(prog="flexrocket design", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/design", help="output directory")
    ap.add_argument(
        "--env",
        default=ENV_ID,
        choices=(ENV_ID, ENV_ID_3D),
        help="the env (FlexRocket3D-v0: 3-D poles, per-axis and MIMO margins)",
    )
    ap.add_argument("--vehicle", default=None, help="env vehicle (default: the env's)")
    ap.add_argument("--times", type=int, default=36, help="frozen times over the burn")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns 0, or 2 on a bad argument."""
    args = list(sys.argv[1:] if argv is None else argv)
    a = build_parser().parse_args(args)
    kw: dict[str, Any] = {}
    if a.vehicle:
        kw["vehicle"] = a.vehicle
    if a.times < 2:
        print("flexrocket design: error: --times: must be >= 2", file=sys.stderr)
        return 2
    try:
        study = design_study_3d if a.env == ENV_ID_3D else design_study
        paths = study(Path(a.out), kw, a.times)
    except (ConfigError, ValueError) as e:
        print(f"flexrocket design: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {len(paths)} files to {a.out} ({shlex.join(['flexrocket', 'design', *args])})")
    table = "margins_3d.md" if a.env == ENV_ID_3D else "margins.md"
    print((Path(a.out) / table).read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
