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

from .runner import spec_of
from .spec import Campaign, run_parameters
from .store import campaign_lock, load_campaign_config, read_results

__all__ = ["COMPARED", "replay"]


#: stored columns a replay must reproduce exactly (the episode result's attribute names)
COMPARED = (
    "success",
    "reason",
    "t_end_s",
    "pitch_rms_deg",
    "max_qalpha_Pa_rad",
    "max_bending_frac",
    "max_gimbal_deg",
    "max_gimbal_rate_degps",
    "ret",
)


def replay(out: str | Path, run_id: int) -> dict[str, Any]:
    """Fly run ``run_id`` of the campaign in ``out`` alone (single env, scalar controller).

    The store is checked first (config.yaml against manifest.json, every part against its
    size, sha256 and row count): a mismatch raises :class:`MonteCarloError` naming it.
    Writes ``out/replay/run_IIIIII.csv`` (full trajectory) and ``.png``; returns {"result":
    the :class:`agents.evaluation.EpisodeResult`, "stored": the stored row or None (not flown
    yet), "matches": whether the metrics equal the stored ones (None if not stored),
    "differs": the columns that differ, "paths": files written}.
    """
    out = Path(out)
    with campaign_lock(out, f"replay {run_id}"):
        cfg, man = load_campaign_config(out)
        camp = Campaign(**cfg["campaign"])
        if not 0 <= run_id < camp.runs:
            raise ConfigError(f"run_id: {run_id} is out of range, allowed [0, {camp.runs - 1}]")
        stored = None
        if man is not None and man["parts"]:  # the store is checked before anything is flown
            t = read_results(out)
            rows = t.filter(np.asarray(t.column("run_id").to_numpy() == run_id)).to_pylist()
            stored = rows[0] if rows else None
        return _replay(out, run_id, cfg, camp, stored)


def _replay(
    out: Path, run_id: int, cfg: dict[str, Any], camp: Campaign, stored: dict[str, Any] | None
) -> dict[str, Any]:
    spec = spec_of(cfg)
    env_seed, params = run_parameters(camp.seed, run_id, spec)
    kw = cfg["env_kwargs"]
    ctrl, _, _ = make_controller(camp.controller, kw, cfg["controller_configs"])
    env = gym.make(ENV_ID, **kw)
    (res,) = episode_results(env, ctrl, env_seed, record=True, options={"dispersion": params})
    env.close()
    matches, differs = None, []
    if stored is not None:
        differs = ["seed"] if stored["seed"] != env_seed else []
        differs += [k for k in COMPARED if stored[k] != getattr(res, k)]
        matches = not differs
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
    meta = {
        "run_id": run_id,
        "env_seed": env_seed,
        "parameters": params,
        "matches_stored": matches,
        "differs": differs,
    }
    write_atomic(base.with_suffix(".yaml"), yaml.safe_dump(meta, sort_keys=False).encode())
    paths.append(base.with_suffix(".yaml"))
    return {
        "result": res,
        "stored": stored,
        "matches": matches,
        "differs": differs,
        "paths": paths,
        "parameters": params,
    }
