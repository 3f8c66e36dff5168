"""A stand-alone learned autopilot: DAgger distillation of a teacher into a stacked-frame MLP.

The teacher is any controller (by default the shipped residual policy with its PID,
``agents/pretrained/flexrocket_v0_torque.zip``); the student is an SB3 PPO ``MlpPolicy``
(torch) whose input is the last ``frame_stack`` raw ``sensors`` observations (oldest first,
zeros before an episode's first), normalised with frozen statistics, and whose output is the
env's torque action directly: no PID and no filter outside the network.  The memory the PID
keeps in its integrator and bending filters the student must read from the stacked frames.

DAgger (Ross, Gordon and Bagnell 2011): round 0 is flown by the teacher; in every later
round the student flies and the teacher, run alongside on the same observations (its PID
state follows them), labels every step; the student is refit on all rounds' data (MSE on
the action, divided by the teacher actions' variance: the PID's torques are a few thousandths
of full scale).  Each round flies ``n_envs`` whole dispersed episodes from seeds of its own
(``seed + round * n_envs + i``), so evaluation seeds outside that range were never seen.

The model is saved as a plain SB3 PPO ``.zip`` without pickled entries
(:func:`agents.controllers.sb3.write_safe_model`), the statistics as ``.npz`` and the config
(``frame_stack``, ``normalize``, ``policy_kwargs``, env kwargs, the command) as YAML, so
:class:`agents.controllers.sb3.SB3Controller` flies it (``flexrocket evaluate --controller
FILE.zip``).  The command: ``python -m agents.distillation --out OUT`` (:func:`main`).
"""

from __future__ import annotations

import argparse
import json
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

from flexrocket_env import ENV_ID
from flexrocket_env.atomic import write_atomic
from flexrocket_env.config import ConfigError

from .controllers.registry import make_controller
from .controllers.residual_env import combine, normalize_obs
from .controllers.sb3 import (
    FRAME_PADDINGS,
    SB3Controller,
    SpacesEnv,
    product_index,
    save_policy_files,
)

__all__ = [
    "TEACHERS",
    "DistillConfig",
    "FrameStack",
    "batched_teacher",
    "distill",
    "plot_rounds",
    "save_student",
]


#: registered controllers that can teach (the rest of the teachers are SB3 model paths)
TEACHERS = ("pid",)
#: how the student is fitted to the labels: ``adam`` (minibatch MSE, any ``net_arch``) or
#: ``lstsq`` (a linear student, ``net_arch=()``: ridge least squares, solved exactly)
FITS = ("adam", "lstsq")


@dataclass(frozen=True)
class DistillConfig:
    """Settings of :func:`distill` (every field checked in ``__post_init__``)."""

    teacher: str = "agents/pretrained/flexrocket_v0_torque.zip"
    frame_stack: int = 16
    net_arch: tuple[int, ...] = (128, 128)
    rounds: int = 6
    n_envs: int = 32
    epochs: int = 8
    batch_size: int = 1024
    learning_rate: float = 1e-3
    seed: int = 10_000_000
    dispersion: str = "dispersed"
    #: share of the rockets of round r >= 1 flown by the teacher: beta ** r (DAgger's mixture;
    #: 0: the student flies every rocket after round 0, the shipped recipe)
    beta: float = 0.0
    #: learning rate of round r: learning_rate * lr_decay ** r
    lr_decay: float = 1.0
    #: the student's own last ``action_stack`` actions as inputs too (0: none): an ARX
    #: structure, so a linear filter (the PID's) is representable exactly
    action_stack: int = 0
    #: config (built-in name or YAML) of a registered teacher (``teacher: pid``); None: its own
    teacher_config: str | None = None
    #: the stacked frames before an episode's first observation: ``zeros`` or ``first``
    #: (copies of it; :class:`agents.controllers.sb3.SB3Controller`'s ``frame_padding``)
    frame_padding: str = "zeros"
    #: a ``sensors`` entry: the stacked frames times the newest frame's entry are inputs too
    #: (``frame_products``; ``time_to_burnout_fraction``: a gain schedule is representable)
    frame_products: str | None = None
    fit: str = "adam"
    #: ``lstsq``: the first ``skip_start`` steps of each episode are not fitted (there the
    #: history is padding, which no filter state of the teacher matches)
    skip_start: int = 0
    #: ``lstsq``: ridge weight, times the number of samples, on the normalised inputs
    ridge: float = 1e-12
    #: the normalised inputs are clipped to +-clip_obs (VecNormalize's 10 by default; a
    #: linear filter wants a wider band, or its own inputs are cut in an unusual flight)
    clip_obs: float = 10.0

    def __post_init__(self) -> None:
        for name, lo, hi in (
            ("frame_stack", 1, 64),
            ("rounds", 1, 100),
            ("n_envs", 1, 1024),
            ("epochs", 1, 1000),
            ("batch_size", 16, 1 << 20),
            ("seed", 0, 2**31),
            ("action_stack", 0, 64),
            ("skip_start", 0, 10_000),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ConfigError(f"{name}: must be a whole number in [{lo}, {hi}], got {v!r}")
        if any(
            isinstance(u, bool) or not isinstance(u, int) or not 1 <= u <= 4096
            for u in self.net_arch
        ):
            raise ConfigError(
                f"net_arch: must be layer widths in [1, 4096] (none: linear), got {self.net_arch}"
            )
        if self.fit not in FITS:
            raise ConfigError(f"fit: must be one of {list(FITS)}, got {self.fit!r}")
        if self.fit == "lstsq" and self.net_arch:
            raise ConfigError(
                f"net_arch: the lstsq fit is linear (net_arch: []), got {self.net_arch}"
            )
        if self.frame_padding not in FRAME_PADDINGS:
            raise ConfigError(
                f"frame_padding: must be one of {list(FRAME_PADDINGS)}, got {self.frame_padding!r}"
            )
        product_index(self.frame_products)
        for name, lo, hi in (("ridge", 0.0, 1.0), ("clip_obs", 1.0, 1e6)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
                raise ConfigError(f"{name}: must be a number in [{lo}, {hi}], got {v!r}")
        for name in ("beta", "lr_decay"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v <= 1.0:
                raise ConfigError(f"{name}: must be a number in [0, 1], got {v!r}")
        if not 0.0 < self.learning_rate <= 1.0:
            raise ConfigError(f"learning_rate: must be in (0, 1], got {self.learning_rate!r}")
        if not isinstance(self.teacher, str) or not (
            self.teacher in TEACHERS or self.teacher.endswith(".zip") or Path(self.teacher).is_dir()
        ):
            raise ConfigError(
                f"teacher: must be one of {list(TEACHERS)} or an SB3 model (.zip or run "
                f"directory), got {self.teacher!r}"
            )
        if self.teacher_config is not None and self.teacher not in TEACHERS:
            raise ConfigError(f"teacher_config: only with teacher {list(TEACHERS)}")
        if self.dispersion not in ("off", "nominal", "dispersed"):
            raise ConfigError(
                f"dispersion: must be off, nominal or dispersed, got {self.dispersion!r}"
            )


class FrameStack:
    """The last ``k`` observations of each of ``n`` rows, oldest first, zeros (``padding``
    ``zeros``) or copies of the first (``first``) before the first (as
    :class:`agents.controllers.sb3.SB3Controller` stacks them in flight)."""

    def __init__(self, n: int, k: int, d: int, padding: str = "zeros") -> None:
        self.buf = np.zeros((n, k, d), dtype=np.float32)
        self.padding = padding
        self.fresh = np.ones(n, dtype=bool)

    def reset(self, rows: NDArray[np.bool_] | None = None) -> None:
        sel = slice(None) if rows is None else rows
        self.buf[sel] = 0.0
        self.fresh[sel] = True

    def push(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        self.buf[:, :-1] = self.buf[:, 1:].copy()
        self.buf[:, -1] = obs
        if self.padding == "first" and self.fresh.any():
            self.buf[self.fresh] = np.asarray(obs, dtype=np.float32)[self.fresh, None, :]
        self.fresh[:] = False
        return self.buf.reshape(self.buf.shape[0], -1).copy()


def student_inputs(
    stack: FrameStack,
    actions: FrameStack | None,
    obs: NDArray[np.float32],
    products: int | None,
) -> NDArray[np.float32]:
    """The student's raw input rows for the newest ``obs`` (pushed onto ``stack``): the
    frames, the last actions (``actions``, before this step's is pushed), the frames times
    the newest observation's entry ``products`` -- the layout of ``SB3Controller``."""
    s = stack.push(obs)
    parts = [s]
    if actions is not None:
        parts.append(actions.buf.reshape(s.shape[0], -1))
    if products is not None:
        o = np.asarray(obs, dtype=np.float32)
        parts.append(s * o[:, products : products + 1])
    return np.concatenate(parts, axis=1) if len(parts) > 1 else s


def batched_teacher(ctrl: SB3Controller) -> Callable[[NDArray[np.float32]], NDArray[np.float32]]:
    """``ctrl.act`` with one batched forward pass (labels need not be bit-identical row by
    row; a flown controller's are): normalise, the policy's mean, the residual's filter, PID."""
    policy = ctrl.model.policy

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        x = obs if ctrl.obs_stats is None else normalize_obs(obs, ctrl.obs_stats)
        with torch.no_grad():
            a = policy._predict(torch.as_tensor(x, dtype=torch.float32), deterministic=True)
        a = np.clip(a.numpy().astype(np.float32), -1.0, 1.0)
        if ctrl.pid is None:
            return a
        r = a[:, 0].astype(np.float64)
        if ctrl.residual_filter is not None:
            r = ctrl.residual_filter(r)
        ctrl.pid.command(obs)
        return combine(ctrl.pid, obs, r, ctrl.residual_scale_rad)

    return act


def _mean(policy: Any, x: torch.Tensor) -> torch.Tensor:
    feats = policy.extract_features(x, policy.pi_features_extractor)
    return policy.action_net(policy.mlp_extractor.forward_actor(feats))


def _fly(
    venv: Any,
    teacher: Any,
    label: Callable[[NDArray[np.float32]], NDArray[np.float32]],
    student: Callable[[NDArray[np.float32]], NDArray[np.float32]] | None,
    stack: FrameStack,
    seeds: Sequence[int],
    by_teacher: NDArray[np.bool_] | None = None,
    actions: FrameStack | None = None,
    products: int | None = None,
) -> tuple[
    NDArray[np.float32], NDArray[np.float32], NDArray[np.int64], NDArray[np.int64], dict[str, float]
]:
    """One round: whole episodes of every row, flown by ``student`` (None: the teacher;
    ``by_teacher``: rows the teacher flies), labelled by the teacher.  Returns (student
    inputs, labels, each sample's step in its episode, each sample's rocket, flight summary
    of the student's rows, all rows when the teacher flies all).  ``actions``: the last
    actions flown, appended to the stacked observations; ``products``:
    :func:`student_inputs`."""
    obs, _ = venv.reset(seed=list(seeds))
    teacher.reset()
    stack.reset()
    if actions is not None:
        actions.reset()
    alive = np.ones(venv.num_envs, dtype=bool)
    xs, ys, ts, rs = [], [], [], []
    se = n_err = 0.0
    ok = np.zeros(venv.num_envs, dtype=bool)
    step = 0
    while alive.any():
        s = student_inputs(stack, actions, obs, products)
        y = label(obs)
        xs.append(s[alive])
        ys.append(y[alive])
        ts.append(np.full(int(alive.sum()), step, dtype=np.int64))
        rs.append(np.flatnonzero(alive))
        step += 1
        a = y if student is None else student(s)
        if student is not None and by_teacher is not None:
            a = np.where(by_teacher[:, None], y, a)
        if actions is not None:
            actions.push(np.asarray(a, dtype=np.float32))
        obs, _, te, tr, info = venv.step(a)
        e = np.asarray(info["pitch_error_rad"])
        own = alive if (student is None or by_teacher is None) else alive & ~by_teacher
        se += float(np.sum(e[own] ** 2))
        n_err += float(own.sum())
        ended = alive & (te | tr)
        ok |= ended & np.asarray(info.get("is_success", np.zeros_like(te)), dtype=bool)
        alive &= ~(te | tr)
    rows = np.ones_like(ok) if (student is None or by_teacher is None) else ~by_teacher
    summary = {
        "rockets": int(rows.sum()),
        "success_rate": float(ok[rows].mean()) if rows.any() else float("nan"),
        "rms_pitch_error_deg": float(np.degrees(np.sqrt(se / max(n_err, 1.0)))),
    }
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(ts), np.concatenate(rs), summary


def distill(
    cfg: DistillConfig,
    log: Callable[[str], None] = print,
    on_round: Callable[[Any, dict[str, Any], list[dict[str, Any]]], None] | None = None,
) -> tuple[Any, dict[str, Any], list[dict[str, float]]]:
    """(student PPO model, its observation statistics, per-round log) by DAgger.

    ``on_round(model, stats, history)`` is called after every round's fit (to save it)."""
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    env_kwargs = {"action_mode": "torque", "dispersion": cfg.dispersion}
    teacher: Any
    if cfg.teacher in TEACHERS:  # a classical law, batch-first: its act labels
        configs = {} if cfg.teacher_config is None else {cfg.teacher: cfg.teacher_config}
        teacher, _, _ = make_controller(cfg.teacher, env_kwargs, configs, n=cfg.n_envs)
        label = teacher.act
    else:
        teacher = SB3Controller.load(cfg.teacher, n=cfg.n_envs)
        label = batched_teacher(teacher)
    venv = gym.make_vec(
        ENV_ID, num_envs=cfg.n_envs, vectorization_mode="vector_entry_point", **env_kwargs
    )
    d = int(venv.single_observation_space.shape[0])
    k = cfg.frame_stack
    stack = FrameStack(cfg.n_envs, k, d, cfg.frame_padding)
    products = product_index(cfg.frame_products)
    m = int(venv.single_action_space.shape[0])
    actions = FrameStack(cfg.n_envs, cfg.action_stack, m) if cfg.action_stack else None
    act_lo = np.tile(venv.single_action_space.low, cfg.action_stack)
    act_hi = np.tile(venv.single_action_space.high, cfg.action_stack)
    lo = np.concatenate([np.tile(venv.single_observation_space.low, k), act_lo])
    hi = np.concatenate([np.tile(venv.single_observation_space.high, k), act_hi])
    if products is not None:  # the products' bounds: not tracked (the model's space only)
        lo = np.concatenate([lo, np.full(k * d, -np.inf, dtype=np.float32)])
        hi = np.concatenate([hi, np.full(k * d, np.inf, dtype=np.float32)])
    spaces_env = SpacesEnv(gym.spaces.Box(lo, hi, dtype=np.float32), venv.single_action_space)
    from stable_baselines3 import PPO

    model = PPO(
        "MlpPolicy",
        spaces_env,
        policy_kwargs={"net_arch": list(cfg.net_arch), "activation_fn": torch.nn.Tanh},
        seed=cfg.seed,
        device="cpu",
    )
    policy = model.policy
    opt = torch.optim.Adam(
        list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters()),
        lr=cfg.learning_rate,
    )
    stats: dict[str, Any] | None = None
    X: list[NDArray[np.float32]] = []
    Y: list[NDArray[np.float32]] = []
    steps: list[NDArray[np.int64]] = []
    history: list[dict[str, float]] = []

    def student(s: NDArray[np.float32]) -> NDArray[np.float32]:
        assert stats is not None
        with torch.no_grad():
            a = _mean(policy, torch.as_tensor(normalize_obs(s, stats)))
        return np.clip(a.numpy(), -1.0, 1.0).astype(np.float32)

    for r in range(cfg.rounds):
        t0 = time.perf_counter()
        seeds = [cfg.seed + r * cfg.n_envs + i for i in range(cfg.n_envs)]
        by_teacher = np.arange(cfg.n_envs) < round(cfg.beta**r * cfg.n_envs)
        for g in opt.param_groups:
            g["lr"] = cfg.learning_rate * cfg.lr_decay**r
        x, y, t, rocket, flown = _fly(
            venv,
            teacher,
            label,
            None if r == 0 else student,
            stack,
            seeds,
            by_teacher,
            actions,
            products,
        )
        X.append(x)
        Y.append(y)
        steps.append(t)
        if stats is None:  # frozen from the teacher's flights
            var = x.astype(np.float64).var(axis=0)
            stats = {
                "mean": x.astype(np.float64).mean(axis=0),
                "var": np.where(var > 1e-12, var, 1.0),
                "epsilon": 1e-8,
                "clip_obs": float(cfg.clip_obs),
            }
        xa = torch.as_tensor(normalize_obs(np.concatenate(X), stats))
        ya = torch.as_tensor(np.concatenate(Y))
        scale = float(ya.var()) + 1e-12
        n = xa.shape[0]
        curve = None
        if cfg.fit == "lstsq":
            fitted = np.concatenate(steps) >= cfg.skip_start
            if r == 0:
                curve = sample_curve(xa.numpy(), ya.numpy(), fitted, rocket, cfg)
            total = n * _lstsq(policy, xa, ya, fitted, cfg.ridge)
        for _ in range(cfg.epochs if cfg.fit == "adam" else 0):
            perm = torch.as_tensor(rng.permutation(n))
            total = 0.0
            for i in range(0, n, cfg.batch_size):
                idx = perm[i : i + cfg.batch_size]
                loss = ((_mean(policy, xa[idx]) - ya[idx]) ** 2).mean() / scale
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += float(loss) * len(idx)
        entry = {
            "round": r,
            "flown_by": "teacher" if r == 0 else "student",
            "samples": int(n),
            "fit_nmse": total / n,
            **({} if curve is None else {"curve": curve}),
            "wall_s": time.perf_counter() - t0,
            **flown,
        }
        history.append(entry)
        log(json.dumps(entry))
        if on_round is not None and stats is not None:
            on_round(model, stats, history)
    venv.close()
    assert stats is not None
    return model, stats, history


def _solve(z: NDArray[np.float64], t: NDArray[np.float64], ridge: float) -> NDArray[np.float64]:
    """Ridge least squares of ``t`` on ``z`` and a bias column (float64 normal equations)."""
    z = np.concatenate([z, np.ones((len(z), 1))], axis=1)
    g = z.T @ z
    g[np.diag_indices_from(g)] += ridge * len(z)
    return np.linalg.solve(g, z.T @ t)


def sample_curve(
    x: NDArray[np.float32],
    y: NDArray[np.float32],
    fitted: NDArray[np.bool_],
    rocket: NDArray[np.int64],
    cfg: DistillConfig,
) -> list[dict[str, float]]:
    """The ``lstsq`` learning curve: the fit on the first m teacher episodes (m = 1, 2, 4,
    ... up to three quarters of them) and its normalised error on the last quarter, held
    out (the shipped fit uses them all)."""
    held = cfg.n_envs - max(1, cfg.n_envs // 4)
    test = fitted & (rocket >= held)
    zt, tt = x[test].astype(np.float64), y[test].astype(np.float64)
    out, m = [], 1
    while m <= held:
        rows = fitted & (rocket < m)
        w = _solve(x[rows].astype(np.float64), y[rows].astype(np.float64), cfg.ridge)
        err = zt @ w[:-1] + w[-1] - tt
        out.append({"episodes": m, "heldout_nmse": float(np.mean(err**2) / (tt.var() + 1e-30))})
        m = m * 2 if m * 2 <= held or m == held else held
    return out


def _lstsq(
    policy: Any, x: torch.Tensor, y: torch.Tensor, rows: NDArray[np.bool_], ridge: float
) -> float:
    """Set the linear student's action head (``net_arch=[]``) to the ridge least-squares fit
    of ``y`` on the normalised inputs ``x`` over ``rows`` (float64 normal equations); returns
    the fit's MSE over ``rows`` divided by the labels' variance."""
    t = y.numpy()[rows].astype(np.float64)
    w = _solve(x.numpy()[rows].astype(np.float64), t, ridge)
    head = policy.action_net
    with torch.no_grad():
        head.weight.copy_(torch.as_tensor(w[:-1].T, dtype=torch.float32))
        head.bias.copy_(torch.as_tensor(w[-1], dtype=torch.float32))
        pred = _mean(policy, x[torch.as_tensor(rows)]).numpy().astype(np.float64)
    return float(np.mean((pred - t) ** 2) / (t.var() + 1e-30))


def save_student(
    model: Any,
    stats: Mapping[str, Any],
    cfg: DistillConfig,
    history: Sequence[Mapping[str, Any]],
    out: str | Path,
    command: str | None = None,
) -> Path:
    """``OUT.zip`` (SB3 PPO, no pickled entry), ``OUT_vecnormalize.npz``, ``OUT_config.yaml``
    (what :class:`~agents.controllers.sb3.SB3Controller` reads) and ``OUT_distill.json``."""
    out = save_policy_files(model, out, stats)
    env_kwargs = {"action_mode": "torque", "dispersion": cfg.dispersion}
    config = {
        "algo": "ppo",
        "env_id": ENV_ID,
        "seed": cfg.seed,
        "env_kwargs": env_kwargs,
        "hyperparams": {
            "policy": "MlpPolicy",
            "frame_stack": cfg.frame_stack,
            "action_stack": cfg.action_stack,
            "frame_padding": cfg.frame_padding,
            "frame_products": cfg.frame_products,
            "normalize": {"norm_obs": True, "norm_reward": False},
            "policy_kwargs": {"net_arch": list(cfg.net_arch), "activation_fn": "tanh"},
            "env_kwargs": env_kwargs,
            "distillation": {**asdict(cfg), "net_arch": list(cfg.net_arch)},
        },
        "commands": [command or shlex.join([sys.executable, *sys.argv])],
    }
    write_atomic(out.parent / f"{out.name}_config.yaml", yaml.safe_dump(config, sort_keys=False))
    write_atomic(out.parent / f"{out.name}_distill.json", json.dumps(list(history), indent=1))
    try:
        who = cfg.teacher if cfg.teacher_config is None else Path(cfg.teacher_config).name
        plot_rounds(history, out.parent / f"{out.name}_learning_curve.png", who)
    except ImportError:  # matplotlib is optional
        pass
    return out.with_suffix(".zip")


def plot_rounds(
    history: Sequence[Mapping[str, Any]], path: str | Path, teacher: str = "the teacher"
) -> Path:
    """PNG of the DAgger rounds: success rate and pitch RMS of each round's flights (the
    student's rockets; round 0: the teacher) against the labelled samples so far."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    curve = history[0].get("curve") if history else None
    if curve:  # a least-squares fit: its held-out error against the teacher episodes fitted
        ax.loglog([c["episodes"] for c in curve], [c["heldout_nmse"] for c in curve], "C0-o", ms=4)
        ax.set_xlabel("teacher episodes fitted")
        ax.set_ylabel("normalised error on held-out teacher episodes")
        ax.set_title(f"stand-alone linear policy: least-squares fit of {teacher}")
        ax.grid(True, which="both", lw=0.3)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        return write_atomic(path, buf.getvalue())
    x = [h["round"] for h in history]
    ax.semilogy(x, [h["rms_pitch_error_deg"] for h in history], "C0-o", label="pitch RMS (deg)")
    ax.set_xlabel("DAgger round (0: the teacher flies)")
    ax.set_ylabel("pitch RMS of the round's flights (deg)")
    ax2 = ax.twinx()
    ax2.plot(x, [h["success_rate"] for h in history], "C1-s", label="success rate")
    ax2.set_ylabel("success rate", color="C1")
    ax2.set_ylim(-0.05, 1.05)
    ax.set_title(f"stand-alone policy: DAgger from {teacher}")
    ax.legend(loc="upper right")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return write_atomic(path, buf.getvalue())


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.distillation``: distil into OUT.zip (the shipped recipe by default)."""
    d = DistillConfig()
    ap = argparse.ArgumentParser(
        prog="python -m agents.distillation", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--out", required=True, help="OUT: writes OUT.zip and its companions")
    ap.add_argument("--teacher", default=d.teacher)
    ap.add_argument("--frame-stack", type=int, default=d.frame_stack)
    ap.add_argument(
        "--net-arch", type=int, nargs="*", default=list(d.net_arch), help="none: linear"
    )
    ap.add_argument("--rounds", type=int, default=d.rounds)
    ap.add_argument("--n-envs", type=int, default=d.n_envs)
    ap.add_argument("--epochs", type=int, default=d.epochs)
    ap.add_argument("--batch-size", type=int, default=d.batch_size)
    ap.add_argument("--learning-rate", type=float, default=d.learning_rate)
    ap.add_argument("--seed", type=int, default=d.seed)
    ap.add_argument("--beta", type=float, default=d.beta)
    ap.add_argument("--lr-decay", type=float, default=d.lr_decay)
    ap.add_argument("--action-stack", type=int, default=d.action_stack)
    ap.add_argument("--teacher-config", default=d.teacher_config)
    ap.add_argument("--frame-padding", default=d.frame_padding, choices=FRAME_PADDINGS)
    ap.add_argument("--frame-products", default=d.frame_products)
    ap.add_argument("--fit", default=d.fit, choices=FITS)
    ap.add_argument("--skip-start", type=int, default=d.skip_start)
    ap.add_argument("--ridge", type=float, default=d.ridge)
    ap.add_argument("--clip-obs", type=float, default=d.clip_obs)
    ap.add_argument("--force", action="store_true", help="replace an existing OUT.zip")
    a = ap.parse_args(argv)
    out = Path(a.out).with_suffix("")
    if out.with_suffix(".zip").exists() and not a.force:
        print(f"distill: error: --out {out}.zip exists (pass --force)", file=sys.stderr)
        return 2
    try:
        cfg = DistillConfig(
            teacher=a.teacher,
            frame_stack=a.frame_stack,
            net_arch=tuple(a.net_arch),
            rounds=a.rounds,
            n_envs=a.n_envs,
            epochs=a.epochs,
            batch_size=a.batch_size,
            learning_rate=a.learning_rate,
            seed=a.seed,
            beta=a.beta,
            lr_decay=a.lr_decay,
            action_stack=a.action_stack,
            teacher_config=a.teacher_config,
            frame_padding=a.frame_padding,
            frame_products=a.frame_products,
            fit=a.fit,
            skip_start=a.skip_start,
            ridge=a.ridge,
            clip_obs=a.clip_obs,
        )
    except ConfigError as e:
        print(f"distill: error: {e}", file=sys.stderr)
        return 2
    torch.set_num_threads(1)
    cmd = shlex.join(
        ["python", "-m", "agents.distillation", *(sys.argv[1:] if argv is None else argv)]
    )

    def save(model, stats, history):  # after every round: an interrupted run keeps its best
        save_student(model, stats, cfg, history, out, cmd)

    distill(cfg, log=lambda m: print(m, file=sys.stderr), on_round=save)
    print(out.with_suffix(".zip"))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
