"""``flexrocket design``: the autopilot design study over the burn (linear models, margins).

A thin wrapper around :func:`flexrocket_env.experiments.design.design_study`; see there for
the files it writes into ``--out`` (a non-empty ``--out`` is refused without ``--force``).
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Any

from flexrocket_env import ENV_ID, ENV_ID_3D
from flexrocket_env.experiments.design import design_study, design_study_3d

from .args import Parser, check_output_dir, command, integer, one_line
from .common import config_ref

__all__ = ["MAX_TIMES", "build_parser", "main"]

#: the most frozen times of one study (each is a linearisation and a margin computation)
MAX_TIMES = 1000


def build_parser() -> Parser:
    """The argument parser of ``flexrocket design``."""
    ap = Parser(prog="flexrocket design", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/design", help="output directory")
    ap.add_argument("--force", action="store_true", help="replace files in a non-empty --out")
    ap.add_argument(
        "--env",
        default=ENV_ID,
        choices=(ENV_ID, ENV_ID_3D),
        help="the env (FlexRocket3D-v0: 3-D poles, per-axis and MIMO margins)",
    )
    ap.add_argument(
        "--vehicle",
        type=config_ref("vehicles"),
        default=None,
        help="env vehicle (default: the env's)",
    )
    ap.add_argument(
        "--times",
        type=integer(2, MAX_TIMES),
        default=36,
        help="frozen times over the burn (default %(default)s)",
    )
    return ap


@command("design")
def main(argv: list[str]) -> int:
    """Entry point; returns 0, or 2 on a bad argument."""
    a = build_parser().parse_args(argv)
    out = check_output_dir("--out", a.out, a.force)
    kw: dict[str, Any] = {}
    if a.vehicle:
        kw["vehicle"] = a.vehicle
    try:
        study = design_study_3d if a.env == ENV_ID_3D else design_study
        paths = study(out, kw, a.times)
    except ValueError as e:
        print(f"flexrocket design: error: {one_line(e)}", file=sys.stderr)
        return 2
    print(f"wrote {len(paths)} files to {a.out} ({shlex.join(['flexrocket', 'design', *argv])})")
    table = "margins_3d.md" if a.env == ENV_ID_3D else "margins.md"
    print((Path(a.out) / table).read_text())
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
