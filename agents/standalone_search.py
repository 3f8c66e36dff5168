"""Improving a linear stand-alone autopilot on the PID's targets by random search.

The policy is the linear student of :mod:`agents.distillation` (``--fit lstsq``, an SB3 PPO
``MlpPolicy`` with ``net_arch=[]``): ``a = clip(w . z + b, -1, 1)`` over the normalised
input ``z`` of ``SB3Controller`` (stacked frames, its own last actions, the frames times the
newest burn-fraction entry), the env's torque action directly, no PID inside.  Fitted to the
PID it is the PID's filter as an ARX law; this search then moves it on issue 17's targets.

Search: augmented random search (:func:`agents.ars.ars_step`) with paired episodes: each
iteration draws ``n_delta`` directions, flies ``theta +- std d`` on the same ``n_seeds`` new
dispersed episodes (seeds ``seed + (iteration + 1) n_seeds + j``, from 11,000,000 by
default: neither the distillation's nor the evaluation's) and the PID on them too, and steps
along the ``n_top`` best.  A direction is drawn in the *output* metric of the PID's own
flights: ``d = G^-1/2 u`` with ``G`` the (ridged) second moment of the inputs there and ``u``
standard normal, so every direction changes the action by about the same RMS on those
flights (``delta_std`` times the PID's action RMS in all), whatever the conditioning of the
ARX inputs (consecutive frames are nearly collinear).

The score of a candidate is the target itself, on its episodes relative to the PID's on the
same: ``R = -mean pitch RMS / PID's - w_bend max(0, mean peak root moment / PID's -
bend_cap) - w_fail (1 - success rate)``.

The result is written like the distilled student (``OUT.zip``, ``OUT_vecnormalize.npz``,
``OUT_config.yaml`` with the input options, ``OUT_search.json``,
``OUT_learning_curve.png``), so ``flexrocket evaluate --controller OUT.zip`` flies it.  The
command: ``python -m agents.standalone_search --init STUDENT.zip --out OUT``.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import yaml
from numpy.typing import NDArray

from flexrocket_env import ENV_ID
from flexrocket_env.atomic import write_atomic
from flexrocket_env.config import ConfigError

from .ars import ars_step, check_search
from .controllers.registry import make_controller
from .controllers.residual_env import normalize_obs
from .controllers.sb3 import SB3Controller, linear_ppo, product_index, save_policy_files
from .distillation import FrameStack, student_inputs
from .evaluation import episode_results

__all__ = ["LinearARX", "SearchConfig", "load_linear", "main", "save_linear", "search"]

ENV_KWARGS = {"action_mode": "torque", "dispersion": "dispersed"}


@dataclass(frozen=True)
class SearchConfig:
    """Settings of :func:`search` (every field checked in ``__post_init__``)."""

    #: the linear student to start from (``python -m agents.distillation --fit lstsq``)
    init: str = ""
    iterations: int = 12
    n_delta: int = 8
    n_top: int = 4
    n_seeds: int = 16
    #: RMS change of the action on the PID's flights of a whole direction, relative to the
    #: PID's action RMS there
    delta_std: float = 0.05
    #: step size in units of the perturbation (``theta += lr std ars_step``)
    learning_rate: float = 0.5
    seed: int = 11_000_000
    #: mean peak root moment relative to the PID's above which the score prices it
    bend_cap: float = 1.05
    w_bend: float = 20.0
    w_fail: float = 5.0
    #: ridge of G, relative to its mean eigenvalue
    ridge: float = 1e-6
    #: the ``sensors`` entries whose weights (every frame's, and their products') the search
    #: moves; the rest (the other entries, the action history: the ARX law's poles) stay
    #: as fitted.  Empty: every parameter.
    channels: tuple[str, ...] = ("pitch_error_measured",)

    def __post_init__(self) -> None:
        check_search(
            self,
            numbers=(
                ("delta_std", 0.0, 10.0),
                ("learning_rate", 0.0, 10.0),
                ("bend_cap", 0.0, 10.0),
                ("ridge", 0.0, 1.0),
            ),
            weights=("w_bend", "w_fail"),
        )
        object.__setattr__(self, "channels", tuple(self.channels))
        for c in self.channels:
            product_index(c)  # a sensors entry, or a ConfigError naming the field
        if not isinstance(self.init, str) or not Path(self.init).is_file():
            raise ConfigError(f"init: must be the path of a linear student .zip, got {self.init!r}")


@dataclass(frozen=True)
class Inputs:
    """The input options of a linear student's config (``SB3Controller``'s)."""

    frame_stack: int
    action_stack: int
    frame_padding: str
    frame_products: str | None


class LinearARX:
    """``n`` rows of linear stand-alone policies over ``SB3Controller``'s input: row i flies
    ``theta[i]`` (weights on the normalised input, then the bias), float64 (the deployed
    SB3 policy computes the same in float32)."""

    def __init__(
        self, theta: NDArray[np.float64], stats: Mapping[str, Any], inputs: Inputs, d: int = 11
    ) -> None:
        self.theta = np.asarray(theta, dtype=np.float64)
        self.n = int(self.theta.shape[0])
        self.stats, self.inputs = stats, inputs
        self.frames = FrameStack(self.n, inputs.frame_stack, d, inputs.frame_padding)
        self.actions = FrameStack(self.n, inputs.action_stack, 1) if inputs.action_stack else None
        self.products = product_index(inputs.frame_products)
        self.record: list[NDArray[np.float32]] | None = None  # inputs seen, when a list

    def reset(self, mask: NDArray[np.bool_] | None = None) -> None:
        self.frames.reset(mask)
        if self.actions is not None:
            self.actions.reset(mask)

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        x = student_inputs(self.frames, self.actions, obs, self.products)
        if self.record is not None:
            self.record.append(x)
        z = normalize_obs(x, self.stats).astype(np.float64)
        a = np.clip(np.sum(self.theta[:, :-1] * z, axis=1) + self.theta[:, -1], -1.0, 1.0)
        a = a.astype(np.float32).reshape(-1, 1)
        if self.actions is not None:
            self.actions.push(a)
        return a


def load_linear(path: str | Path) -> tuple[NDArray[np.float64], dict[str, Any], Inputs]:
    """(parameters, statistics, input options) of a linear stand-alone policy (no pickle)."""
    ctrl = SB3Controller.load(path)
    head = ctrl.model.policy.action_net
    if ctrl.obs_stats is None or head.weight.shape[0] != 1 or ctrl.model.policy.net_arch:
        raise ConfigError(f"init: {path}: not a linear stand-alone policy (net_arch: [])")
    if ctrl.pid is not None:
        raise ConfigError(f"init: {path}: a residual policy, not a stand-alone one")
    w = head.weight.detach().numpy().astype(np.float64)[0]
    b = head.bias.detach().numpy().astype(np.float64)
    inputs = Inputs(ctrl.frame_stack, ctrl.action_stack, ctrl.frame_padding, ctrl.frame_products)
    return np.concatenate([w, b]), dict(ctrl.obs_stats), inputs


def _venv(n: int) -> Any:
    return gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **ENV_KWARGS)


def _fly(ctrl: Any, seeds: Sequence[int]) -> list[Any]:
    venv = _venv(len(seeds))
    try:
        return episode_results(venv, ctrl, list(seeds))
    finally:
        venv.close()


def _pid(seeds: Sequence[int]) -> list[Any]:
    ctrl, _, _ = make_controller("pid", ENV_KWARGS, {}, n=len(seeds))
    return _fly(ctrl, seeds)


def _means(eps: Sequence[Any]) -> tuple[float, float, float]:
    """(mean pitch RMS, mean peak root moment / limit, success rate) of episodes."""
    return (
        float(np.mean([e.pitch_rms_deg for e in eps])),
        float(np.mean([e.max_bending_frac for e in eps])),
        float(np.mean([e.success for e in eps])),
    )


def _score(cfg: SearchConfig, eps: Sequence[Any], ref: tuple[float, float, float]) -> float:
    rms, bend, ok = _means(eps)
    over = max(0.0, bend / ref[1] - cfg.bend_cap)
    return -rms / ref[0] - cfg.w_bend * over - cfg.w_fail * (1.0 - ok)


def search_mask(inputs: Inputs, channels: Sequence[str], d: int = 11) -> NDArray[np.bool_]:
    """The parameters (weights, then the bias) the search moves: every frame's weight of the
    ``channels`` entries and of their products (all parameters when ``channels`` is empty)."""
    k, j = inputs.frame_stack, inputs.action_stack
    p = k * d * (2 if inputs.frame_products else 1) + j + 1
    if not channels:
        return np.ones(p, dtype=bool)
    mask = np.zeros(p, dtype=bool)
    for name in channels:
        c = product_index(name)
        assert c is not None
        for i in range(k):
            mask[i * d + c] = True
            if inputs.frame_products:
                mask[k * d + j + i * d + c] = True
    return mask


def trajectory_inputs(
    z: NDArray[np.float64],
    theta: NDArray[np.float64],
    stats: Mapping[str, Any],
    inputs: Inputs,
) -> NDArray[np.float64]:
    """The inputs ``z`` (T, n, q) of n flights filtered along time by the policy's own action
    recursion ``1 / (1 - sum_L c_L q^-L)`` (``c_L`` its weight on the action L steps back):
    a weight change ``dw`` changes the policy's action *trajectory* on those inputs by
    ``filtered z . dw`` (its poles, the integrator among them, carry a one-step change on),
    so the second moment of these, not of ``z``, is the metric of a direction."""
    from scipy.signal import lfilter

    j = inputs.action_stack
    if not j:
        return z
    at = inputs.frame_stack * 11  # the actions follow the frames
    scale = np.sqrt(np.asarray(stats["var"])[at : at + j] + stats["epsilon"])
    c = theta[at : at + j] / scale  # oldest first: lag j .. 1
    den = np.concatenate([[1.0], -c[::-1]])
    return lfilter([1.0], den, z, axis=0)


def search(
    cfg: SearchConfig, log: Callable[[str], None] = print
) -> tuple[NDArray[np.float64], dict[str, Any], Inputs, list[dict[str, Any]]]:
    """(parameters, statistics, input options, per-iteration log) by ARS from ``cfg.init``."""
    rng = np.random.default_rng(cfg.seed)
    theta, stats, inputs = load_linear(cfg.init)
    p = theta.size
    val_seeds = [cfg.seed + j for j in range(cfg.n_seeds)]
    # the output metric: the inputs' second moment on the PID's flights of the val seeds
    # (the current policy's inputs there; its actions follow the PID's closely)
    probe = LinearARX(theta[None].repeat(len(val_seeds), 0), stats, inputs)
    probe.record = []
    _fly(probe, val_seeds)
    z = normalize_obs(np.stack(probe.record), stats).astype(np.float64)  # (T, n, p - 1)
    z = np.concatenate([z, np.ones(z.shape[:2] + (1,))], axis=2)
    a_rms = float(np.sqrt(np.mean((z @ theta) ** 2)))
    mask = search_mask(inputs, cfg.channels)
    if mask.size != p:
        raise ConfigError(f"init: {cfg.init}: {p} parameters, its input options give {mask.size}")
    zs = trajectory_inputs(z[:, :, mask], theta, stats, inputs)
    zs = zs.reshape(-1, zs.shape[-1])
    g = zs.T @ zs / len(zs)
    g[np.diag_indices_from(g)] += cfg.ridge * np.trace(g) / len(g)
    ev, evec = np.linalg.eigh(g)
    g_isqrt = np.zeros((len(g), p))
    g_isqrt[:, mask] = (evec / np.sqrt(ev)) @ evec.T  # G^-1/2 on the searched parameters
    std = cfg.delta_std * a_rms / math.sqrt(len(g))
    ref_val = _means(_pid(val_seeds))
    history: list[dict[str, Any]] = []
    for it in range(cfg.iterations):
        t0, c0 = time.perf_counter(), time.process_time()
        seeds = [cfg.seed + (it + 1) * cfg.n_seeds + j for j in range(cfg.n_seeds)]
        deltas = rng.standard_normal((cfg.n_delta, len(g_isqrt))) @ g_isqrt
        cands = np.concatenate([theta + std * deltas, theta - std * deltas])
        rows = np.concatenate(
            [np.repeat(cands, cfg.n_seeds, axis=0), np.repeat(theta[None], cfg.n_seeds, axis=0)]
        )
        eps_all = _fly(LinearARX(rows, stats, inputs), seeds * len(cands) + val_seeds)
        ref = _means(_pid(seeds))
        score = np.array(
            [
                _score(cfg, eps_all[i * cfg.n_seeds : (i + 1) * cfg.n_seeds], ref)
                for i in range(len(cands))
            ]
        )
        rp, rm = score[: cfg.n_delta], score[cfg.n_delta :]
        val = eps_all[-cfg.n_seeds :]
        rms, bend, ok = _means(val)
        entry = {
            "iteration": it,
            "env_steps": int(round(sum(e.t_end_s for e in eps_all) * 50)),
            "best_score": float(np.max(score)),
            "val_score": _score(cfg, val, ref_val),
            "val_pitch_rms_rel": rms / ref_val[0],
            "val_bending_rel": bend / ref_val[1],
            "success_rate": ok,
            "pitch_rms_deg": rms,
            "mean_bending_frac": bend,
            "pid_pitch_rms_deg": ref_val[0],
            "pid_mean_bending_frac": ref_val[1],
            "theta": [float(v) for v in theta],
            "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0,
        }
        history.append(entry)
        log(json.dumps({k: v for k, v in entry.items() if k != "theta"}))
        theta = theta + cfg.learning_rate * std * ars_step(rp, rm, deltas, cfg.n_top)
    return theta, stats, inputs, history


def save_linear(
    theta: NDArray[np.float64],
    stats: Mapping[str, Any],
    inputs: Inputs,
    cfg: SearchConfig,
    history: Sequence[Mapping[str, Any]],
    out: str | Path,
    command: str | None = None,
) -> Path:
    """``OUT.zip`` (SB3 PPO, ``net_arch=[]``, no pickled entry), ``OUT_vecnormalize.npz``,
    ``OUT_config.yaml`` (the input options), ``OUT_search.json``, ``OUT_learning_curve.png``."""

    env = gym.make(ENV_ID, **ENV_KWARGS)
    box = gym.spaces.Box(-np.inf, np.inf, (theta.size - 1,), np.float32)
    model = linear_ppo(theta, box, env.action_space)
    env.close()
    out = save_policy_files(model, out, stats)
    init = Path(cfg.init)
    init_cfg = yaml.safe_load(init.with_name(init.stem + "_config.yaml").read_text())
    config = {
        "algo": "ppo",
        "env_id": ENV_ID,
        "seed": cfg.seed,
        "env_kwargs": dict(ENV_KWARGS),
        "hyperparams": {
            "policy": "MlpPolicy",
            **asdict(inputs),
            "normalize": {"norm_obs": True, "norm_reward": False},
            "policy_kwargs": {"net_arch": []},
            "env_kwargs": dict(ENV_KWARGS),
            "distillation": (init_cfg.get("hyperparams") or {}).get("distillation"),
            "search": {"method": "ars", **asdict(cfg)},
        },
        "commands": [*(init_cfg.get("commands") or []), command or shlex.join(sys.argv)],
    }
    write_atomic(out.parent / f"{out.name}_config.yaml", yaml.safe_dump(config, sort_keys=False))
    write_atomic(out.parent / f"{out.name}_search.json", json.dumps(list(history), indent=1))
    try:
        plot_search(history, out.parent / f"{out.name}_learning_curve.png")
    except ImportError:  # matplotlib is optional
        pass
    return out.with_suffix(".zip")


def plot_search(history: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """PNG of the search: the current policy's mean pitch RMS and mean peak root moment on
    the fixed reference episodes, relative to the PID's on the same, against env steps."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    x = np.cumsum([h["env_steps"] for h in history])
    ax.plot(x, [h["val_pitch_rms_rel"] for h in history], "C0-o", ms=3, label="pitch RMS / PID's")
    ax.plot(
        x, [h["val_bending_rel"] for h in history], "C2-s", ms=3, label="peak root moment / PID's"
    )
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.axhline(1.1, color="C3", lw=0.8, ls="--", label="bending cap (1.1 x PID)")
    ax.set_xlabel("env steps flown by the search")
    ax.set_ylabel("mean over the reference episodes, / PID's")
    ax.set_title("stand-alone linear autopilot: random search from the PID's ARX fit")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return write_atomic(path, buf.getvalue())


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.standalone_search --init STUDENT.zip --out OUT`` (module docstring)."""
    d = {f.name: f.default for f in fields(SearchConfig)}
    ap = argparse.ArgumentParser(
        prog="python -m agents.standalone_search", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", required=True, help="OUT: writes OUT.zip and its companions")
    ap.add_argument("--init", required=True, help="a linear student .zip (agents.distillation)")
    ints = ("iterations", "n_delta", "n_top", "n_seeds", "seed")
    floats = ("delta_std", "learning_rate", "bend_cap", "w_bend", "w_fail", "ridge")
    for f in ints:
        ap.add_argument(f"--{f.replace('_', '-')}", type=int, default=d[f])
    for f in floats:
        ap.add_argument(f"--{f.replace('_', '-')}", type=float, default=d[f])
    ap.add_argument(
        "--channels", nargs="*", default=list(d["channels"]), help="sensors entries searched"
    )
    ap.add_argument("--force", action="store_true", help="replace an existing OUT.zip")
    a = ap.parse_args(argv)
    out = Path(a.out).with_suffix("")
    if out.with_suffix(".zip").exists() and not a.force:
        print(f"standalone_search: error: --out {out}.zip exists (pass --force)", file=sys.stderr)
        return 2
    try:
        cfg = SearchConfig(
            init=a.init, channels=tuple(a.channels), **{f: getattr(a, f) for f in ints + floats}
        )
    except ConfigError as e:
        print(f"standalone_search: error: {e}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    cmd = shlex.join(
        ["python", "-m", "agents.standalone_search", *(sys.argv[1:] if argv is None else argv)]
    )
    theta, stats, inputs, history = search(cfg, log=lambda m: print(m, file=sys.stderr))
    print(save_linear(theta, stats, inputs, cfg, history, out, cmd))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
