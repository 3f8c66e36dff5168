"""Frozen-time linearisation of the order-n dynamics by central differences.

At a flight time ``t`` and operating point ``(y, u, wind)`` the kernel's state derivative
``f(t, y, u, wind)`` (:func:`.kernel.rhs`) is expanded to first order,
``d(dy)/dt = A dy + B [du, dwind]``, holding t (and so mass, thrust and frequencies) frozen,
as launch-vehicle autopilots are designed.  Steps are scaled per entry
(``h_j = eps * max(|y_j|, scale_j)``) and the central difference is exact for quadratic
terms, so the truncation error is O(h^2) relative.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from . import layout as ix
from .kernel import rhs

__all__ = ["central_jacobian", "jacobians", "operating_steps", "state_scales"]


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


def central_jacobian(
    f: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    x: NDArray[np.float64],
    steps: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``J[:, j] = (f(x + h_j e_j) - f(x - h_j e_j)) / (2 h_j)`` with ``h = steps``; ``f``
    must return a new array (or one it does not reuse) for every call."""
    x = np.asarray(x, dtype=float)
    cols = []
    for j in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp[j] += steps[j]
        xm[j] -= steps[j]
        fp = np.array(f(xp), dtype=float)
        cols.append((fp - np.asarray(f(xm), dtype=float)) / (2 * steps[j]))
    return np.stack(cols, axis=1)


def operating_steps(
    p: NDArray[np.float64], z: NDArray[np.float64], eps: float
) -> NDArray[np.float64]:
    """Steps ``eps * max(|z_j|, scale_j)`` for ``z = (y, u, wind)``: the state scales of
    :func:`state_scales`, 1 for the input and the wind."""
    return eps * np.maximum(np.abs(z), np.concatenate([state_scales(p), [1.0, 1.0]]))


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

    def f(z: NDArray[np.float64]) -> NDArray[np.float64]:
        tau = rhs(t, z[:n].copy(), p, mode, float(z[n]), float(z[n + 1]), d)
        return np.append(d, tau)

    z = np.concatenate([y, [u, wind]])
    J = central_jacobian(f, z, operating_steps(p, z, eps))
    A, B, dtau = J[:n, :n], J[:n, n:], J[n]
    return A, B, dtau
