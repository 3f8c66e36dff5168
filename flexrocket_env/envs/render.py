"""Frames of one rocket, planar or 3-D: the bent body (deflection exaggerated) in each bending
plane with its gimbal angle and thrust and the wind component, and the diagnostic panels
(attitude against the program, q alpha and root bending moment against their limits).

One renderer serves every env: what it draws is a :class:`RenderLayout` of info-record
*names* (:data:`PLANAR_LAYOUT`: the pitch plane; :data:`SPATIAL_LAYOUT`: the pitch and yaw
planes), chosen by the names the env's info record has (:func:`layout_for`), so any env
whose info row extends ``INFO`` or ``INFO_3D`` renders without a change here.  The mode
shapes along the body come from the env's model (the planar basis, or the 3-D modal source
sampled over the burn).

Speed: one matplotlib figure (Agg canvas) is built once; its static part (axes, ticks,
labels, legends) is drawn once and kept as a bitmap (``copy_from_bbox``), and each frame
restores it and draws only the moving artists (``draw_artist``), read back from
``buffer_rgba``.  The static part is redrawn only when a history panel's limits must grow.
``python -m flexrocket_env.envs.render_bench`` prints the frame times.

``human`` mode shows the frames in a matplotlib window; without a display (Linux without
``DISPLAY``/``WAYLAND_DISPLAY``, or a non-interactive matplotlib backend) it warns once and
draws nothing.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from ..dynamics.modal3d import modal_source
from ..dynamics.params import model_options

__all__ = [
    "PLANAR_LAYOUT",
    "SPATIAL_LAYOUT",
    "HistoryTrace",
    "PlaneView",
    "RenderLayout",
    "RocketRenderer",
    "headless_reason",
    "layout_for",
    "make_renderer",
]

#: stations along the body at which the deformed shape is drawn
N_STATIONS = 41
#: drawn deflection peak as a fraction of the body length (the deflection is scaled up to it)
DRAWN_PEAK = 0.08
#: largest deflection scale factor (a straight body stays straight)
MAX_SCALE = 1000.0
#: pixels per inch of the frame
DPI = 80
#: size of the changing text (points)
TEXT_PT = 7.5
_LINESTYLE = {"-": "solid", "--": "dashed", ":": "dotted"}
_BLACK = np.zeros(3, dtype=np.float32)
_BLUE = np.array([31, 119, 180], dtype=np.float32)  # matplotlib's tab:blue


@dataclass(frozen=True)
class PlaneView:
    """One bending plane seen side on.

    The view's horizontal axis is ``horizontal``; the body axis is drawn at the angle
    ``attitude_offset_rad + info[attitude]`` from it, the plane's lateral body axis is the body
    axis turned by ``+90 deg`` (``lateral_sign = 1``) or ``-90 deg`` (``-1``) in the view, the
    thrust at ``info[gimbal]`` from the body axis, the wind arrow is ``info[wind]`` (m/s along
    the horizontal axis).  ``modes``: which of the model's mode planes (0: pitch, 1: yaw).
    """

    title: str
    horizontal: str
    attitude: str
    attitude_offset_rad: float
    lateral_sign: float
    gimbal: str
    gimbal_label: str
    wind: str
    tip: str
    modes: int


@dataclass(frozen=True)
class HistoryTrace:
    """One line of a history panel: ``info[name] * factor`` (``limit``: the task constant it is
    divided by, for the load panel), ``abs`` for magnitudes."""

    name: str
    label: str
    style: str = "-"
    factor: float = 1.0
    limit: str | None = None
    abs: bool = False


@dataclass(frozen=True)
class RenderLayout:
    """What a frame shows, by info-record names (see the module docstring)."""

    planes: tuple[PlaneView, ...]
    attitude: tuple[HistoryTrace, ...]
    loads: tuple[HistoryTrace, ...]
    size_in: tuple[float, float]

    @property
    def names(self) -> tuple[str, ...]:
        """Info names the renderer reads (history and frame)."""
        out = ["time_s", "altitude_m", "speed_mps", "wind_mps"]
        for p in self.planes:
            out += [p.attitude, p.gimbal, p.wind, p.tip]
        out += [h.name for h in self.attitude + self.loads]
        return tuple(dict.fromkeys(out))


_DEG = 180.0 / np.pi
_PITCH = PlaneView(
    "pitch plane",
    "X downrange",
    "theta1_rad",
    0.0,
    1.0,
    "theta2_rad",
    "nozzle",
    "wind_mps",
    "tip_deflection_m",
    0,
)
_LOADS = (
    HistoryTrace("qalpha_Pa_rad", "q alpha / limit", limit="qalpha_limit_Pa_rad"),
    HistoryTrace("root_moment_Nm", "|M root| / limit", limit="bending_limit_Nm", abs=True),
)

#: the planar env's frame (512 x 384)
PLANAR_LAYOUT = RenderLayout(
    planes=(_PITCH,),
    attitude=(
        HistoryTrace("theta1_rad", "pitch", factor=_DEG),
        HistoryTrace("pitch_ref_rad", "program", "--", factor=_DEG),
    ),
    loads=_LOADS,
    size_in=(6.4, 4.8),
)

#: the 3-D env's frame (720 x 384): pitch plane (X-Y) and yaw plane (Z and the pitch plane)
SPATIAL_LAYOUT = RenderLayout(
    planes=(
        PlaneView(
            "pitch plane (X-Y)",
            "X downrange",
            "theta1_rad",
            0.0,
            1.0,
            "theta2_rad",
            "pitch gimbal",
            "wind_x_mps",
            "tip_deflection_m",
            0,
        ),
        # yaw = -asin(x1 . Z): the body axis leans towards -Z for a positive yaw, z1 is the
        # body axis turned -90 deg in this view, the yaw gimbal delta_1 about y1 turns the
        # thrust from x1 towards -z1 (Eq. (1) of the gimbal matrix R)
        PlaneView(
            "yaw plane (Z)",
            "Z crossrange",
            "yaw_rad",
            0.5 * np.pi,
            -1.0,
            "yaw_gimbal_rad",
            "yaw gimbal",
            "wind_z_mps",
            "tip_deflection_z_m",
            1,
        ),
    ),
    attitude=(
        HistoryTrace("theta1_rad", "pitch", factor=_DEG),
        HistoryTrace("pitch_ref_rad", "program", "--", factor=_DEG),
        HistoryTrace("yaw_rad", "yaw (ref 0)", factor=_DEG),
    ),
    loads=(
        *_LOADS,
        HistoryTrace("root_moment_pitch_Nm", "|M pitch|", ":", limit="bending_limit_Nm", abs=True),
        HistoryTrace("root_moment_yaw_Nm", "|M yaw|", ":", limit="bending_limit_Nm", abs=True),
    ),
    size_in=(9.0, 4.8),
)


def layout_for(info_names: Sequence[str]) -> RenderLayout:
    """The layout of an env whose info row has ``info_names``: the 3-D one when it has every
    name of :data:`SPATIAL_LAYOUT`, else the planar one (which needs all of its names)."""
    have = set(info_names)
    for lay in (SPATIAL_LAYOUT, PLANAR_LAYOUT):
        if set(lay.names) <= have:
            return lay
    missing = sorted(set(PLANAR_LAYOUT.names) - have)
    raise ValueError(f"info record: the renderer needs the fields {missing}")


def headless_reason() -> str | None:
    """Why a window cannot be shown here (None when it can): no display on Linux, or a
    non-interactive matplotlib backend."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "no display (DISPLAY and WAYLAND_DISPLAY are unset)"
    import matplotlib

    backend = matplotlib.get_backend().lower()
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        interactive = {b.lower() for b in backend_registry.list_builtin(BackendFilter.INTERACTIVE)}
    except ImportError:  # matplotlib < 3.9
        from matplotlib import rcsetup

        interactive = {b.lower() for b in rcsetup.interactive_bk}
    if backend not in interactive and not backend.startswith("module://"):
        return f"the matplotlib backend {backend!r} is not interactive"
    return None


#: shapes(t) -> per mode plane, the mode shapes at the stations (N_STATIONS, n_plane)
ShapeFn = Callable[[float], Sequence[NDArray[np.float64]]]


class _Glyphs:
    """Monospace text stamped into a frame: each printable character drawn once by
    matplotlib (Agg) into a cell, then copied into frames by numpy (matplotlib lays out and
    rasterises text glyph by glyph on every draw, which would cost more than all the rest of
    a frame)."""

    CHARS = "".join(chr(c) for c in range(32, 127))

    def __init__(self, size_pt: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        px = size_pt * DPI / 72.0
        self.step = max(1, round(0.602 * px))  # DejaVu Sans Mono advance: 0.602 em
        self.h = int(np.ceil(1.25 * px)) + 2
        self.w = self.step + 2
        self.base = int(np.ceil(0.95 * px))  # baseline row in a cell
        n = len(self.CHARS)
        W, H = 4 * self.w * n, 2 * self.h
        fig = Figure(figsize=(W / DPI, H / DPI), dpi=DPI, facecolor="white")
        FigureCanvasAgg(fig)
        for k, ch in enumerate(self.CHARS):
            # display coordinates (pixels from the bottom left); the cell of k starts 1 px left
            fig.text(
                4 * self.w * k + 1,
                H - self.base,
                ch,
                transform=None,
                fontsize=size_pt,
                family="DejaVu Sans Mono",
                va="baseline",
                ha="left",
            )
        fig.canvas.draw()
        gray = np.asarray(fig.canvas.buffer_rgba())[: self.h, :, 0].astype(np.float32)
        cells = 1.0 - gray / 255.0  # coverage 0..1
        self.cells = np.stack(
            [cells[:, 4 * self.w * k : 4 * self.w * k + self.w] for k in range(n)]
        )
        self.index = {ch: k for k, ch in enumerate(self.CHARS)}

    def stamp(
        self, img: NDArray[np.uint8], text: str, x: int, y: int, color: NDArray[np.float32]
    ) -> None:
        """Write ``text`` into ``img`` (H, W, 3) with its first cell's top left at column
        ``x``, row ``y``; lines split at newlines; characters outside the frame are cut."""
        H, W = img.shape[:2]
        h, step = self.h, self.step
        for j, line in enumerate(text.split("\n")):
            n = len(line)
            if not n:
                continue
            # the coverage mask of the line: each cell's first `step` columns side by side,
            # its 2 overhanging columns merged into the next cell's first ones
            c = self.cells[[self.index.get(ch, self.index["?"]) for ch in line]]  # (n, h, w)
            mask = np.zeros((h, (n + 1) * step), dtype=np.float32)
            mask[:, : n * step] = c[:, :, :step].transpose(1, 0, 2).reshape(h, n * step)
            over = mask[:, step : step + n * step].reshape(h, n, step)[:, :, :2]
            np.maximum(over, c[:, :, step:].transpose(1, 0, 2), out=over)
            r0 = y + j * (h - 2)
            r1, c1 = min(r0 + h, H), min(x + mask.shape[1], W)
            ra, ca = max(r0, 0), max(x, 0)
            if r1 <= ra or c1 <= ca:
                continue
            m = mask[ra - r0 : r1 - r0, ca - x : c1 - x, None]
            region = img[ra:r1, ca:c1]
            region[:] = (region * (1.0 - m) + color * m + 0.5).astype(np.uint8)


_GLYPHS: dict[float, _Glyphs] = {}


def _glyphs(size_pt: float) -> _Glyphs:
    """The glyph atlas of one font size (built once per process)."""
    if size_pt not in _GLYPHS:
        _GLYPHS[size_pt] = _Glyphs(size_pt)
    return _GLYPHS[size_pt]


def _arrow(x0: float, y0: float, x1: float, y1: float, head: float) -> tuple[list, list]:
    """An arrow from (x0, y0) to (x1, y1) as one polyline: shaft and two head strokes of
    length ``head`` (a FancyArrowPatch costs ten times more to draw)."""
    ang = np.arctan2(y1 - y0, x1 - x0)
    xs, ys = [x0, x1], [y0, y1]
    if abs(x1 - x0) + abs(y1 - y0) > 1e-12:
        for d in (2.6, -2.6):
            xs += [x1 + head * np.cos(ang + d), x1]
            ys += [y1 + head * np.sin(ang + d), y1]
    return xs, ys


class _History:
    """The info columns of one episode, grown by doubling (a row earlier than the last starts
    a new episode, one at the same time replaces it)."""

    def __init__(self, columns: Sequence[int]) -> None:
        self.columns = np.asarray(columns, dtype=np.int64)
        self.data = np.zeros((256, len(columns)))
        self.n = 0

    def record(self, info_row: NDArray[np.float64], t: float) -> None:
        if self.n and t == self.data[self.n - 1, 0]:
            self.n -= 1  # the same instant again (a second reset): replace the row
        elif self.n and t < self.data[self.n - 1, 0]:
            self.n = 0
        if self.n == self.data.shape[0]:
            self.data = np.concatenate([self.data, np.zeros_like(self.data)])
        self.data[self.n] = info_row[self.columns]
        self.n += 1

    def view(self) -> NDArray[np.float64]:
        return self.data[: max(self.n, 1)]


class RocketRenderer:
    """Frames of one rocket (see the module docstring); built by :func:`make_renderer`.

    Parameters
    ----------
    layout : what to draw.
    info_names : names of the env's info row.
    length_m : body length L (m).
    shapes : mode shapes along the body at time t, per mode plane.
    q_slices : per mode plane, the slice of the state ``y`` holding its modal coordinates.
    constants : task constants by name (``theta2_limit_rad``, ``burn_time_s`` and the
        limits the load traces name).
    render_mode : ``"rgb_array"`` or ``"human"``.
    """

    def __init__(
        self,
        layout: RenderLayout,
        info_names: Sequence[str],
        length_m: float,
        shapes: ShapeFn,
        q_slices: Sequence[slice],
        constants: dict[str, float],
        render_mode: str = "rgb_array",
    ) -> None:
        if render_mode not in ("rgb_array", "human"):
            raise ValueError(f"render_mode: must be 'rgb_array' or 'human', got {render_mode!r}")
        self.layout = layout
        self.render_mode = render_mode
        self.L = float(length_m)
        self.xs = np.linspace(0.0, self.L, N_STATIONS)
        self.shapes = shapes
        self.q_slices = tuple(q_slices)
        self.constants = dict(constants)
        names = list(info_names)
        self._col = {n: i for i, n in enumerate(layout.names)}
        self._history = _History([names.index(n) for n in layout.names])
        self._fig: Any = None
        self._window: Any = None
        self._headless: str | None = None
        self._warned = False
        self.redraws = 0  # full redraws of the static part (the blit background)

    # -- history ------------------------------------------------------------------------
    def record(self, info_row: NDArray[np.float64]) -> None:
        """Append one info row to the episode history (a row earlier in time than the last starts
        a new episode: the reset row; one at the same time replaces the last)."""
        self._history.record(info_row, float(info_row[self._history.columns[0]]))

    # -- the figure ---------------------------------------------------------------------
    def _build(self) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection
        from matplotlib.figure import Figure

        lay, L = self.layout, self.L
        fig = Figure(figsize=lay.size_in, dpi=DPI)
        FigureCanvasAgg(fig)
        n_pl = len(lay.planes)
        body_w = 0.46 if n_pl == 1 else 0.3
        self._planes = []
        for k, pv in enumerate(lay.planes):
            ax = fig.add_axes((0.02 + k * (body_w + 0.01), 0.03, body_w, 0.86))
            ax.set_xlim(-0.6 * L, 0.8 * L)
            ax.set_ylim(-0.45 * L, 1.25 * L)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(pv.title, fontsize=8)
            ax.set_xlabel(pv.horizontal + " ->", fontsize=7)
            body = ax.plot([], [], "-", lw=6, color="0.35", solid_capstyle="round")[0]
            nozzle = ax.plot([], [], "-", lw=4, color="k")[0]
            thrust = ax.plot([], [], "-", lw=2, color="tab:red")[0]
            wind = ax.plot([], [], "-", lw=2, color="tab:blue")[0]
            # text positions (frame pixels, top left) of the wind label and the readout
            wtext = self._pixel(fig, ax, -0.57 * L, 1.21 * L)
            text = self._pixel(fig, ax, -0.57 * L, -0.15 * L)
            self._planes.append((ax, body, nozzle, thrust, wind, wtext, text))
        self._status = (int(0.02 * fig.bbox.width), int(0.01 * fig.bbox.height))
        x0 = 0.02 + n_pl * (body_w + 0.01) + 0.06
        w = 0.97 - x0
        tmax = 1.02 * self.constants["burn_time_s"]
        self._hist_axes = []
        for y0, h, traces, ylabel, where in (
            (0.56, 0.38, lay.attitude, "deg", "center left"),  # clear of 90 deg and 0 deg
            (0.1, 0.36, lay.loads, "fraction of limit", "upper right"),
        ):
            ax = fig.add_axes((x0, y0, w, h))
            # all traces of a panel in one collection (one draw call, not one per line); the
            # legend from static stand-ins of the same styles
            colors = [f"C{k}" for k in range(len(traces))]
            for tr, color in zip(traces, colors, strict=True):
                ax.plot([], [], tr.style, color=color, label=tr.label)
            lines = LineCollection(
                [np.zeros((0, 2))] * len(traces),
                colors=colors,
                linestyles=[_LINESTYLE[tr.style] for tr in traces],
                linewidths=1.5,
            )
            ax.add_collection(lines)
            ax.set_xlim(0.0, tmax)
            ax.set_ylabel(ylabel, fontsize=7)
            ax.tick_params(labelsize=7)
            ax.legend(fontsize=6, loc=where)
            self._hist_axes.append((ax, traces, lines))
        self._hist_axes[1][0].set_ylim(0.0, 1.05)
        self._hist_axes[1][0].set_xlabel("t (s)", fontsize=7)
        self._hist_axes[0][0].set_ylim(-5.0, 95.0)
        self._dynamic = [a for p in self._planes for a in p[1:5]] + [
            lines for _, _, lines in self._hist_axes
        ]
        for a in self._dynamic:
            a.set_animated(True)
        self._fig = fig
        self._background()

    @staticmethod
    def _pixel(fig: Any, ax: Any, x: float, y: float) -> tuple[int, int]:
        """(column, row) of data point (x, y) of ``ax`` in the frame (rows from the top)."""
        fig.canvas.draw()  # fixes the aspect-adjusted axes position
        px, py = ax.transData.transform((x, y))
        return int(round(px)), int(round(fig.bbox.height - py))

    def _background(self) -> None:
        c = self._fig.canvas
        c.draw()
        self._bg = c.copy_from_bbox(self._fig.bbox)
        self.redraws += 1

    def _grow_limits(self, h: NDArray[np.float64]) -> bool:
        """Widen the history panels to hold ``h``; True when a limit changed."""
        changed = False
        t_end = h[-1, 0]
        for ax, _, _ in self._hist_axes:
            lo, hi = ax.get_xlim()
            if t_end > hi:
                ax.set_xlim(lo, 1.25 * t_end)
                changed = True
        ax, traces, _ = self._hist_axes[0]
        vals = np.concatenate([h[:, self._col[tr.name]] * tr.factor for tr in traces])
        vals = vals[np.isfinite(vals)]
        if vals.size:
            lo, hi = ax.get_ylim()
            vlo, vhi = float(vals.min()), float(vals.max())
            if vlo < lo or vhi > hi:
                pad = 0.1 * max(vhi - vlo, 10.0)
                ax.set_ylim(min(lo, vlo - pad), max(hi, vhi + pad))
                changed = True
        return changed

    def frame(self, y: NDArray[np.float64], info_row: NDArray[np.float64]) -> NDArray[np.uint8]:
        """RGB frame (H, W, 3) uint8 of state ``y`` and info row ``info_row`` (the history is
        what :meth:`record` was given)."""
        if self._fig is None:
            self._build()
        lay, L, c = self.layout, self.L, self.constants
        row = np.asarray(info_row, dtype=np.float64)[self._history.columns]
        h = self._history.view() if self._history.n else row[None]
        col = self._col

        t = float(row[col["time_s"]])
        shapes = self.shapes(t)
        defl = []
        for pv in lay.planes:
            phi, q = shapes[pv.modes], y[self.q_slices[pv.modes]]
            defl.append(phi @ q if q.size else np.zeros(N_STATIONS))
        peak = max(float(np.abs(w).max()) for w in defl)
        scale = min(DRAWN_PEAK * L / peak, MAX_SCALE) if peak > 1e-9 else 1.0
        lim_deg = np.degrees(c["theta2_limit_rad"])
        texts: list[tuple[str, int, int, NDArray[np.float32]]] = []
        for pv, w, (_, body, nozzle, thrust, wind, wtext, text) in zip(
            lay.planes, defl, self._planes, strict=True
        ):
            th = pv.attitude_offset_rad + float(row[col[pv.attitude]])
            cs, sn = np.cos(th), np.sin(th)
            lat = pv.lateral_sign * scale * w
            body.set_data(self.xs * cs - lat * sn, self.xs * sn + lat * cs)
            # nozzle and thrust along x2: the body axis turned by the gimbal angle
            g = float(row[col[pv.gimbal]])
            a2 = th + g
            ln = 0.12 * L
            nozzle.set_data([0.0, -ln * np.cos(a2)], [0.0, -ln * np.sin(a2)])
            head = 0.05 * L
            thrust.set_data(*_arrow(0, 0, 0.35 * L * np.cos(a2), 0.35 * L * np.sin(a2), head))
            wv = float(row[col[pv.wind]])
            wind.set_data(*_arrow(-0.35 * L, 1.1 * L, -0.35 * L + 0.02 * L * wv, 1.1 * L, head))
            texts.append((f"wind {wv:+.1f} m/s", *wtext, _BLUE))
            texts.append(
                (
                    f"deflection x{scale:.0f}\n"
                    f"tip {float(row[col[pv.tip]]) * 100:+.1f} cm\n"
                    f"{pv.gimbal_label}\n {np.degrees(g):+.2f} deg (+-{lim_deg:.0f})",
                    *text,
                    _BLACK,
                )
            )
        texts.append(
            (
                f"t {t:5.1f} s  h {row[col['altitude_m']] / 1e3:5.1f} km  "
                f"v {row[col['speed_mps']]:4.0f} m/s  wind {row[col['wind_mps']]:4.1f} m/s",
                *self._status,
                _BLACK,
            )
        )
        tt = h[:, 0]
        for _, traces, lines in self._hist_axes:
            segs = []
            for tr in traces:
                v = h[:, col[tr.name]]
                v = np.abs(v) if tr.abs else v
                if tr.limit is not None:
                    v = v / c[tr.limit]
                segs.append(np.column_stack((tt, v * tr.factor)))
            lines.set_segments(segs)
        if self._grow_limits(h):
            self._background()
        fig = self._fig
        fig.canvas.restore_region(self._bg)
        for a in self._dynamic:
            fig.draw_artist(a)
        rgba = np.asarray(fig.canvas.buffer_rgba())
        img = np.empty(rgba.shape[:2] + (3,), dtype=np.uint8)
        for k in range(3):  # three plane copies: 6x faster than rgba[..., :3].copy()
            img[..., k] = rgba[..., k]
        glyphs = _glyphs(TEXT_PT)
        for txt, x, yy, color in texts:
            glyphs.stamp(img, txt, x, yy, color)
        return img

    # -- the env's render() -------------------------------------------------------------
    def render(self, y: NDArray[np.float64], info_row: NDArray[np.float64]) -> Any:
        """The frame (``rgb_array``), or show it in a window and return None (``human``;
        without a display: warn once, draw nothing)."""
        if self.render_mode == "rgb_array":
            return self.frame(y, info_row)
        if self._window is None and not self._warned:
            self._headless = headless_reason()
        if self._headless is not None:
            if not self._warned:
                gym.logger.warn(
                    f"render_mode='human': {self._headless}; nothing is drawn (use "
                    "render_mode='rgb_array', e.g. `flexrocket video`, to record frames)"
                )
                self._warned = True
            return None
        self._show(self.frame(y, info_row))
        return None

    def _show(self, img: NDArray[np.uint8]) -> None:
        import matplotlib.pyplot as plt

        if self._window is None:
            fig, ax = plt.subplots(figsize=self.layout.size_in, dpi=DPI)
            ax.set_axis_off()
            fig.subplots_adjust(0, 0, 1, 1)
            self._window = (fig, ax.imshow(img))
            plt.show(block=False)
        else:
            self._window[1].set_data(img)
        self._window[0].canvas.draw_idle()
        plt.pause(0.001)

    def close(self) -> None:
        """Release the figures (a later frame builds them again)."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
        self._fig = None
        self._window = None


# -- built from an env's core -----------------------------------------------------------------
#: burn-time samples of the 3-D mode shapes the renderer interpolates between
SHAPE_SAMPLES = 9


def _spatial_shapes(core: Any, xs: NDArray[np.float64]) -> tuple[ShapeFn, int]:
    """The 3-D mode shapes along the body over the burn (lateral component of each plane's
    modes, sampled at SHAPE_SAMPLES nominal times and interpolated linearly in time)."""
    src = modal_source(core.vehicle, model_options(core.task.model))
    tb = core.vehicle.propulsion.burn_time_s
    times = np.linspace(0.0, tb, SHAPE_SAMPLES)
    table = [[np.asarray(b.phi(xs)).reshape(xs.size, -1) for b in src.bases_at(t)] for t in times]
    n_pitch = table[0][0].shape[1]
    stacked = [np.stack([row[pl] for row in table]) for pl in (0, 1)]

    def shapes(t: float) -> list[NDArray[np.float64]]:
        s = min(max(t, 0.0), tb) / tb * (SHAPE_SAMPLES - 1)
        i = min(int(s), SHAPE_SAMPLES - 2)
        f = s - i
        return [(1.0 - f) * a[i] + f * a[i + 1] for a in stacked]

    return shapes, n_pitch


def make_renderer(core: Any, render_mode: str) -> RocketRenderer:
    """The renderer of rocket 0 of an env core (:class:`.core.AscentCore`): the layout from
    its info record's names, the shapes from its model (planar basis, or the 3-D modal
    source), the modal coordinates from its state record's ``q`` field."""
    info_names = core.info_record.names
    layout = layout_for(info_names)
    v = core.vehicle
    L = float(v.beam.length_m if hasattr(v, "beam") else v.body.length_m)
    xs = np.linspace(0.0, L, N_STATIONS)
    q = core.model.model.state.slice("q", core.mu)
    if core.modes is not None:  # planar: one basis, frozen shapes
        phi = np.asarray(core.modes.phi(xs)).reshape(N_STATIONS, -1) if core.mu else None
        phi = phi if phi is not None else np.zeros((N_STATIONS, 0))
        return RocketRenderer(
            layout, info_names, L, lambda t: (phi,), (q,), core.constants, render_mode
        )
    shapes, n_pitch = _spatial_shapes(core, xs)
    slices = (slice(q.start, q.start + n_pitch), slice(q.start + n_pitch, q.stop))
    return RocketRenderer(layout, info_names, L, shapes, slices, core.constants, render_mode)
