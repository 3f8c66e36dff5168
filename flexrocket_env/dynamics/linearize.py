"""Frozen-time linearisation of the order-n dynamics by central differences.

At a flight time ``t`` and operating point ``(y, u, wind)`` the kernel's state derivative
``f(t, y, u, wind)`` (:func:`.kernel.rhs`) is expanded to first order,
``d(dy)/dt = A dy + B [du, dwind]``, holding t (and so mass, thrust and frequencies) frozen,
as launch-vehicle autopilots are designed.  Steps are scaled per entry
(``h_j = eps * max(|y_j|, scale_j)``) and the central difference is exact for quadratic
terms, so the truncation error is O(h^2) relative.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import layout as ix
from .kernel import rhs

__all__ = ["jacobians", "state_scales"]


def state_scales(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Typical magnitude of each state entry (floor of the difference step)."""
    mu = int(p[ix.MU])
    s = np.ones(ix.state_size(mu))
    s[ix.X] = s[ix.Y] = 100.0
    s[ix.U1] = s[ix.U2] = 10.0
    s[ix.TH1] = s[ix.TH2] = 0.01
    s[ix.W] = s[ix.TH2D] = 0.01
    s[ix.NQ0 :] = 1e-3
    return s


def jacobians(
    p: NDArray[np.float64],
    t: float,
    y: NDArray[np.float64],
    mode: int,
    u: float,
    wind: float = 0.0,
    eps: float = 1e-6,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Jacobians of the state derivative and of the gimbal torque at ``(t, y, u, wind)``.

    Returns
    -------
    A : (n, n) d f / d y.
    B : (n, 2) d f / d (u, wind), u the mode's input (theta2_ddot or torque).
    D_tau : (n + 2,) gradient of the gimbal torque with respect to (y, u, wind).
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    d = np.empty(n)
    A = np.empty((n, n))
    B = np.empty((n, 2))
    dtau = np.empty(n + 2)
    scales = state_scales(p)
    for j in range(n):
        h = eps * max(abs(y[j]), scales[j])
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        tp = rhs(t, yp, p, mode, u, wind, d)
        fp = d.copy()
        tm = rhs(t, ym, p, mode, u, wind, d)
        A[:, j] = (fp - d) / (2 * h)
        dtau[j] = (tp - tm) / (2 * h)
    for k, (base, sc) in enumerate(((u, 1.0), (wind, 1.0))):
        h = eps * max(abs(base), sc)
        args_p = [u, wind]
        args_m = [u, wind]
        args_p[k] += h
        args_m[k] -= h
        tp = rhs(t, y, p, mode, args_p[0], args_p[1], d)
        fp = d.copy()
        tm = rhs(t, y, p, mode, args_m[0], args_m[1], d)
        B[:, k] = (fp - d) / (2 * h)
        dtau[n + k] = (tp - tm) / (2 * h)
    return A, B, dtau
