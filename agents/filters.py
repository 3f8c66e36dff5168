"""Discrete filters of the autopilots, batch-first: one filter state per row of a batch.

:class:`Biquad` realises a discrete transfer function of order <= 2 (python-control ``tf``)
in direct form II transposed over N rows at once; the scalar case is N = 1.  The
constructors :func:`bending_filter_tf` (the PID's low-pass or notch on the rate gyro) and
:func:`lowpass_tf` (a second-order low-pass, e.g. of a residual policy's output) design the
continuous prototype and discretise it at the control rate (Tustin, prewarped at the filter
frequency, capped just below Nyquist).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Biquad", "bending_filter_tf", "lowpass_tf"]


def _tustin(F: Any, w: float, dt: float) -> Any:
    import control

    return control.c2d(F, dt, method="tustin", prewarp_frequency=min(w, 0.99 * math.pi / dt))


def lowpass_tf(hz: float, zeta: float, dt: float) -> Any:
    """F(s) = w^2 / (s^2 + 2 zeta w s + w^2), w = 2 pi hz, discretised at ``dt`` (s)."""
    import control

    w = 2.0 * math.pi * hz
    return _tustin(control.tf([w * w], [1.0, 2.0 * zeta * w, w * w]), w, dt)


def bending_filter_tf(kind: str, hz: float, zeta: float, notch_depth: float, dt: float) -> Any:
    """The bending filter as a discrete python-control ``tf`` at ``dt`` (s).

    ``kind``: ``lowpass`` (:func:`lowpass_tf`), ``notch``
    F(s) = (s^2 + 2 zeta d w s + w^2) / (s^2 + 2 zeta w s + w^2) with d = ``notch_depth``,
    or ``none`` (unit gain).
    """
    import control

    if kind == "none":
        return control.tf([1.0], [1.0], dt)
    w = 2 * math.pi * hz
    if kind == "lowpass":
        # F(s) = w^2 / (s^2 + 2 zeta w s + w^2)
        F = control.tf([w * w], [1.0, 2 * zeta * w, w * w])
    elif kind == "notch":
        F = control.tf([1.0, 2 * zeta * notch_depth * w, w * w], [1.0, 2 * zeta * w, w * w])
    else:
        raise ValueError(f"kind: must be lowpass, notch or none, got {kind!r}")
    return _tustin(F, w, dt)


class Biquad:
    """Direct form II transposed realisation of a discrete tf of order <= 2, over N rows.

    Parameters
    ----------
    tf : discrete SISO transfer function (python-control), numerator and denominator of
        degree <= 2.
    n : number of rows N (independent filter states).
    """

    def __init__(self, tf: Any, n: int = 1) -> None:
        num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
        den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
        m = max(num.size, den.size)
        if m > 3:
            raise ValueError(f"tf: order {m - 1} > 2 is not a biquad")
        num = np.concatenate([np.zeros(m - num.size), num]) / den[0]
        den = np.concatenate([np.zeros(m - den.size), den]) / den[0]
        num = np.concatenate([num, np.zeros(3 - m)])
        den = np.concatenate([den, np.zeros(3 - m)])
        self.b = tuple(float(v) for v in num)
        self.a = tuple(float(v) for v in den)
        self.n = int(n)
        self.s1 = np.zeros(self.n)
        self.s2 = np.zeros(self.n)

    @property
    def dc_gain(self) -> float:
        """Gain at z = 1."""
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        return (b0 + b1 + b2) / (1.0 + a1 + a2)

    def reset(self, x0: NDArray[np.float64] | float = 0.0, mask: NDArray[np.bool_] | None = None):
        """Start the rows in ``mask`` (default all) at the steady state of a constant input
        ``x0`` (a number or one value per row)."""
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        rows = np.ones(self.n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        x = np.broadcast_to(np.asarray(x0, dtype=np.float64), (self.n,))[rows]
        y = self.dc_gain * x
        self.s2[rows] = b2 * x - a2 * y
        self.s1[rows] = b1 * x - a1 * y + self.s2[rows]

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """One step of every row: input (N,), output (N,)."""
        b0, b1, b2 = self.b
        _, a1, a2 = self.a
        y = b0 * x + self.s1
        self.s1 = b1 * x - a1 * y + self.s2
        self.s2 = b2 * x - a2 * y
        return y
