"""``flexrocket reproduce``: the paper's numerical example, Figs. 2-9, data and a report.

A thin wrapper: parses the command line and calls
:func:`flexrocket_env.experiments.reproduce.reproduce`, and with ``--closed-loop``
:func:`flexrocket_env.experiments.reproduce.closed_loop.run_closed_loop`.

Examples
--------
From a shell::

    flexrocket reproduce --out results/paper
    flexrocket reproduce --out results/physical --model physical
    flexrocket reproduce --out results/stated --freq paper_stated --alpha-unit rad --force
    flexrocket reproduce --out results/paper --force --closed-loop
    flexrocket reproduce --out results/paper --force --images docs/images
"""

from __future__ import annotations

import shlex
import sys

from flexrocket_env.experiments.reproduce import ReproduceError, ReproduceSettings, reproduce
from flexrocket_env.experiments.reproduce.figures import figures_to_refresh, refresh_figures

from .args import Parser, command, one_line, real

__all__ = ["MAX_T_END_S", "build_parser", "main"]

#: the longest ``--t-end`` (s): three flights and the sensitivity runs keep every output row
MAX_T_END_S = 1000.0


def build_parser() -> Parser:
    """The argument parser of ``flexrocket reproduce``."""
    ap = Parser(
        prog="flexrocket reproduce",
        description="Run the paper's rigid, low- and high-flexibility rockets for 70 s with the "
        "gimbal profile of Eqs. 69-70; write CSVs, config.yaml, Figs. 2-9 (PNG) and report.md.",
    )
    ap.add_argument("--out", default="results/paper", help="output directory (default %(default)s)")
    ap.add_argument(
        "--force", action="store_true", help="replace files in an existing non-empty --out"
    )
    ap.add_argument(
        "--model",
        default="paper",
        choices=("paper", "physical"),
        help="model option set (default %(default)s; see docs/paper-notes.md)",
    )
    ap.add_argument(
        "--freq",
        default="from_ei",
        choices=("from_ei", "paper_stated"),
        help="modal stiffness from EI, or calibrated to the paper's stated frequencies",
    )
    ap.add_argument(
        "--alpha-unit",
        default=None,
        choices=("deg", "rad"),
        help="unit of alpha in the aerodynamic coefficients (default: the vehicle files, deg)",
    )
    ap.add_argument(
        "--t-end",
        type=real(0, MAX_T_END_S, lo_open=True, unit="s"),
        default=70.0,
        help=f"flight time, s, at most {MAX_T_END_S:g} (default 70)",
    )
    ap.add_argument(
        "--no-sensitivity", action="store_true", help="skip the sensitivity study of the report"
    )
    ap.add_argument(
        "--sensitivity-output-dt",
        type=real(0, 10, lo_open=True, unit="s"),
        default=0.5,
        help="output spacing of the sensitivity runs, s (default %(default)s)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument(
        "--images",
        metavar="DIR",
        default=None,
        help="after the run, refresh the copies of Figs. 2-9 that DIR holds (PNG and data "
        "sidecar), e.g. docs/images; needs --force",
    )
    ap.add_argument(
        "--closed-loop",
        action="store_true",
        help="also fly the three rockets (physical model) with the PID autopilot along the "
        "env's pitch program: Figs. 3-6 and 9 redrawn, a section appended to report.md",
    )
    return ap


@command("reproduce")
def main(args: list[str]) -> int:
    """Entry point; returns the exit status (0 success, 2 bad input or output directory)."""
    a = build_parser().parse_args(args)
    try:
        images = figures_to_refresh(a.images, a.force) if a.images is not None else []
        settings = ReproduceSettings(
            model=a.model,
            freq=a.freq,
            alpha_unit=a.alpha_unit,
            t_end=a.t_end,
            sensitivity=not a.no_sensitivity,
            sensitivity_output_dt=a.sensitivity_output_dt,
            progress=not a.quiet,
        )
        result = reproduce(
            a.out, settings, force=a.force, command=shlex.join(["flexrocket", "reproduce", *args])
        )
    except ReproduceError as err:
        print(f"flexrocket reproduce: error: {one_line(err)}", file=sys.stderr)
        return 2
    lost = {k: r.loss_of_control_s for k, r in result.runs.items() if r.loss_of_control_s}
    print(
        f"wrote {len(result.files)} files to {result.out_dir} in {result.wall_s:.1f} s "
        f"(model {settings.model}; report: {result.out_dir / 'report.md'})"
    )
    for key, t in lost.items():
        print(f"  {key}: control lost at {t:.2f} s (see report.md)")
    if images:
        copied = refresh_figures(result.out_dir, a.images, images)
        print(f"refreshed {len(copied)} files in {a.images}: {', '.join(images)}")
    if a.closed_loop:
        try:
            # imported here, not above: it flies the PID of ``agents`` (python-control, the
            # ``control`` extra), which plain ``flexrocket reproduce`` does not need
            from flexrocket_env.experiments.reproduce.closed_loop import run_closed_loop

            paths = run_closed_loop(result.out_dir)
        except ImportError as err:
            print(f"flexrocket reproduce: error: --closed-loop needs {err.name}", file=sys.stderr)
            return 2
        print(f"closed loop: wrote {len(paths)} files (section appended to report.md)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
