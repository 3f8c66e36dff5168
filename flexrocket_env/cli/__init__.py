"""The ``flexrocket`` command: ``flexrocket SUBCOMMAND [options]``.

One module per subcommand, each with ``main(argv=None) -> int`` that parses its arguments and
calls library or experiment code; ``pyproject.toml`` also installs each as a console script of
its own (``flexrocket-reproduce``, ``flexrocket-bench``, ...).  :func:`main` imports only the
module of the subcommand it runs, so ``flexrocket simulate`` never loads torch or
python-control.

Layering: this package sits on top (``flexrocket_env.cli -> flexrocket_env.experiments ->
agents -> flexrocket_env.envs -> flexrocket_env.dynamics``); nothing below imports it.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

__all__ = ["SUBCOMMANDS", "main"]

#: subcommand -> ``"module:function"`` taking argv (imported only when the subcommand runs)
SUBCOMMANDS: dict[str, str] = {
    "simulate": "flexrocket_env.cli.simulate:main",
    "modes": "flexrocket_env.cli.modes:main",
    "reproduce": "flexrocket_env.cli.reproduce:main",
    "bench": "flexrocket_env.cli.bench:main",
    "evaluate": "flexrocket_env.cli.evaluate:main",
    "design": "flexrocket_env.cli.design:main",
    "train": "flexrocket_env.cli.train:main",
    "montecarlo": "flexrocket_env.cli.montecarlo:main",
    "video": "flexrocket_env.cli.video:main",
    "identify": "flexrocket_env.cli.identify:main",
    "tune": "flexrocket_env.cli.tune:main",
    "benchmark": "flexrocket_env.cli.benchmark:main",
}

USAGE = (
    "usage: flexrocket {" + ",".join(SUBCOMMANDS) + "} [options]\n\n"
    "  simulate   one open-loop flight to CSV\n"
    "  modes      bending frequencies at a flight time\n"
    "  reproduce  the paper's numerical example: CSVs, figures, report\n"
    "  bench      benchmarks (printed figures)\n"
    "  evaluate   fly controllers (pid, lqr, zero, SB3 model) on seeded episodes\n"
    "  design     autopilot design study: linear models, margins, plots\n"
    "  train      train an RL controller (Stable-Baselines3 PPO/SAC/TD3)\n"
    "  montecarlo Monte Carlo dispersion campaigns (local or on a Dask cluster)\n"
    "  video      an mp4 of one episode of a controller (the video extra)\n"
    "  identify   fit vehicle fields to a recorded flight (the diff extra)\n"
    "  tune       tune the PID gains by gradient through the torch closed loop (diff extra)\n"
    "  benchmark  the benchmark table: learners x tasks x seeds against PID, PID-LR, LQR\n\n"
    "flexrocket SUBCOMMAND --help for its options; --debug (or FLEXROCKET_DEBUG=1) prints\n"
    "the traceback of an unexpected error, which is otherwise one line and exit status 1;\n"
    "a bad option is one line naming it and exit status 2"
)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flexrocket`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--debug"]:  # ``flexrocket --debug CMD ...`` = ``flexrocket CMD --debug ...``
        argv = [*argv[1:2], "--debug", *argv[2:]]
    if not argv or argv[0] in ("-h", "--help"):
        print(USAGE)
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(
            f"flexrocket: unknown subcommand {name!r}; choose from {sorted(SUBCOMMANDS)}",
            file=sys.stderr,
        )
        return 2
    mod, fn = SUBCOMMANDS[name].split(":")
    return int(getattr(importlib.import_module(mod), fn)(rest) or 0)
