"""A campaign's summary: success probability with its Wilson interval, load percentiles,
termination reasons and the parameters most correlated with failure (or the worst load)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from statistics import NormalDist
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.atomic import write_atomic

from .plots import figures
from .store import campaign_lock, load_campaign_config, read_results

__all__ = ["LOADS", "summarize", "wilson_interval"]

#: load columns of the summary: column -> (label, limit attribute of the task or None)
LOADS = {
    "max_qalpha_Pa_rad": ("max q alpha (Pa rad)", "qalpha_limit_Pa_rad"),
    "max_root_moment_Nm": ("max abs root bending moment (N m)", "bending_limit_Nm"),
    "max_gimbal_deg": ("max abs gimbal angle (deg)", "theta2_limit_deg"),
    "max_gimbal_rate_degps": ("max abs gimbal rate (deg/s)", "rate_limit_degps"),
    "pitch_rms_deg": ("pitch-tracking RMS (deg)", None),
}
P3SIGMA = 99.73


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n."""
    if n <= 0:
        raise ValueError("n: must be >= 1")
    if not 0.0 < confidence < 1.0:  # also NaN: the summary never holds a NaN interval
        raise ValueError(f"confidence: must be a finite number in (0, 1), got {confidence!r}")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def _correlations(t: Any, names: Sequence[str], y: NDArray[np.float64]) -> list[tuple[str, float]]:
    out = []
    for nm in names:
        x = t.column(nm).to_numpy().astype(float)
        for label, v in ((nm, x), (f"|{nm}|", np.abs(x))):
            if label.startswith("|") and (x >= 0).all():
                continue
            if np.std(v) == 0 or np.std(y) == 0:
                continue
            out.append((label, float(np.corrcoef(v, y)[0, 1])))
    out.sort(key=lambda kv: -abs(kv[1]))
    return out


def summarize(out: str | Path, confidence: float = 0.95, plots: bool = True) -> dict[str, Any]:
    """summary.json, summary.md and the plots of the campaign in ``out``; returns the summary.

    The store is checked first (:func:`.store.read_results`): a bad part raises
    :class:`MonteCarloError` naming it.  Takes the folder's lock (a running campaign there is
    another writer).
    """
    out = Path(out)
    with campaign_lock(out, "summary"):
        return _summarize(out, confidence, plots)


def _summarize(out: Path, confidence: float, plots: bool) -> dict[str, Any]:
    cfg, man = load_campaign_config(out)  # config.yaml against manifest.json
    t = read_results(out, traces=plots)  # every part against manifest.json
    n = t.num_rows
    succ = t.column("success").to_numpy(zero_copy_only=False).astype(bool)
    k = int(succ.sum())
    lo, hi = wilson_interval(k, n, confidence)
    limits = cfg["limits"]
    loads = {}
    for col, (label, lim) in LOADS.items():
        v = t.column(col).to_numpy()
        loads[col] = {
            "label": label,
            "mean": float(np.mean(v)),
            "p99_73": float(np.percentile(v, P3SIGMA)),
            "max": float(np.max(v)),
            "limit": None if lim is None else float(limits[lim]),
        }
    reasons: dict[str, int] = {}
    for r in t.column("reason").to_pylist():
        reasons[r] = reasons.get(r, 0) + 1
    spread = [
        nm
        for nm, d in cfg["dispersion"]["parameters"].items()
        if isinstance(d, dict) and nm in t.column_names
    ]
    fail = (~succ).astype(float)
    if 0 < k < n:
        target = "failure"
        corr = _correlations(t, spread, fail)
    else:  # no failures (or no successes): rank by the worst load ratio instead
        target = "max(q alpha / limit, |M_root| / limit)"
        ratio = np.maximum(
            t.column("max_qalpha_Pa_rad").to_numpy() / limits["qalpha_limit_Pa_rad"],
            t.column("max_bending_frac").to_numpy(),
        )
        corr = _correlations(t, spread, ratio)
    summary = {
        "config_sha256": man["config_sha256"] if man else None,
        "runs": n,
        "expected_runs": cfg["campaign"]["runs"],
        "successes": k,
        "success_probability": k / n,
        "confidence": confidence,
        "wilson_interval": [lo, hi],
        "loads": loads,
        "termination_reasons": dict(sorted(reasons.items())),
        "correlation_target": target,
        "correlations": [{"parameter": a, "r": b} for a, b in corr],
    }
    files = {"summary.json": json.dumps(summary, indent=2).encode()}
    files["summary.md"] = _summary_md(summary, cfg).encode()
    if plots:
        files.update(figures(t, summary, cfg))
    for name in sorted(files, key=lambda s: s.startswith("summary")):
        write_atomic(out / name, files[name])
    return summary


def _summary_md(s: Mapping[str, Any], cfg: Mapping[str, Any]) -> str:
    c = cfg["campaign"]
    lo, hi = s["wilson_interval"]
    lines = [
        "# flexrocket montecarlo",
        "",
        f"Command: `{cfg.get('command', '')}`",
        "",
        f"Controller `{c['controller']}`, {s['runs']} runs (of {s['expected_runs']}), campaign "
        f"seed {c['seed']}, dispersion `{c['dispersion']}` (base level "
        f"`{cfg['dispersion']['base_level']}`), action mode `{c['action_mode']}`.",
        "",
        f"**Success probability** {s['success_probability']:.4f} ({s['successes']}/{s['runs']}), "
        f"{100 * s['confidence']:g} % Wilson interval [{lo:.4f}, {hi:.4f}].",
        "",
        "Termination: " + ", ".join(f"{k} {v}" for k, v in s["termination_reasons"].items()),
        "",
        "| load | mean | P99.73 | max | limit |",
        "|---|---|---|---|---|",
    ]
    for v in s["loads"].values():
        lim = "" if v["limit"] is None else f"{v['limit']:.4g}"
        lines.append(
            f"| {v['label']} | {v['mean']:.4g} | {v['p99_73']:.4g} | {v['max']:.4g} | {lim} |"
        )
    lines += ["", f"Parameters most correlated with {s['correlation_target']} (Pearson r):", ""]
    lines += [f"- `{d['parameter']}`: {d['r']:+.3f}" for d in s["correlations"][:6]] or ["- none"]
    lines += [
        "",
        "Plots: loads_hist.png, envelope.png, scatter.png.  Data: runs/part-*.parquet "
        "(one row per run); manifest.json (their row counts and sha256, checked before this "
        "summary); config.yaml (resolved campaign).",
        "",
    ]
    return "\n".join(lines)
