"""Drawing of one rocket: bent body (deflection exaggerated), nozzle, thrust, wind, history.

matplotlib (Agg canvas) is imported only when a frame is drawn.  ``human`` mode shows the
frame in a matplotlib window when an interactive backend is available.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..dynamics import layout as ix
from ..dynamics.modes import CantileverModes
from . import _kernels as K

__all__ = ["RocketRenderer"]


class RocketRenderer:
    """Draw frames of one rocket; keeps its own matplotlib figure."""

    def __init__(self, modes: CantileverModes, length_m: float, theta2_limit: float) -> None:
        self.modes = modes
        self.L = length_m
        self.lim = theta2_limit
        self.xs = np.linspace(0.0, length_m, 41)
        self.phi = modes.phi(self.xs) if modes.n else np.zeros((41, 0))
        self._fig: Any = None
        self._window: Any = None

    def _figure(self) -> Any:
        if self._fig is None:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._fig = Figure(figsize=(6.4, 4.8), dpi=80)
            FigureCanvasAgg(self._fig)
        return self._fig

    def frame(
        self,
        y: NDArray[np.float64],
        info: NDArray[np.float64],
        history: NDArray[np.float64],
        qalpha_limit: float,
        bending_limit: float,
    ) -> NDArray[np.uint8]:
        """RGB frame (H, W, 3) uint8 of state ``y`` with diagnostics ``info`` (layout of
        :mod:`._kernels`) and ``history`` rows (t, theta1, ref, qalpha, root moment)."""
        fig = self._figure()
        fig.clear()
        ax = fig.add_axes((0.05, 0.08, 0.42, 0.86))
        mu = self.modes.n
        q = y[ix.NQ0 : ix.NQ0 + mu]
        w = self.phi @ q if mu else np.zeros_like(self.xs)
        peak = float(np.abs(w).max())
        scale = 0.08 * self.L / peak if peak > 1e-9 else 1.0
        scale = min(scale, 1000.0)
        th = y[ix.TH1]
        c, s = np.cos(th), np.sin(th)
        bx = self.xs * c - scale * w * s
        by = self.xs * s + scale * w * c
        ax.plot(bx, by, "-", lw=6, color="0.35", solid_capstyle="round")
        # nozzle and thrust vector (along x2 = x1 turned by theta2)
        a2 = th + y[ix.TH2]
        ln = 0.12 * self.L
        ax.plot([0, -ln * np.cos(a2)], [0, -ln * np.sin(a2)], "-", lw=4, color="k")
        ax.annotate(
            "",
            xy=(0.35 * self.L * np.cos(a2), 0.35 * self.L * np.sin(a2)),
            xytext=(0, 0),
            arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 2},
        )
        wind = info[K.IN.wind_mps]
        ax.annotate(
            "",
            xy=(-0.4 * self.L + wind * 0.02 * self.L, 1.05 * self.L),
            xytext=(-0.4 * self.L, 1.05 * self.L),
            arrowprops={"arrowstyle": "->", "color": "tab:blue", "lw": 2},
        )
        ax.text(
            -0.55 * self.L, 1.12 * self.L, f"wind {wind:+.1f} m/s", color="tab:blue", fontsize=8
        )
        ax.text(
            -0.55 * self.L,
            -0.3 * self.L,
            f"t = {info[K.IN.time_s]:5.1f} s  h = {info[K.IN.altitude_m] / 1e3:5.1f} km\n"
            f"deflection x{scale:.0f} (tip {info[K.IN.tip_deflection_m] * 100:+.1f} cm)\n"
            f"nozzle {np.degrees(y[ix.TH2]):+.2f} deg (limit {np.degrees(self.lim):.0f})",
            fontsize=8,
            family="monospace",
        )
        ax.set_xlim(-0.6 * self.L, 0.8 * self.L)
        ax.set_ylim(-0.4 * self.L, 1.2 * self.L)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        h = history if history.size else np.zeros((1, 5))
        a1 = fig.add_axes((0.57, 0.56, 0.4, 0.38))
        a1.plot(h[:, 0], np.degrees(h[:, 1]), label="pitch")
        a1.plot(h[:, 0], np.degrees(h[:, 2]), "--", label="program")
        a1.set_ylabel("deg", fontsize=8)
        a1.legend(fontsize=7)
        a1.tick_params(labelsize=7)
        a2x = fig.add_axes((0.57, 0.1, 0.4, 0.36))
        a2x.plot(h[:, 0], h[:, 3] / qalpha_limit, label="q alpha / limit")
        a2x.plot(h[:, 0], np.abs(h[:, 4]) / bending_limit, label="|M root| / limit")
        a2x.set_ylim(0, 1.05)
        a2x.set_xlabel("t (s)", fontsize=8)
        a2x.legend(fontsize=7)
        a2x.tick_params(labelsize=7)
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        return img

    def show(self, img: NDArray[np.uint8]) -> None:
        """Show a frame in a window (interactive matplotlib backend), if one is available."""
        import matplotlib.pyplot as plt

        if self._window is None:
            fig, ax = plt.subplots()
            ax.set_axis_off()
            self._window = (fig, ax.imshow(img))
            plt.show(block=False)
        else:
            self._window[1].set_data(img)
        self._window[0].canvas.draw_idle()
        plt.pause(0.001)

    def close(self) -> None:
        """Release the figures."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
        self._fig = None
        self._window = None
