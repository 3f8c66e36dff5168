"""Evaluating controllers on seeded episodes of ``FlexRocket-v0``: metrics, tables, plots.

The library behind ``flexrocket evaluate`` (``scripts/evaluate.py``) and the Monte Carlo
campaigns (:mod:`agents.montecarlo`).  Episode k uses ``seed = S + k`` for every controller,
so all controllers meet the same winds, gusts, dispersions and sensor noise.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexrocket_env.atomic import write_atomic

__all__ = [
    "EpisodeResult",
    "Summary",
    "episode_figure",
    "evaluate",
    "make_controller",
    "run_episode",
    "table_md",
    "table_text",
    "write_results",
]

ENV_ID = "flexrocket/FlexRocket-v0"
ENV_ID_3D = "flexrocket/FlexRocket3D-v0"
ENV_IDS = (ENV_ID, ENV_ID_3D)
SUMMARY_COLUMNS = (
    "controller",
    "episodes",
    "success_rate",
    "pitch_rms_deg",
    "attitude_rms_deg",
    "max_qalpha_Pa_rad",
    "max_bending_frac",
    "mean_bending_frac",
    "max_gimbal_deg",
    "max_gimbal_rate_degps",
    "mean_return",
    "failures",
)


@dataclass
class EpisodeResult:
    """Metrics of one episode (SI unless the name says otherwise)."""

    seed: int
    success: bool
    reason: str
    t_end_s: float
    pitch_rms_deg: float
    max_qalpha_Pa_rad: float
    max_bending_frac: float
    max_gimbal_deg: float
    max_gimbal_rate_degps: float
    ret: float
    trace: dict[str, np.ndarray] | None = None
    attitude_rms_deg: float = float("nan")  # pitch and yaw (3-D); = pitch_rms_deg in the plane


@dataclass
class Summary:
    """One controller over all episodes."""

    controller: str
    episodes: list[EpisodeResult]
    config: dict[str, Any] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        """The summary.csv row (first columns: controller, episodes, success_rate)."""
        e = self.episodes
        fails = Counter(r.reason for r in e if not r.success)
        return {
            "controller": self.controller,
            "episodes": len(e),
            "success_rate": sum(r.success for r in e) / len(e),
            "pitch_rms_deg": float(np.mean([r.pitch_rms_deg for r in e])),
            "attitude_rms_deg": float(np.mean([r.attitude_rms_deg for r in e])),
            "max_qalpha_Pa_rad": max(r.max_qalpha_Pa_rad for r in e),
            "max_bending_frac": max(r.max_bending_frac for r in e),
            "mean_bending_frac": float(np.mean([r.max_bending_frac for r in e])),
            "max_gimbal_deg": max(r.max_gimbal_deg for r in e),
            "max_gimbal_rate_degps": max(r.max_gimbal_rate_degps for r in e),
            "mean_return": float(np.mean([r.ret for r in e])),
            "failures": ";".join(f"{k}:{v}" for k, v in sorted(fails.items())),
        }


def _is_model_path(name: str) -> bool:
    return name.endswith(".zip") or Path(name).is_dir()


def make_controller(
    name: str, env_kwargs: dict[str, Any], configs: dict[str, str], env_id: str = ENV_ID
) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    """(controller, env kwargs it needs, its resolved config) for a controller name or path,
    for the env ``env_id`` (:data:`ENV_IDS`; the 3-D env: pid (both axes), zero, SB3)."""
    import gymnasium as gym

    from agents.base import ZeroController
    from agents.common import Actuator
    from flexrocket_env.dynamics.params import ConfigError, to_dict

    if env_id not in ENV_IDS:
        raise ConfigError(f"env_id: must be one of {list(ENV_IDS)}, got {env_id!r}")
    three_d = env_id == ENV_ID_3D
    kw = dict(env_kwargs)
    if name == "zero":
        return ZeroController(2 if three_d else 1), kw, {"type": "zero"}
    if name == "pid":
        from agents.pid import PIDConfig, PIDController
        from agents.pid3d import PID3DController

        kw["observation_mode"] = "sensors"
        cfg = PIDConfig.load(configs.get("pid", "pid"))
        task = gym.make(env_id, **kw).unwrapped.task
        cls = PID3DController if three_d else PIDController
        return (
            cls(cfg, Actuator.from_task(task), task.dt),
            kw,
            {"type": "pid", **to_dict(cfg)},
        )
    if name == "lqr" and three_d:
        raise ConfigError(
            f"--controller lqr: the LQR baseline is designed on the planar model; for "
            f"{ENV_ID_3D} use pid, zero or an SB3 model"
        )
    if name == "lqr":
        from agents.lqr import LQRConfig, LQRController

        kw["observation_mode"] = "full_state"
        cfg = LQRConfig.load(configs.get("lqr", "lqr"))
        env = gym.make(ENV_ID, **kw)
        return LQRController.from_env(env, cfg), kw, {"type": "lqr", **to_dict(cfg)}
    if _is_model_path(name):
        try:
            from agents.sb3 import SB3Controller
        except ImportError as e:
            raise ConfigError(
                f"--controller {name!r}: loading an SB3 model needs agents/sb3.py "
                f"(SB3Controller) and stable-baselines3 ({e})"
            ) from None
        ctrl = SB3Controller.load(name)
        # the observation mode the policy was trained with (its config beside the model)
        trained = (getattr(ctrl, "config", None) or {}).get("env_kwargs", {})
        mode = trained.get("observation_mode") or getattr(ctrl, "observation_mode", None)
        if mode:
            kw["observation_mode"] = mode
        return ctrl, kw, {"type": "sb3", "path": str(name)}
    raise ConfigError(
        f"--controller {name!r}: must be pid, lqr, zero or the path of an SB3 model "
        "(.zip or a directory)"
    )


def run_episode(env: Any, ctrl: Any, seed: int, record: bool = False) -> EpisodeResult:
    """Fly one episode; metrics from ``info`` (true pitch error, loads, gimbal)."""
    task = env.unwrapped.task
    obs, info = env.reset(seed=seed)
    ctrl.reset()
    err2 = att2 = 0.0
    n = 0
    qa = mb = th = rate = 0.0
    ret = 0.0
    cols = (
        "time_s",
        "theta1_rad",
        "pitch_ref_rad",
        "alpha_rad",
        "tip_deflection_m",
        "theta2_rad",
        "gimbal_torque_Nm",
        "qalpha_Pa_rad",
        "root_moment_Nm",
    )
    trace: dict[str, list[float]] = {c: [info[c]] for c in cols} if record else {}
    while True:
        obs, r, te, tr, info = env.step(ctrl.act(obs, info))
        ret += float(r)
        e = info["pitch_error_rad"]
        err2 += e * e
        ea = info.get("attitude_error_rad", e)
        att2 += ea * ea
        n += 1
        qa = max(qa, info["qalpha_Pa_rad"])
        mb = max(mb, abs(info["root_moment_Nm"]))
        th = max(th, abs(info["theta2_rad"]))
        rate = max(rate, abs(info["theta2_rate_radps"]))
        if record:
            for c in cols:
                trace[c].append(info[c])
        if te or tr:
            break
    return EpisodeResult(
        seed=seed,
        success=bool(info["is_success"]),
        reason=info["termination_reason"] or "time_limit",
        t_end_s=float(info["time_s"]),
        pitch_rms_deg=math.degrees(math.sqrt(err2 / max(n, 1))),
        max_qalpha_Pa_rad=qa,
        max_bending_frac=mb / task.bending_limit_Nm,
        max_gimbal_deg=math.degrees(th),
        max_gimbal_rate_degps=math.degrees(rate),
        ret=ret,
        trace={k: np.asarray(v) for k, v in trace.items()} if record else None,
        attitude_rms_deg=math.degrees(math.sqrt(att2 / max(n, 1))),
    )


def evaluate(
    controllers: Sequence[str],
    episodes: int,
    seed: int,
    env_kwargs: dict[str, Any],
    configs: dict[str, str] | None = None,
    progress: bool = True,
    env_id: str = ENV_ID,
) -> list[Summary]:
    """Run ``episodes`` seeded episodes (seed + k) for every controller on ``env_id``."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401  (registers the env)

    out = []
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(
                total=episodes * len(controllers), desc="evaluate", unit="ep", file=sys.stderr
            )
        except ImportError:  # pragma: no cover - tqdm is in the plot extra
            bar = None
    try:
        for name in controllers:
            ctrl, kw, cfg = make_controller(name, env_kwargs, configs or {}, env_id)
            env = gym.make(env_id, **kw)
            if hasattr(ctrl, "check_env"):
                ctrl.check_env(env)  # SB3: same spaces and modes as in training
            label = name if name in ("pid", "lqr", "zero") else f"sb3:{Path(name).name}"
            res = []
            for k in range(episodes):
                res.append(run_episode(env, ctrl, seed + k, record=k == 0))
                if bar is not None:
                    bar.set_postfix_str(label, refresh=False)
                    bar.update(1)
            env.close()
            out.append(Summary(label, res, {"controller": cfg, "env_kwargs": kw}))
    finally:
        if bar is not None:
            bar.close()
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def table_md(rows: list[dict[str, Any]]) -> str:
    """Markdown table of the summary rows."""
    head = "| " + " | ".join(SUMMARY_COLUMNS) + " |"
    sep = "|" + "---|" * len(SUMMARY_COLUMNS)
    body = ["| " + " | ".join(_fmt(r[c]) for c in SUMMARY_COLUMNS) + " |" for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


def table_text(rows: list[dict[str, Any]]) -> str:
    """Fixed-width table for the terminal."""
    w = [max(len(c), *(len(_fmt(r[c])) for r in rows)) for c in SUMMARY_COLUMNS]
    lines = ["  ".join(c.ljust(n) for c, n in zip(SUMMARY_COLUMNS, w))]
    for r in rows:
        lines.append("  ".join(_fmt(r[c]).ljust(n) for c, n in zip(SUMMARY_COLUMNS, w)))
    return "\n".join(lines)


def episode_figure(s: Summary) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tr = s.episodes[0].trace
    assert tr is not None
    t = tr["time_s"]
    fig = Figure(figsize=(8, 9), constrained_layout=True)
    FigureCanvasAgg(fig)
    axs = fig.subplots(5, 1, sharex=True)
    d = 180 / math.pi
    axs[0].plot(t, tr["theta1_rad"] * d, label="pitch theta1")
    axs[0].plot(t, tr["pitch_ref_rad"] * d, "k--", label="program")
    axs[0].set_ylabel("pitch (deg)")
    axs[0].legend(loc="upper right")
    axs[1].plot(t, tr["alpha_rad"] * d)
    axs[1].set_ylabel("alpha (deg)")
    axs[2].plot(t, tr["tip_deflection_m"])
    axs[2].set_ylabel("tip deflection (m)")
    axs[3].plot(t, tr["theta2_rad"] * d)
    axs[3].set_ylabel("gimbal angle (deg)")
    axs[4].plot(t, tr["gimbal_torque_Nm"] / 1e3)
    axs[4].set_ylabel("gimbal torque (kN m)")
    axs[4].set_xlabel("time (s)")
    e = s.episodes[0]
    fig.suptitle(f"{s.controller}: seed {e.seed}, {e.reason} at {e.t_end_s:.2f} s")
    for ax in axs:
        ax.grid(True, alpha=0.3)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def write_results(out: Path, summaries: list[Summary], meta: dict[str, Any]) -> list[Path]:
    """summary.csv, summary.md, episodes.csv, config.yaml and one episode plot per controller."""
    import yaml

    out.mkdir(parents=True, exist_ok=True)
    rows = [s.row() for s in summaries]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(SUMMARY_COLUMNS), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    files = {"summary.csv": buf.getvalue().encode()}
    buf = io.StringIO()
    ecols = [
        "controller",
        "seed",
        "success",
        "reason",
        "t_end_s",
        "pitch_rms_deg",
        "max_qalpha_Pa_rad",
        "max_bending_frac",
        "max_gimbal_deg",
        "max_gimbal_rate_degps",
        "return",
        "attitude_rms_deg",
    ]
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ecols)
    for s in summaries:
        for e in s.episodes:
            w.writerow(
                [
                    s.controller,
                    e.seed,
                    int(e.success),
                    e.reason,
                    f"{e.t_end_s:.4f}",
                    f"{e.pitch_rms_deg:.6g}",
                    f"{e.max_qalpha_Pa_rad:.6g}",
                    f"{e.max_bending_frac:.6g}",
                    f"{e.max_gimbal_deg:.6g}",
                    f"{e.max_gimbal_rate_degps:.6g}",
                    f"{e.ret:.6g}",
                    f"{e.attitude_rms_deg:.6g}",
                ]
            )
    files["episodes.csv"] = buf.getvalue().encode()
    md = [
        "# flexrocket evaluate",
        "",
        f"Command: `{meta['command']}`",
        "",
        f"{meta['episodes']} episodes per controller, seeds {meta['seed']} .. "
        f"{meta['seed'] + meta['episodes'] - 1}, dispersion `{meta['env_kwargs']['dispersion']}`, "
        f"action mode `{meta['env_kwargs']['action_mode']}`.  pitch_rms_deg: RMS of the true "
        "pitch error over each episode, mean over episodes; max_*: worst over all episodes; "
        "max_bending_frac: max |root bending moment| / limit.",
        "",
        table_md(rows),
    ]
    files["summary.md"] = "\n".join(md).encode()
    config = {
        "command": meta["command"],
        "episodes": meta["episodes"],
        "seed": meta["seed"],
        "env_kwargs": meta["env_kwargs"],
        "controllers": {s.controller: s.config for s in summaries},
    }
    files["config.yaml"] = yaml.safe_dump(config, sort_keys=False).encode()
    for s in summaries:
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in s.controller)
        files[f"episode_{safe}.png"] = episode_figure(s)
    paths = []
    # data first, the summaries last
    for name in sorted(files, key=lambda n: n.startswith("summary")):
        write_atomic(out / name, files[name])
        paths.append(out / name)
    return paths
