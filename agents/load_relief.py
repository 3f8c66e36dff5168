"""A learned load-relief policy: random search of a residual on ``pid_lr`` (FlexRocket-v1).

The policy is linear in the normalised ``sensors`` observation, ``a = clip(W z + b, -1, 1)``
with ``z = clip((obs - mean) / sqrt(var + eps), -10, 10)`` (statistics frozen from ``pid_lr``'s
own flights), and its action is a *residual* on the nozzle command of the PID with load relief
(:mod:`agents.controllers.pid_lr`), exactly as a ``residual: pid_lr`` policy of
:mod:`agents.controllers.residual` flies: low-passed at ``residual_filter_hz``, scaled to
``residual_scale_deg``, added to ``pid_lr``'s command before its output stage.  ``W = 0,
b = 0`` (the start) is ``pid_lr`` bit for bit.

Search: augmented random search (ARS V1-t, Mania, Guy and Recht 2018, "Simple random search
provides a competitive approach to reinforcement learning"): each iteration draws
``n_delta`` directions ``d`` of the parameters, flies ``theta + std d`` and ``theta - std d``
on the same ``n_seeds`` severe episodes (common random numbers: the pair sees the same
vehicles, winds and noise, so their difference is the direction's effect, not the draw's),
and steps along the ``n_top`` best directions, ``theta += lr / (n_top sigma_R) sum (R+ - R-)
d``.  Every iteration flies new seeds (``seed + iteration * n_seeds + j``), all above
``seed`` = 2,000,000 by default, so the README's evaluation seeds (0-99) were never flown.
All candidates of an iteration fly as one batch of the native vector env.

The episode score is issue 17's target itself, not a shaped reward: ``R = -(peak q alpha /
q_ref + peak bending_load_frac / load_ref) - w_pitch max(0, pitch RMS - pitch_free_deg)^2 /
(0.1 deg)^2 - w_fail (not burnt out)``, with ``q_ref``, ``load_ref`` the mean peaks of
``pid_lr`` on the iteration-0 seeds.

The result is written as a plain SB3 PPO ``.zip`` (``net_arch=[]``: the action head is the
linear map, no pickled entry, :func:`agents.controllers.sb3.write_safe_model`), the statistics
as ``.npz`` and the config (``residual: pid_lr`` on ``FlexRocket-v1``) as YAML, so
``flexrocket evaluate --env flexrocket/FlexRocket-v1 --controller OUT.zip`` flies it through
:class:`agents.controllers.sb3.SB3Controller`.  The command: ``python -m agents.load_relief
--out OUT`` (:func:`main`).
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import yaml
from numpy.typing import NDArray

from flexrocket_env import ENV_ID_V1
from flexrocket_env.atomic import write_atomic
from flexrocket_env.config import ConfigError

from .ars import ars_step, check_search
from .controllers.residual_env import combine, make_pid, residual_filter
from .controllers.sb3 import linear_ppo, save_policy_files
from .evaluation import episode_results

__all__ = ["ARSConfig", "LinearResidual", "search", "save_policy", "main"]


@dataclass(frozen=True)
class ARSConfig:
    """Settings of :func:`search` (every field checked in ``__post_init__``)."""

    base: str = "pid_lr"
    iterations: int = 12
    n_delta: int = 8
    n_top: int = 4
    n_seeds: int = 12
    delta_std: float = 0.03
    learning_rate: float = 0.02
    seed: int = 2_000_000
    residual_scale_deg: float = 1.0
    residual_filter_hz: float = 1.0
    w_load: float = 3.0
    w_bending: float = 3.0
    #: pitch RMS (deg) below which the score does not price the tracking
    pitch_free_deg: float = 0.6
    w_pitch: float = 1.0
    w_fail: float = 5.0
    #: weights of the peak q alpha and the peak load in the score
    q_weight: float = 1.0
    load_weight: float = 1.0
    #: a policy written by :func:`save_policy` to start from (its parameters and statistics);
    #: None: zero parameters (the base autopilot), statistics of the base's flights
    init: str | None = None

    def __post_init__(self) -> None:
        if self.base not in ("pid", "pid_lr"):
            raise ConfigError(f"base: must be pid or pid_lr, got {self.base!r}")
        check_search(
            self,
            numbers=(
                ("delta_std", 0.0, 1.0),
                ("learning_rate", 0.0, 10.0),
                ("residual_scale_deg", 0.0, 30.0),
                ("residual_filter_hz", 0.0, 20.0),
            ),
            weights=(
                "w_load",
                "w_bending",
                "pitch_free_deg",
                "w_pitch",
                "w_fail",
                "q_weight",
                "load_weight",
            ),
        )
        if self.init is not None and not (isinstance(self.init, str) and Path(self.init).is_file()):
            raise ConfigError(f"init: must be the path of a saved policy .zip, got {self.init!r}")

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The training (and flying) env's keywords: torque mode, the severe design wind, the
        v1 reward's load weights (they shape the return column, not the search's score)."""
        return {
            "action_mode": "torque",
            "dispersion": "severe",
            "w_load": float(self.w_load),
            "w_bending": float(self.w_bending),
        }


class LinearResidual:
    """``n`` rows of linear residual policies on the base autopilot: row i flies ``theta[i]``
    (``(n, d + 1)``: weights on the normalised observation, then the bias)."""

    def __init__(
        self, cfg: ARSConfig, theta: NDArray[np.float64], stats: Mapping[str, Any] | None
    ) -> None:
        self.n = int(theta.shape[0])
        self.theta = np.asarray(theta, dtype=np.float64)
        self.stats = stats
        self.pid = make_pid(cfg.env_kwargs, self.n, cfg.base, ENV_ID_V1)
        self.filter = residual_filter(cfg.residual_filter_hz, self.pid.dt, self.n)
        self.scale_rad = math.radians(cfg.residual_scale_deg)

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        self.pid.reset(mask)
        if self.filter is not None:
            self.filter.reset(0.0, mask)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        o = np.asarray(obs, dtype=np.float32)
        if self.stats is None:
            r = np.zeros(self.n)
        else:
            z = normalized(o, self.stats).astype(np.float64)
            r = np.clip(np.sum(self.theta[:, :-1] * z, axis=1) + self.theta[:, -1], -1.0, 1.0)
        if self.filter is not None:
            r = self.filter(r)
        self.pid.command(o)
        return combine(self.pid, o, r, self.scale_rad)


def normalized(obs: NDArray[np.float32], stats: Mapping[str, Any]) -> NDArray[np.float32]:
    """VecNormalize's observation normalisation with frozen statistics (float32, as SB3)."""
    from .controllers.residual_env import normalize_obs

    return normalize_obs(obs, stats)


def _fly(cfg: ARSConfig, theta: NDArray[np.float64], stats: Any, seeds: Sequence[int]) -> list[Any]:
    venv = gym.make_vec(
        ENV_ID_V1, num_envs=len(seeds), vectorization_mode="vector_entry_point", **cfg.env_kwargs
    )
    try:
        return episode_results(venv, LinearResidual(cfg, theta, stats), list(seeds))
    finally:
        venv.close()


def _scores(cfg: ARSConfig, eps: Sequence[Any], q_ref: float, load_ref: float) -> NDArray:
    """The search's score of each episode (module docstring)."""
    q = np.array([e.max_qalpha_Pa_rad for e in eps]) / q_ref
    b = np.array([e.max_bending_frac for e in eps]) / load_ref
    rms = np.array([e.pitch_rms_deg for e in eps])
    ok = np.array([e.success for e in eps], dtype=float)
    over = np.maximum(rms - cfg.pitch_free_deg, 0.0) / 0.1
    return (
        -(cfg.q_weight * q + cfg.load_weight * b) - cfg.w_pitch * over**2 - cfg.w_fail * (1.0 - ok)
    )


def _stats_of(cfg: ARSConfig, seeds: Sequence[int]) -> tuple[dict[str, Any], list[Any]]:
    """Observation statistics of the base autopilot's own flights (and those flights)."""
    venv = gym.make_vec(
        ENV_ID_V1, num_envs=len(seeds), vectorization_mode="vector_entry_point", **cfg.env_kwargs
    )
    ctrl = LinearResidual(cfg, np.zeros((len(seeds), 12)), None)
    rows: list[NDArray[np.float32]] = []
    act = ctrl.act

    def record(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        rows.append(np.asarray(obs, dtype=np.float32).copy())
        return act(obs)

    ctrl.act = record  # type: ignore[method-assign]
    try:
        eps = episode_results(venv, ctrl, list(seeds))
    finally:
        venv.close()
    x = np.concatenate(rows).astype(np.float64)
    var = x.var(axis=0)
    stats = {
        "mean": x.mean(axis=0),
        "var": np.where(var > 1e-12, var, 1.0),
        "epsilon": 1e-8,
        "clip_obs": 10.0,
    }
    return stats, eps


def search(
    cfg: ARSConfig, log: Callable[[str], None] = print
) -> tuple[NDArray[np.float64], dict[str, Any], list[dict[str, Any]]]:
    """(parameters ``(d + 1,)``, observation statistics, per-iteration log) by ARS."""
    rng = np.random.default_rng(cfg.seed)
    seeds0 = [cfg.seed + j for j in range(cfg.n_seeds)]
    stats, base_eps = _stats_of(cfg, seeds0)
    q_ref = float(np.mean([e.max_qalpha_Pa_rad for e in base_eps]))
    load_ref = float(np.mean([e.max_bending_frac for e in base_eps]))
    d = int(stats["mean"].size) + 1
    theta = np.zeros(d)
    if cfg.init is not None:
        theta, stats = load_policy(cfg.init)
    history: list[dict[str, Any]] = []
    for it in range(cfg.iterations):
        t0, c0 = time.perf_counter(), time.process_time()
        seeds = [cfg.seed + (it + 1) * cfg.n_seeds + j for j in range(cfg.n_seeds)]
        deltas = rng.standard_normal((cfg.n_delta, d))
        cands = np.concatenate(
            [theta[None], theta + cfg.delta_std * deltas, theta - cfg.delta_std * deltas]
        )
        # the candidates on this iteration's seeds, then theta on the fixed seeds of pid_lr's
        # reference flights (the learning curve: relative to the base on the same episodes)
        rows = np.concatenate(
            [np.repeat(cands, cfg.n_seeds, axis=0), np.repeat(theta[None], cfg.n_seeds, axis=0)]
        )
        eps_all = _fly(cfg, rows, stats, seeds * len(cands) + seeds0)
        eps, val = eps_all[: -cfg.n_seeds], eps_all[-cfg.n_seeds :]
        score = _scores(cfg, eps, q_ref, load_ref).reshape(len(cands), cfg.n_seeds).mean(axis=1)
        r0, rp, rm = score[0], score[1 : 1 + cfg.n_delta], score[1 + cfg.n_delta :]
        step = ars_step(rp, rm, deltas, cfg.n_top)
        cur = val
        entry = {
            "iteration": it,
            "env_steps": int(round(sum(e.t_end_s for e in eps_all) * 50)),
            "score": float(r0),
            "val_score": float(np.mean(_scores(cfg, val, q_ref, load_ref))),
            "val_qalpha_rel": float(np.mean([e.max_qalpha_Pa_rad for e in val]) / q_ref),
            "val_load_rel": float(np.mean([e.max_bending_frac for e in val]) / load_ref),
            "success_rate": float(np.mean([e.success for e in cur])),
            "pitch_rms_deg": float(np.mean([e.pitch_rms_deg for e in cur])),
            "mean_qalpha_Pa_rad": float(np.mean([e.max_qalpha_Pa_rad for e in cur])),
            "mean_bending_frac": float(np.mean([e.max_bending_frac for e in cur])),
            "mean_return": float(np.mean([e.ret for e in cur])),
            "theta": [float(v) for v in theta],
            "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0,
        }
        history.append(entry)
        log(json.dumps(entry))
        theta = theta + cfg.learning_rate * step
    return theta, stats, history


def load_policy(path: str | Path) -> tuple[NDArray[np.float64], dict[str, Any]]:
    """(parameters, statistics) of a policy written by :func:`save_policy` (no pickle)."""
    from .controllers.sb3 import SB3Controller

    ctrl = SB3Controller.load(path)
    head = ctrl.model.policy.action_net
    if ctrl.obs_stats is None or head.weight.shape[0] != 1 or ctrl.model.policy.net_arch:
        raise ConfigError(f"init: {path}: not a linear residual policy of save_policy")
    w = head.weight.detach().numpy().astype(np.float64)[0]
    b = head.bias.detach().numpy().astype(np.float64)
    return np.concatenate([w, b]), dict(ctrl.obs_stats)


def save_policy(
    theta: NDArray[np.float64],
    stats: Mapping[str, Any],
    cfg: ARSConfig,
    history: Sequence[Mapping[str, Any]],
    out: str | Path,
    command: str | None = None,
) -> Path:
    """``OUT.zip`` (SB3 PPO, ``net_arch=[]``, no pickled entry), ``OUT_vecnormalize.npz``,
    ``OUT_config.yaml`` (``residual: pid_lr`` on FlexRocket-v1), ``OUT_search.json`` and
    ``OUT_learning_curve.png``."""

    env = gym.make(ENV_ID_V1, **cfg.env_kwargs)
    model = linear_ppo(theta, env.observation_space, env.action_space)
    env.close()
    out = save_policy_files(model, out, stats)
    config = {
        "algo": "ppo",
        "env_id": ENV_ID_V1,
        "seed": cfg.seed,
        "env_kwargs": cfg.env_kwargs,
        "hyperparams": {
            "policy": "MlpPolicy",
            "normalize": {"norm_obs": True, "norm_reward": False},
            "policy_kwargs": {"net_arch": []},
            "env_kwargs": cfg.env_kwargs,
            "residual": cfg.base,
            "residual_scale_deg": cfg.residual_scale_deg,
            "residual_filter_hz": cfg.residual_filter_hz,
            "search": {"method": "ars", **asdict(cfg)},
        },
        "commands": [command or shlex.join([sys.executable, *sys.argv])],
    }
    write_atomic(out.parent / f"{out.name}_config.yaml", yaml.safe_dump(config, sort_keys=False))
    write_atomic(out.parent / f"{out.name}_search.json", json.dumps(list(history), indent=1))
    try:
        plot_search(history, out.parent / f"{out.name}_learning_curve.png")
    except ImportError:  # matplotlib is optional
        pass
    return out.with_suffix(".zip")


def plot_search(history: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """PNG of the search: the current policy's mean peak q alpha and load on the fixed
    reference episodes, relative to the base autopilot's on the same episodes, and its pitch
    RMS, against env steps flown (a ``history`` may join several runs)."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    x = np.cumsum([h["env_steps"] for h in history])
    for key, label, c in (
        ("val_qalpha_rel", "mean peak q alpha / base's", "C0"),
        ("val_load_rel", "mean peak load / base's", "C2"),
    ):
        ax.plot(x, [h[key] for h in history], f"{c}-o", ms=3, label=label)
    ax.set_xlabel("env steps flown")
    ax.set_ylabel("relative to pid_lr on the same episodes")
    ax2 = ax.twinx()
    ax2.plot(x, [h["pitch_rms_deg"] for h in history], "C1-s", ms=3)
    ax2.set_ylabel("pitch RMS (deg)", color="C1")
    ax.set_title("load-relief residual on pid_lr: random search, FlexRocket-v1 severe")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return write_atomic(path, buf.getvalue())


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.load_relief --out OUT``: search and write OUT.zip (module docstring)."""
    d = ARSConfig()
    ap = argparse.ArgumentParser(
        prog="python -m agents.load_relief", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", required=True, help="OUT: writes OUT.zip and its companions")
    for f in ("iterations", "n_delta", "n_top", "n_seeds", "seed"):
        ap.add_argument(f"--{f.replace('_', '-')}", type=int, default=getattr(d, f))
    floats = ("delta_std", "learning_rate", "pitch_free_deg", "w_pitch", "w_fail")
    floats += ("q_weight", "load_weight")
    for f in floats:
        ap.add_argument(f"--{f.replace('_', '-')}", type=float, default=getattr(d, f))
    ap.add_argument("--init", default=None, help="a saved policy .zip to start from")
    ap.add_argument("--force", action="store_true", help="replace an existing OUT.zip")
    a = ap.parse_args(argv)
    out = Path(a.out).with_suffix("")
    if out.with_suffix(".zip").exists() and not a.force:
        print(f"load_relief: error: --out {out}.zip exists (pass --force)", file=sys.stderr)
        return 2
    try:
        cfg = ARSConfig(
            **{
                f: getattr(a, f)
                for f in (
                    "iterations",
                    "n_delta",
                    "n_top",
                    "n_seeds",
                    "seed",
                    "delta_std",
                    "learning_rate",
                    "pitch_free_deg",
                    "w_pitch",
                    "w_fail",
                    "q_weight",
                    "load_weight",
                    "init",
                )
            }
        )
    except ConfigError as e:
        print(f"load_relief: error: {e}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    cmd = shlex.join(
        ["python", "-m", "agents.load_relief", *(sys.argv[1:] if argv is None else argv)]
    )
    theta, stats, history = search(cfg, log=lambda m: print(m, file=sys.stderr))
    print(save_policy(theta, stats, cfg, history, out, cmd))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
