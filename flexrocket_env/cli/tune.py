"""``flexrocket tune``: tune the PID's gain schedule by gradient descent through the
differentiable closed loop (issue 18 item 3; :mod:`flexrocket_env.experiments.gradtune`).

Writes into ``--out`` (a non-empty folder only with ``--force``), each file atomically:
``pid_tuned.yaml`` (a PID config: fly it with ``flexrocket evaluate --controller pid
--pid-config OUT/pid_tuned.yaml``), ``tune.json`` (cost before and after, the history, the
gains, the command), ``config.yaml`` (the resolved tuning settings and the starting PID
config) and ``margins.md`` (gain and phase margins of the starting and the tuned design,
``flexrocket design``'s table; not with ``--no-margins``).  Every flag is checked before the
run starts.  Needs torch (the ``diff`` extra).

Example::

    flexrocket tune --action-mode angle --episodes 16 --iterations 6 --out results/tune_angle
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys

import torch

from agents.controllers.pid import PIDConfig
from flexrocket_env.atomic import write_atomic
from flexrocket_env.config import dump_yaml
from flexrocket_env.dynamics.params import to_dict
from flexrocket_env.experiments.gradtune import (
    TuneConfig,
    margins_markdown,
    margins_rows,
    tune,
)

from .args import Parser, check_output_dir, command, integer, real
from .common import config_ref

__all__ = ["build_parser", "main"]


def _times(text: str) -> tuple[float, ...]:
    try:
        v = tuple(float(s) for s in text.split(","))
    except ValueError:
        v = ()
    if not v or not all(math.isfinite(x) and 0.1 <= x <= 65.0 for x in v):
        raise argparse.ArgumentTypeError(
            f"must be comma-separated times in [0.1, 65] s, got {text!r}"
        )
    return v


def build_parser() -> Parser:
    """The argument parser of ``flexrocket tune``."""
    ap = Parser(prog="flexrocket tune", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--force", action="store_true", help="replace files in a non-empty --out")
    ap.add_argument("--action-mode", default="torque", choices=("torque", "angle"))
    ap.add_argument("--dispersion", default="dispersed", choices=("off", "nominal", "dispersed"))
    ap.add_argument("--episodes", type=integer(1, 256), default=16, help="training episodes")
    ap.add_argument(
        "--seed",
        type=integer(0, 2**62),
        default=1_000_000,
        help="training episode k uses seed S + k (keep them apart from the evaluation's 0 ..)",
    )
    ap.add_argument(
        "--window-starts",
        type=_times,
        default=(28.0, 36.0),
        help="comma-separated window start times (s), flown there by the hand-tuned PID",
    )
    ap.add_argument("--window", type=real(0.1, 60.0, unit="s"), default=2.0, help="window (s)")
    ap.add_argument(
        "--truncate",
        type=real(0.0, 60.0, unit="s"),
        default=0.0,
        help="truncated backpropagation interval (s; 0: the whole window)",
    )
    ap.add_argument("--iterations", type=integer(0, 10_000), default=8, help="Adam steps")
    ap.add_argument("--lr", type=real(0.0, 1.0, lo_open=True), default=0.15, help="Adam rate")
    ap.add_argument(
        "--max-log-change",
        type=real(0.0, 5.0, lo_open=True),
        default=1.0,
        help="bound of |log(gain / starting gain)|",
    )
    ap.add_argument("--no-ki", action="store_true", help="tune kp and kd only")
    ap.add_argument(
        "--pid-config",
        type=config_ref("baselines"),
        default="pid",
        help="the starting PID config: built-in name or YAML path",
    )
    ap.add_argument(
        "--no-margins",
        action="store_true",
        help="skip margins.md (the starting and the tuned design's gain and phase margins)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    return ap


@command("tune")
def main(argv: list[str]) -> int:
    """Entry point; returns 0, or 2 on a bad argument."""
    a = build_parser().parse_args(argv)
    out = check_output_dir("--out", a.out, a.force)
    cfg = TuneConfig(
        action_mode=a.action_mode,
        dispersion=a.dispersion,
        episodes=a.episodes,
        seed=a.seed,
        window_starts_s=a.window_starts,
        window_s=a.window,
        truncate_s=a.truncate,
        iterations=a.iterations,
        learning_rate=a.lr,
        max_log_change=a.max_log_change,
        tune_ki=not a.no_ki,
    )
    pid = PIDConfig.load(a.pid_config)

    def progress(it: int, cost: float) -> None:
        if not a.quiet:
            print(f"iteration {it}/{cfg.iterations}: cost {cost:.6f}", flush=True)

    torch.set_num_threads(1)  # small tensors: threads only add overhead on a shared CPU
    res = tune(cfg, pid, progress)
    cmd = shlex.join(["flexrocket", "tune", *argv])
    out.mkdir(parents=True, exist_ok=True)
    head = (
        f"# PID gains tuned by gradient descent (flexrocket tune): {cmd}\n"
        f"# cost {res.cost_before:.6f} -> {res.cost_after:.6f} over {res.rows} window rows\n"
    )
    write_atomic(out / "pid_tuned.yaml", head + dump_yaml(res.config))
    write_atomic(
        out / "tune.json",
        json.dumps({"command": cmd, **res.summary()}, indent=2) + "\n",
    )
    write_atomic(
        out / "config.yaml",
        dump_yaml({"command": cmd, "tune": to_dict(cfg), "start_pid": to_dict(pid)}),
    )
    if not a.no_margins:
        rows = margins_rows({"start": pid, "tuned": res.config}, cfg.action_mode)
        write_atomic(
            out / "margins.md",
            f"# Margins of the starting and the tuned PID ({cfg.action_mode} mode)\n\n"
            + margins_markdown(rows),
        )
    print(
        f"cost {res.cost_before:.6f} -> {res.cost_after:.6f} ({res.seconds:.0f} s); wrote "
        f"pid_tuned.yaml, tune.json, config.yaml to {a.out}"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
