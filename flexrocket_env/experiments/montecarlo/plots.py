"""The campaign plots: load histograms, the time envelope of the traces, a scatter plot."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["figures"]


def _png(fig: Any) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def figures(t: Any, s: Mapping[str, Any], cfg: Mapping[str, Any]) -> dict[str, bytes]:
    """PNG bytes of the summary's plots: loads_hist.png, envelope.png, scatter.png (the two
    parameters most correlated with the target); empty without matplotlib."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - the plot extra
        return {}
    files = {}
    succ = t.column("success").to_numpy(zero_copy_only=False).astype(bool)
    # histograms of the loads with their limits
    fig = Figure(figsize=(11, 6), constrained_layout=True)
    FigureCanvasAgg(fig)
    axs = fig.subplots(2, 3).ravel()
    for ax, (col, v) in zip(axs, s["loads"].items()):
        x = t.column(col).to_numpy()
        ax.hist(x, bins=50, color="C0", alpha=0.8)
        ax.axvline(v["p99_73"], color="C1", ls="--", label="P99.73")
        if v["limit"] is not None:
            ax.axvline(v["limit"], color="r", label="limit")
        ax.set_xlabel(v["label"])
        ax.legend(fontsize=7)
    axs[-1].axis("off")
    fig.suptitle(f"{s['runs']} runs: loads")
    files["loads_hist.png"] = _png(fig)
    # envelope of pitch error and bending over time
    dt = cfg["dt_s"] * cfg["campaign"]["trace_every"]
    fig = Figure(figsize=(9, 6), constrained_layout=True)
    FigureCanvasAgg(fig)
    axs = fig.subplots(2, 1, sharex=True)
    for ax, col, label, lim in (
        (
            axs[0],
            "trace_pitch_error_deg",
            "pitch error (deg)",
            cfg["limits"]["attitude_error_limit_deg"],
        ),
        (axs[1], "trace_bending_frac", "root bending moment / limit", 1.0),
    ):
        tr = t.column(col).to_pylist()
        m = max(len(x) for x in tr)
        a = np.full((len(tr), m), np.nan)
        for i, x in enumerate(tr):
            a[i, : len(x)] = x
        tt = np.arange(m) * dt
        alive = np.isfinite(a).any(axis=0)
        q = np.nanpercentile(a[:, alive], [0.135, 50, 99.865], axis=0)
        ax.fill_between(
            tt[alive],
            np.nanmin(a[:, alive], 0),
            np.nanmax(a[:, alive], 0),
            color="C0",
            alpha=0.15,
            label="min-max",
        )
        ax.fill_between(tt[alive], q[0], q[2], color="C0", alpha=0.35, label="P0.135-P99.865")
        ax.plot(tt[alive], q[1], "C0", label="median")
        for sgn in (-1, 1):
            ax.axhline(sgn * lim, color="r", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axs[0].legend(fontsize=7, loc="upper right")
    axs[1].set_xlabel("time (s)")
    fig.suptitle(f"envelope over {s['runs']} runs")
    files["envelope.png"] = _png(fig)
    # the two most influential parameters, coloured by outcome
    names = [d["parameter"] for d in s["correlations"]]
    picked: list[str] = []
    for nm in names:
        base = nm.strip("|")
        if base not in [p.strip("|") for p in picked]:
            picked.append(nm)
        if len(picked) == 2:
            break
    if len(picked) == 2:
        fig = Figure(figsize=(6, 5), constrained_layout=True)
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        xs = [t.column(p.strip("|")).to_numpy() for p in picked]
        xs = [np.abs(x) if p.startswith("|") else x for x, p in zip(xs, picked)]
        ax.scatter(xs[0][succ], xs[1][succ], s=4, c="C2", label="success", alpha=0.6)
        ax.scatter(xs[0][~succ], xs[1][~succ], s=8, c="C3", label="failure")
        ax.set_xlabel(picked[0])
        ax.set_ylabel(picked[1])
        ax.legend()
        ax.set_title(f"most correlated with {s['correlation_target']}", fontsize=9)
        files["scatter.png"] = _png(fig)
    return files
