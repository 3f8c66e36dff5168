"""``flexrocket train``: train a Stable-Baselines3 controller for FlexRocket-v0.

Examples::

    flexrocket train --algo ppo --seed 0 --out runs/ppo_torque
    flexrocket train --algo sac --env-kwargs dispersion=off --timesteps 200000 --out runs/sac
    flexrocket train --resume runs/ppo_torque --trust-pickle   # after an interrupt
    flexrocket train --resume runs/ppo_torque --trust-pickle --timesteps 4000000

Hyperparameters: the env id's block of ``configs/sb3/ALGO.yml`` (rl-zoo3's format, which
``python -m rl_zoo3.train`` reads unchanged) on top of the pipeline settings of
``configs/sb3/pipeline.yml``, then ``--config FILE`` (zoo format), then ``--hyperparams
key=value`` and the flags below.  The shipped recipe::

    flexrocket train --algo ppo --env flexrocket/FlexRocketResidual-v0 --out runs/ppo_residual
  The
run directory gets the model, VecNormalize stats, checkpoints, eval log, TensorBoard logs and
``config.yaml`` (resolved config, command, versions); see :mod:`agents.training`.
"""

from __future__ import annotations

import shlex
import sys
from datetime import datetime
from pathlib import Path

from agents import training
from agents.controllers.sb3 import ALGOS
from flexrocket_env import ENV_ID, ENV_ID_RESIDUAL
from flexrocket_env.config import ConfigError

from .args import Parser, UsageError, command, existing_dir, existing_file, integer, one_line

__all__ = ["MAX_N_ENVS", "MAX_TIMESTEPS", "build_parser", "main"]

#: the largest ``--timesteps`` and ``--n-envs``
MAX_TIMESTEPS = 10**11
MAX_N_ENVS = 1024


def build_parser() -> Parser:
    """The argument parser of ``flexrocket train``."""
    ap = Parser(
        prog="flexrocket train",
        description="Train an SB3 controller (PPO, SAC, TD3) for FlexRocket-v0.",
    )
    ap.add_argument("--algo", help=f"algorithm: {', '.join(sorted(ALGOS))} (not with --resume)")
    ap.add_argument(
        "--env",
        default=ENV_ID,
        help=f"env id (default {ENV_ID}; the residual recipe: {ENV_ID_RESIDUAL})",
    )
    ap.add_argument(
        "--env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="FlexRocket-v0 keyword arguments, e.g. action_mode=torque dispersion=off",
    )
    ap.add_argument(
        "--hyperparams",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="hyperparameter overrides, e.g. learning_rate=1e-4 policy_kwargs.net_arch=[32,32]",
    )
    ap.add_argument(
        "--config",
        type=existing_file,
        help="hyperparameter YAML (zoo layout) on top of the package's",
    )
    ap.add_argument(
        "--timesteps",
        type=integer(1, MAX_TIMESTEPS),
        help="total env steps (with --resume: new total)",
    )
    ap.add_argument("--n-envs", type=integer(1, MAX_N_ENVS), help="parallel training envs")
    ap.add_argument("--seed", type=integer(0, 2**32 - 1), default=0, help="random seed (default 0)")
    ap.add_argument("--out", help="run directory (default runs/ALGO_YYYYmmdd-HHMMSS)")
    ap.add_argument(
        "--resume",
        metavar="RUN",
        type=existing_dir,
        help="continue RUN from its newest checkpoint",
    )
    ap.add_argument(
        "--trust-pickle",
        action="store_true",
        help="with --resume: allow unpickling the checkpoint (a pickle can run code: only for "
        "run folders you trust, e.g. your own)",
    )
    ap.add_argument("--no-progress-bar", action="store_true", help="no progress bar")
    ap.add_argument(
        "--measure-throughput",
        action="store_true",
        help="print env steps/s of the native VecEnv adapter and SubprocVecEnv, then exit",
    )
    return ap


@command("train")
def main(argv: list[str]) -> int:
    """Entry point of ``flexrocket train`` / ``flexrocket-train``."""
    a = build_parser().parse_args(argv)
    if a.out is not None and Path(a.out).exists() and not Path(a.out).is_dir():
        raise UsageError(f"--out {a.out}: is not a folder; it must be a run folder or absent")
    cmd = shlex.join(["flexrocket", "train", *argv])
    if a.measure_throughput:
        rates = training.measure_throughput(a.n_envs or 8)
        for k, v in rates.items():
            print(f"{k:>8}: {v:10.0f} env steps/s")
        return 0
    try:
        if a.resume:
            extra = [
                f for f, v in (("--algo", a.algo), ("--config", a.config)) if v is not None
            ] + [
                f
                for f, v in (("--env-kwargs", a.env_kwargs), ("--hyperparams", a.hyperparams))
                if v
            ]
            if a.n_envs is not None:
                extra.append("--n-envs")
            if extra:
                raise ConfigError(
                    f"--resume: continues the run's own config; {', '.join(extra)} not allowed "
                    f"(only --timesteps)"
                )
            result = training.resume(
                str(a.resume),
                timesteps=a.timesteps,
                command=cmd,
                progress_bar=not a.no_progress_bar,
                trust_pickle=a.trust_pickle,
            )
        else:
            if a.algo is None:
                raise ConfigError("--algo: required (ppo, sac or td3) unless --resume RUN")
            cfg = training.resolve_config(
                a.algo.lower(),
                env_id=a.env,
                config=None if a.config is None else str(a.config),
                env_kwargs=a.env_kwargs,
                hyperparams=a.hyperparams,
                timesteps=a.timesteps,
                n_envs=a.n_envs,
                seed=a.seed,
                command=cmd,
            )
            out = a.out or f"runs/{a.algo.lower()}_{datetime.now():%Y%m%d-%H%M%S}"
            result = training.train(cfg, out, progress_bar=not a.no_progress_bar)
    except (ConfigError, FileNotFoundError) as e:
        print(f"flexrocket train: error: {one_line(e)}", file=sys.stderr)
        return 2
    print(training.summary(result))
    return 130 if result.interrupted else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
