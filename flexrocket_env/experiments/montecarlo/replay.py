"""Replaying one run of a campaign alone: single env, one-row controller, full trajectory."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from agents.controllers.registry import make_controller
from agents.evaluation import Summary, episode_figure, episode_results
from flexrocket_env import ENV_ID
from flexrocket_env.atomic import write_atomic
from flexrocket_env.dynamics.params import ConfigError

from .errors import MonteCarloError
from .runner import spec_of
from .spec import Campaign, run_parameters
from .store import read_results

__all__ = ["replay"]


def replay(out: str | Path, run_id: int) -> dict[str, Any]:
    """Fly run ``run_id`` of the campaign in ``out`` alone (single env, scalar controller).

    Writes ``out/replay/run_IIIIII.csv`` (full trajectory) and ``.png``; returns {"result":
    the :class:`agents.evaluation.EpisodeResult`, "stored": the stored row or None,
    "matches": whether the metrics equal the stored ones, "paths": files written}.
    """
    out = Path(out)
    try:
        cfg = yaml.safe_load((out / "config.yaml").read_text())
    except OSError as e:
        raise MonteCarloError(f"{out}: no config.yaml of a campaign ({e.strerror})") from None
    camp = Campaign(**cfg["campaign"])
    if not 0 <= run_id < camp.runs:
        raise ConfigError(f"run_id: {run_id} is out of range, allowed [0, {camp.runs - 1}]")
    spec = spec_of(cfg)
    env_seed, params = run_parameters(camp.seed, run_id, spec)
    kw = cfg["env_kwargs"]
    ctrl, _, _ = make_controller(camp.controller, kw, cfg["controller_configs"])
    env = gym.make(ENV_ID, **kw)
    (res,) = episode_results(env, ctrl, env_seed, record=True, options={"dispersion": params})
    env.close()
    stored = None
    try:
        t = read_results(out)
        rows = t.filter(np.asarray(t.column("run_id").to_numpy() == run_id)).to_pylist()
        stored = rows[0] if rows else None
    except MonteCarloError:
        pass
    matches = None
    if stored is not None:
        matches = (
            stored["seed"] == env_seed
            and stored["success"] == res.success
            and stored["reason"] == res.reason
            and all(
                stored[k] == getattr(res, k)
                for k in (
                    "t_end_s",
                    "pitch_rms_deg",
                    "max_qalpha_Pa_rad",
                    "max_bending_frac",
                    "max_gimbal_deg",
                    "max_gimbal_rate_degps",
                )
            )
            and stored["ret"] == res.ret
        )
    d = out / "replay"
    d.mkdir(parents=True, exist_ok=True)
    assert res.trace is not None
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = list(res.trace)
    w.writerow(cols)
    for row in zip(*(res.trace[c] for c in cols)):
        w.writerow([f"{v:.10g}" for v in row])
    base = d / f"run_{run_id:06d}"
    label = f"run {run_id} ({camp.controller})"
    write_atomic(base.with_suffix(".csv"), buf.getvalue().encode())
    paths = [base.with_suffix(".csv")]
    try:
        png = episode_figure(Summary(label, [res]))
        write_atomic(base.with_suffix(".png"), png)
        paths.append(base.with_suffix(".png"))
    except ImportError:  # pragma: no cover - the plot extra
        pass
    meta = {"run_id": run_id, "env_seed": env_seed, "parameters": params, "matches_stored": matches}
    write_atomic(base.with_suffix(".yaml"), yaml.safe_dump(meta, sort_keys=False).encode())
    paths.append(base.with_suffix(".yaml"))
    return {
        "result": res,
        "stored": stored,
        "matches": matches,
        "paths": paths,
        "parameters": params,
    }
