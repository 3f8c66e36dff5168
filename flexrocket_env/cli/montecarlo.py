"""``flexrocket montecarlo``: Monte Carlo dispersion campaigns, local or on a Dask cluster.

Run ``i`` of a campaign with seed ``S`` draws its parameters from
``SeedSequence(S).spawn(N)[i]`` (:mod:`flexrocket_env.experiments.montecarlo`), so results do
not depend on the backend, the number of workers or the completion order, and any run can be
replayed alone.

Examples
--------
::

    flexrocket montecarlo --controller pid --runs 10000 --out results/mc
    flexrocket montecarlo --controller pid --runs 10000 --out results/mc --resume
    flexrocket montecarlo --controller lqr --runs 2000 --backend dask --scheduler tcp://host:8786
    flexrocket montecarlo --replay results/mc 42

``--out`` has one writer at a time (``.lock``) and one campaign (``manifest.json``: config
hash, per part rows and sha256); ``--resume``, ``--replay`` and the summary check the parts
against it.  Exit status: 0, 1 when the campaign cannot run or the store (or a replay) does
not match, 2 on a bad argument, 130 when interrupted.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.experiments import montecarlo as mc

from .args import Parser, UsageError, command, integer, one_line, real
from .common import add_env_config_args
from .evaluate import MAX_SEED, controller_name

__all__ = ["MAX_RUNS", "build_parser", "main"]

#: the most runs of one campaign
MAX_RUNS = 10_000_000


def build_parser() -> Parser:
    """The argument parser of ``flexrocket montecarlo``."""
    ap = Parser(
        prog="flexrocket montecarlo",
        description="Monte Carlo dispersion campaign: N seeded flights, summary and plots.",
    )
    ap.add_argument(
        "--controller", type=controller_name, help="pid, lqr, zero or the path of an SB3 model"
    )
    ap.add_argument("--runs", type=integer(1, MAX_RUNS), help="number of runs N")
    ap.add_argument(
        "--seed", type=integer(0, MAX_SEED), default=0, help="campaign seed S (default 0)"
    )
    ap.add_argument(
        "--dispersion",
        default="dispersed",
        help="built-in dispersion definition (configs/dispersions: dispersed) or a YAML path",
    )
    ap.add_argument(
        "--action-mode", default="torque", choices=("torque", "angle"), help="env action mode"
    )
    add_env_config_args(ap)
    ap.add_argument(
        "--backend", default="local", choices=("local", "dask"), help="where the runs fly"
    )
    ap.add_argument(
        "--scheduler",
        default=None,
        help="dask: scheduler address tcp://host:port (default: a LocalCluster)",
    )
    ap.add_argument(
        "--workers",
        type=integer(1, 1024),
        default=None,
        help="processes / LocalCluster workers (default: CPU count; ignored with --scheduler)",
    )
    ap.add_argument(
        "--connect-timeout",
        type=real(0, 3600, lo_open=True, unit="s"),
        default=10.0,
        help="scheduler timeout (s)",
    )
    ap.add_argument(
        "--batch-size",
        type=integer(1, 100_000),
        default=100,
        help="runs per batch (default 100)",
    )
    ap.add_argument(
        "--trace-every",
        type=integer(1, 100_000),
        default=25,
        help="steps between trace samples",
    )
    ap.add_argument("--out", default="runs/montecarlo", help="results folder")
    ap.add_argument("--resume", action="store_true", help="finish the campaign in --out")
    ap.add_argument(
        "--confidence",
        type=real(0, 1, lo_open=True, hi_open=True),
        default=0.95,
        help="of the Wilson interval, in (0, 1) (default 0.95)",
    )
    ap.add_argument("--no-plots", action="store_true", help="summary without plots")
    ap.add_argument("--replay", nargs=2, metavar=("DIR", "RUN_ID"), help="fly one run of DIR alone")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument(
        "--force",
        action="store_true",
        help="discard the results in --out (another campaign's, or this one's) and fly anew",
    )
    return ap


@command("montecarlo")
def main(args: list[str]) -> int:
    """Entry point; returns 0, 1 when the campaign cannot run, 2 on a bad argument."""
    a = build_parser().parse_args(args)
    err = "flexrocket montecarlo: error:"
    out = Path(a.out)
    if not a.replay and out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: is not a folder; it must be a folder or absent")
    try:
        if a.replay:
            if not a.replay[1].isdigit():
                raise ConfigError(
                    f"--replay RUN_ID: must be a whole number >= 0, got {a.replay[1]!r}"
                )
            r = mc.replay(a.replay[0], int(a.replay[1]))
            e = r["result"]
            print(
                f"run {a.replay[1]}: {e.reason} at {e.t_end_s:.2f} s, pitch RMS "
                f"{e.pitch_rms_deg:.4g} deg, max q alpha {e.max_qalpha_Pa_rad:.4g} Pa rad, "
                f"max bending {e.max_bending_frac:.4g} of the limit; matches the stored row: "
                f"{r['matches']}"
            )
            print("wrote " + ", ".join(str(p) for p in r["paths"]))
            if r["matches"] is False:
                print(
                    f"{err} run {a.replay[1]}: the replay differs from the stored row "
                    f"({', '.join(r['differs'])})",
                    file=sys.stderr,
                )
                return 1
            return 0
        if not a.controller or a.runs is None:
            print(
                f"{err} --controller and --runs are required (or --replay DIR RUN_ID)",
                file=sys.stderr,
            )
            return 2
        camp = mc.Campaign(
            controller=a.controller,
            runs=a.runs,
            seed=a.seed,
            dispersion=a.dispersion,
            action_mode=a.action_mode,
            vehicle=a.vehicle or "",
            pid_config=a.pid_config,
            lqr_config=a.lqr_config,
            batch_size=a.batch_size,
            trace_every=a.trace_every,
        )
        stats = mc.run_campaign(
            camp,
            a.out,
            backend=a.backend,
            workers=a.workers,
            scheduler=a.scheduler,
            resume=a.resume,
            force=a.force,
            progress=not a.quiet,
            command=shlex.join(["flexrocket", "montecarlo", *args]),
            connect_timeout=a.connect_timeout,
        )
        s = mc.summarize(a.out, a.confidence, plots=not a.no_plots)
    except ConfigError as e:
        print(f"{err} {one_line(e)}", file=sys.stderr)
        return 2
    except mc.MonteCarloError as e:
        print(f"{err} {one_line(e)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        done = len(mc.done_batches(Path(a.out))) if not a.replay else 0
        print(
            f"\nflexrocket montecarlo: interrupted; {done} finished batches are in "
            f"{a.out}/runs; add --resume to the same command to finish the campaign",
            file=sys.stderr,
        )
        return 130
    lo, hi = s["wilson_interval"]
    print(
        f"flew {stats['runs_flown']} runs in {stats['seconds']:.1f} s "
        f"({stats['runs_per_s']:.2f} runs/s)"
    )
    print(
        f"success probability {s['success_probability']:.4f} ({s['successes']}/{s['runs']}), "
        f"{100 * s['confidence']:g} % Wilson [{lo:.4f}, {hi:.4f}]"
    )
    for v in s["loads"].values():
        print(f"  {v['label']}: mean {v['mean']:.4g}, P99.73 {v['p99_73']:.4g}, max {v['max']:.4g}")
    print(f"wrote {a.out}/summary.md")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
