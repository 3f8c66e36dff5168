"""Figs. 2-9 of the paper redrawn from the three runs (matplotlib, Agg canvas, no pyplot)."""

from __future__ import annotations

import json
import math
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexrocket_env import units
from flexrocket_env.atomic import write_atomic
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.simulate import paper_gimbal

from .cases import CASES, PAPER_STATED_HZ, CaseRun, ReproduceError, ReproduceSettings

FIGURES: dict[int, tuple[str, str]] = {
    2: ("fig2_gimbal.png", "Prescribed motion time history of the nozzle gimbal angle."),
    3: (
        "fig3_height.png",
        "Height of the rocket from the ground vs time, given by three rocket models.",
    ),
    4: (
        "fig4_downrange.png",
        "Horizontal displacement of the rocket vs time, given by three rocket models.",
    ),
    5: ("fig5_pitch.png", "Pitch angle of the rocket vs time, given by three rocket models."),
    6: (
        "fig6_deflection.png",
        "Tip and midpoint deflection of the high-flexibility rocket model vs time.",
    ),
    7: (
        "fig7_freq_high.png",
        "First mode frequency of high-flexibility rocket model vs time with mass loss only "
        "(dotted line) and under the combined action of mass loss and thrust.",
    ),
    8: (
        "fig8_freq_low.png",
        "First mode frequency of low-flexibility rocket model vs time with mass loss only "
        "(dotted line) and under the combined action of mass loss and thrust.",
    ),
    9: (
        "fig9_torque.png",
        "Gimbal torque in the high-flexibility rocket simulation with specified gimbal motion "
        "vs time.",
    ),
}

#: Line style of each case in the three-model figures.
_STYLE = {
    "rigid": {"color": "black", "linestyle": "-", "linewidth": 1.6},
    "low_flex": {"color": "tab:blue", "linestyle": "--", "linewidth": 1.6},
    "high_flex": {"color": "tab:red", "linestyle": "-.", "linewidth": 1.6},
}


def _subtitle(runs: dict[str, CaseRun], settings: ReproduceSettings, imperial: bool) -> str:
    v = runs["high_flex"].vehicle
    src = "from EI" if v.body.frequency_source == "from_ei" else "calibrated to stated values"
    return (
        f"flexrocket: model '{settings.model}', frequencies {src}, alpha in "
        f"{v.aero.alpha_unit}, SI units" + (" (paper's unit on the right axis)" if imperial else "")
    )


def _zoom_time(runs: dict[str, CaseRun], keys: Sequence[str], t_end: float) -> float | None:
    """End of the zoomed time window when a case lost control, else None."""
    lost = [runs[k].loss_of_control_s for k in keys if runs[k].loss_of_control_s is not None]
    if not lost:
        return None
    return min(t_end, max(2.0 * max(lost), 1.0))


def _new_figure(
    number: int,
    runs: dict[str, CaseRun],
    settings: ReproduceSettings,
    *,
    imperial: bool = True,
    zoom: float | None = None,
) -> tuple[Any, list[Any]]:
    """A figure with the paper's caption; one axis, or two (full run, zoom) when ``zoom``."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ReproduceError("figures need matplotlib: pip install 'flexrocket[plot]'") from err
    fig = Figure(figsize=(8.0, 5.0 if zoom is None else 8.0), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    caption = textwrap.fill(f"Fig. {number}  {FIGURES[number][1]}", 80)
    fig.suptitle(caption, fontsize=11, fontweight="bold")
    axes = [
        fig.add_subplot(1 if zoom is None else 2, 1, i + 1) for i in range(1 + (zoom is not None))
    ]
    axes[0].set_title(_subtitle(runs, settings, imperial), fontsize=8, color="0.35")
    if zoom is not None:
        axes[1].set_title(
            f"zoom: the first {zoom:.1f} s, up to and after the loss of control",
            fontsize=8,
            color="0.35",
        )
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("time t (s)")
        ax.set_xlim(-0.02 * settings.t_end, 1.02 * settings.t_end)
    if zoom is not None:
        axes[1].set_xlim(0.0, zoom)
    return fig, axes


def _autoscale_y(ax: Any, t_max: float) -> None:
    """Fit the y-limits to the data of ``ax`` with t <= t_max."""
    lo, hi = math.inf, -math.inf
    for line in ax.get_lines():
        x = np.asarray(line.get_xdata(), dtype=float)
        y = np.asarray(line.get_ydata(), dtype=float)
        sel = (x <= t_max) & np.isfinite(y)
        if sel.any():
            lo, hi = min(lo, float(y[sel].min())), max(hi, float(y[sel].max()))
    if math.isfinite(lo):
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
        ax.set_ylim(lo - pad, hi + pad)


def _secondary(ax: Any, factor: float, label: str) -> None:
    """Right axis showing the left axis divided by ``factor`` (SI per imperial unit)."""
    sec = ax.secondary_yaxis("right", functions=(lambda v: v / factor, lambda v: v * factor))
    sec.set_ylabel(label)


def _mark_loss(ax: Any, runs: dict[str, CaseRun], keys: Sequence[str]) -> None:
    """Vertical line at each loss of control (cases within 0.5 s share one line)."""
    events = sorted(
        (runs[k].loss_of_control_s, k) for k in keys if runs[k].loss_of_control_s is not None
    )
    groups: list[list[tuple[float, str]]] = []
    for ev in events:
        if groups and ev[0] - groups[-1][0][0] < 0.5:
            groups[-1].append(ev)
        else:
            groups.append([ev])
    for g in groups:
        t0 = g[0][0]
        color = _STYLE[g[0][1]]["color"] if len(g) == 1 else "0.3"
        ax.axvline(t0, color=color, linestyle=":", linewidth=1.2)
        names = ", ".join(f"{k} {t:.1f} s" for t, k in g)
        ax.text(
            t0,
            0.98,
            f" control lost: {names}",
            rotation=90,
            va="top",
            ha="right",
            fontsize=7,
            color=color,
            transform=ax.get_xaxis_transform(),
        )


def _finish(
    axes: list[Any],
    zoom: float | None,
    ylabel: str,
    sec: tuple[float, str] | None,
    legend_loc: str = "best",
) -> None:
    for ax in axes:
        ax.set_ylabel(ylabel)
        if sec is not None:
            _secondary(ax, *sec)
    axes[0].legend(fontsize=8, loc=legend_loc)
    if zoom is not None:
        _autoscale_y(axes[1], zoom)


def _three_model_figure(
    number: int,
    column: str,
    ylabel: str,
    sec: tuple[float, str],
    runs: dict[str, CaseRun],
    settings: ReproduceSettings,
) -> Any:
    keys = [c.key for c in CASES]
    zoom = _zoom_time(runs, keys, settings.t_end)
    fig, axes = _new_figure(number, runs, settings, zoom=zoom)
    for ax in axes:
        for case in CASES:
            run = runs[case.key]
            tr = run.trajectory
            label = case.label
            if run.diverged_at is not None:
                label += f" (simulation stops at {run.t_reached:.1f} s)"
            ax.plot(tr.t, tr[column], label=label, **_STYLE[case.key])
        _mark_loss(ax, runs, keys)
    _finish(axes, zoom, ylabel, sec)
    return fig


#: points kept per drawn line in a figure's data sidecar (evenly spaced indices, last included)
SIDECAR_POINTS = 400


def figure_data(fig: Any, points: int = SIDECAR_POINTS) -> dict[str, Any]:
    """What a figure draws, read back from the matplotlib objects: per axes its labels, limits
    and text, per line its label, style, number of points, the extremes of x and y and up to
    ``points`` samples.  Written beside each PNG (``figN_*.json``): a comparison of two runs
    on these numbers does not depend on the matplotlib version, fonts or anti-aliasing, which
    the PNG bytes do.

    Returns
    -------
    dict
        JSON-ready: ``{"matplotlib": version, "size_in": [w, h], "axes": [...]}``.
    """
    import matplotlib

    def num(v: Any) -> float | None:
        v = float(v)
        return v if math.isfinite(v) else None

    def arr(a: Any) -> list[float | None]:
        return [num(v) for v in np.asarray(a, dtype=float).ravel()]

    axes = []
    for ax in fig.get_axes():
        lines = []
        for ln in ax.get_lines():
            x = np.asarray(ln.get_xdata(), dtype=float).ravel()
            y = np.asarray(ln.get_ydata(), dtype=float).ravel()
            keep = np.unique(np.linspace(0, max(len(x) - 1, 0), min(points, len(x))).astype(int))
            ext = [float(np.nanmin(v)) if np.isfinite(v).any() else None for v in (x, y)]
            ext += [float(np.nanmax(v)) if np.isfinite(v).any() else None for v in (x, y)]
            lines.append(
                {
                    "label": ln.get_label(),
                    "style": [ln.get_linestyle(), str(ln.get_marker()), str(ln.get_color())],
                    "n": len(x),
                    "min_max_xy": ext,
                    "x": arr(x[keep]),
                    "y": arr(y[keep]),
                }
            )
        axes.append(
            {
                "title": ax.get_title(),
                "xlabel": ax.get_xlabel(),
                "ylabel": ax.get_ylabel(),
                "xlim": arr(ax.get_xlim()),
                "ylim": arr(ax.get_ylim()),
                "texts": [t.get_text() for t in ax.texts],
                "lines": lines,
            }
        )
    return {
        "matplotlib": matplotlib.__version__,
        "suptitle": fig.get_suptitle(),
        "size_in": arr(fig.get_size_inches()),
        "axes": axes,
    }


def make_figures(
    runs: dict[str, CaseRun],
    out_dir: Path,
    settings: ReproduceSettings,
    tick: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write Figs. 2-9 as PNG files into ``out_dir``, each with its data sidecar
    (:func:`figure_data`, ``figN_*.json``).

    When a case lost control (``physical`` model), each figure that shows it gets a second
    panel zoomed on the first seconds.

    Parameters
    ----------
    runs : case key -> run.
    out_dir : directory (exists).
    settings : the run's settings (for the subtitle and time axis).
    tick : called after every figure (progress).

    Returns
    -------
    list of Path
        The written files, in figure order.
    """
    deg = math.pi / 180.0
    lbf_ft = units.LBF * units.FT
    high, low = runs["high_flex"], runs["low_flex"]
    figs: dict[int, Any] = {}

    # Fig. 2: the input, Eqs. 69-70, and the simulated nozzle angle
    fig, axes = _new_figure(2, runs, settings)
    t = np.linspace(0.0, settings.t_end, 2001)
    tr = high.trajectory
    for ax in axes:
        ax.plot(t, paper_gimbal().angle(t), color="black", label="Eqs. 69-70 (prescribed)")
        ax.plot(
            tr.t,
            tr["theta2_rad"],
            color="tab:red",
            linestyle="--",
            label="simulated (high flexibility)",
        )
    _finish(axes, None, "nozzle angle theta2 (rad)", (deg, "theta2 (deg)"))
    figs[2] = fig

    figs[3] = _three_model_figure(
        3, "y_m", "height Y (m)", (units.FT, "height (ft)"), runs, settings
    )
    figs[4] = _three_model_figure(
        4,
        "x_m",
        "horizontal displacement X (m)",
        (units.FT, "horizontal displacement (ft)"),
        runs,
        settings,
    )
    figs[5] = _three_model_figure(
        5, "theta1_rad", "pitch angle theta1 (rad)", (deg, "pitch angle (deg)"), runs, settings
    )

    # Fig. 6: deflections of the high-flexibility model
    zoom = _zoom_time(runs, ["high_flex"], settings.t_end)
    fig, axes = _new_figure(6, runs, settings, zoom=zoom)
    tr = high.trajectory
    neg = tr["theta2_rad"] < 0
    for ax in axes:
        ax.plot(tr.t, tr["tip_defl_m"], color="tab:red", label="tip, x = L")
        ax.plot(tr.t, tr["mid_defl_m"], color="tab:blue", linestyle="--", label="midpoint, x = L/2")
        if neg.any():
            ax.fill_between(
                tr.t,
                0,
                1,
                where=neg,
                color="0.85",
                transform=ax.get_xaxis_transform(),
                label="nozzle angle theta2 < 0",
            )
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        _mark_loss(ax, runs, ["high_flex"])
    _finish(axes, zoom, "deflection (m)", (units.FT, "deflection (ft)"))
    figs[6] = fig

    # Figs. 7-8: first-mode frequency, natural (mass loss only) and effective (with thrust)
    f_low = low.vehicle.body.stated_frequencies_hz
    for number, run, stated, stated_label in (
        (7, high, PAPER_STATED_HZ[0], f"paper's stated initial f1 = {PAPER_STATED_HZ[0]} Hz"),
        (
            8,
            low,
            f_low[0] if f_low else math.nan,
            "vehicle file's stated f1 (1.05 Hz x sqrt(36), not printed in the paper)",
        ),
    ):
        fig, axes = _new_figure(number, runs, settings, imperial=False)
        ax = axes[0]
        tr = run.trajectory
        burn = tr.t < float(tr.params[ix.TBURN])
        ax.plot(tr.t, tr["f1_nat_hz"], "k--", label="mass loss only (natural, f1_nat_hz)")
        ax.plot(
            tr.t[burn],
            tr["f1_eff_hz"][burn],
            "k-",
            label="mass loss and thrust (effective, f1_eff_hz)",
        )
        if not burn.all():
            ax.plot(
                tr.t[~burn],
                tr["f1_eff_hz"][~burn],
                "ko",
                markerfacecolor="none",
                label="effective at burnout (thrust off: equals natural)",
            )
        if math.isfinite(stated):
            ax.plot([0.0], [stated], "o", color="tab:orange", label=stated_label)
        _mark_loss(ax, runs, [run.key])
        _finish(axes, None, "first-mode frequency (Hz)", None, legend_loc="lower right")
        figs[number] = fig

    # Fig. 9: gimbal torque, high flexibility
    zoom = _zoom_time(runs, ["high_flex"], settings.t_end)
    fig, axes = _new_figure(9, runs, settings, zoom=zoom)
    tr = high.trajectory
    for ax in axes:
        ax.plot(
            tr.t,
            tr["gimbal_torque_Nm"],
            color="tab:red",
            label="torque of the body on the nozzle, about +z (Eq. 72 gives its negative)",
        )
        _mark_loss(ax, runs, ["high_flex"])
    _finish(axes, zoom, "gimbal torque (N m)", (lbf_ft, "gimbal torque (lbf ft)"))
    figs[9] = fig

    paths = []
    for number in sorted(figs):
        path = out_dir / FIGURES[number][0]
        figs[number].savefig(path)
        side = path.with_suffix(".json")
        write_atomic(side, json.dumps(figure_data(figs[number]), indent=1) + "\n")
        paths += [path, side]
        if tick:
            tick(f"figure {number}")
    return paths


def figures_to_refresh(images_dir: str | Path, force: bool) -> list[str]:
    """The figure files a folder of copies holds (``docs/images/``), checked before any work.

    Raises
    ------
    ReproduceError
        The folder does not exist, holds none of Figs. 2-9, or ``force`` is not given (its
        copies would be overwritten).
    """
    d = Path(images_dir)
    if not d.is_dir():
        raise ReproduceError(f"--images: {d} is not a directory")
    names = [FIGURES[k][0] for k in sorted(FIGURES) if (d / FIGURES[k][0]).exists()]
    if not names:
        allowed = ", ".join(FIGURES[k][0] for k in sorted(FIGURES))
        raise ReproduceError(f"--images: {d} holds none of the figures ({allowed}) to refresh")
    if not force:
        raise ReproduceError(f"--images: would overwrite {d / names[0]} and others; add --force")
    return names


def refresh_figures(out_dir: Path, images_dir: str | Path, names: Sequence[str]) -> list[Path]:
    """Copy the named figures of a finished run and their data sidecars into ``images_dir``
    (each file written atomically)."""
    written = []
    for name in names:
        for src in (out_dir / name, (out_dir / name).with_suffix(".json")):
            written.append(write_atomic(Path(images_dir) / src.name, src.read_bytes()))
    return written
