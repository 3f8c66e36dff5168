"""Bending moments along the body by force summation (the mode-acceleration method).

The modal root moment ``sum_i EI_i phi_i''(0) q_i`` converges slowly with the number of
modes (docs/paper-notes.md).  Summing the loads on the part of the beam forward of a station
instead converges with the accelerations, which the order-n solve gives exactly for the
model: at station x,

    M(x) = sum over the loads forward of x of [(r - r(x)) x (f_ext - a dm)]_z

with r = (xi, d(xi)) the particle position in frame 1, a its acceleration (Eq. 10:
a_O + alpha x r - w^2 r + 2 w x d_dot + d_ddot) and f_ext the external loads, placed exactly
where the kernel applies them: gravity on every particle (``distributed``) or the weight at
(L/2, 0) (``midpoint``); the aerodynamic force at (x_cp, 0) (``normal_force``) or at L/2 with
the printed moment as a couple there (``printed``); the thrust at (L/2, w(L/2)) (``centroid``)
or on the nozzle (``gimbal``: not on the beam); the jet-damping couple on the aft end.  The
sign is that of EI w'': a load +P along y1 at the tip gives M(x) = P (L - x).  At the root,
M(0) is the torque the nozzle's hinge takes (the gimbal torque), an identity of the equations
of motion that the tests use as a check.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from . import layout as ix
from .basis import ModeBasis, default_shapes
from .kernel import rhs
from .loads import aero_force, air_data, body_mass, mass_flow, thrust

__all__ = ["bending_moments"]


def bending_moments(
    t: NDArray[np.float64] | float,
    y: NDArray[np.float64],
    p: NDArray[np.float64],
    mode: int,
    u: NDArray[np.float64] | float,
    wind: float,
    x_m: NDArray[np.float64],
    n_quad: int = 24,
    *,
    basis: ModeBasis | None = None,
) -> NDArray[np.float64]:
    """Bending moment (N m) at stations ``x_m`` (shape (k,), m from O) for states ``y``.

    Parameters
    ----------
    t : time (s), scalar or shape (n,).
    y : states, shape (n_state,) or (n, n_state).
    p : packed parameters (:func:`.layout.pack`).
    mode, u, wind : kernel mode, its input (scalar or (n,)) and the wind, as for
        :func:`.kernel.rhs`.
    x_m : stations in [0, L].
    n_quad : Gauss-Legendre points over the part forward of each station (24 reproduce
        64 to 1e-12 for the paper vehicles).
    basis : the mode basis ``p`` was packed from (default :func:`.basis.default_shapes`).

    Returns
    -------
    (n, k) moments, or (k,) for a single state.
    """
    Y = np.atleast_2d(np.asarray(y, dtype=float))
    n = Y.shape[0]
    T_ = np.broadcast_to(np.asarray(t, dtype=float), (n,))
    U_ = np.broadcast_to(np.asarray(u, dtype=float), (n,))
    x = np.asarray(x_m, dtype=float)
    mu, L = int(p[ix.MU]), float(p[ix.L])
    if np.any((x < 0) | (x > L)):
        raise ValueError(f"x_m: stations must lie in [0, {L}] m")
    modes = default_shapes(mu, L) if basis is None else basis
    xg, wg = np.polynomial.legendre.leggauss(n_quad)
    # Gauss-Legendre on [x_s, L] for each station s: the integrand is smooth there
    xi = x[:, None] + 0.5 * (L - x[:, None]) * (xg[None, :] + 1)  # (k, nq)
    wq = 0.5 * (L - x[:, None]) * wg[None, :]
    phi = modes.phi(xi)  # (k, nq, mu)
    phi_mid = modes.phi(0.5 * L)
    phi_x = modes.phi(x)  # (k, mu)
    out = np.empty((n, x.size))
    dy = np.empty(Y.shape[1])
    q0, qd0 = ix.NQ0, ix.NQ0 + mu
    for k in range(n):
        tk, yk = float(T_[k]), Y[k]
        rhs(tk, yk, p, mode, float(U_[k]), wind, dy)
        w = yk[ix.W]
        aO1 = dy[ix.U1] - w * yk[ix.U2]  # a_O in frame 1 (Eq. 35)
        aO2 = dy[ix.U2] + w * yk[ix.U1]
        al = dy[ix.W]
        q, qd, qdd = yk[q0:qd0], yk[qd0 : qd0 + mu], dy[qd0 : qd0 + mu]
        d, dd, ddd = phi @ q, phi @ qd, phi @ qdd  # (k, nq)
        rho = body_mass(tk, p) / L
        # Eq. (10): particle acceleration in frame 1
        ax = aO1 - al * d - w * w * xi - 2.0 * w * dd
        ay = aO2 + al * xi - w * w * d + ddd
        g = p[ix.G]
        gx, gy = -g * np.sin(yk[ix.TH1]), -g * np.cos(yk[ix.TH1])
        fx = -rho * ax * wq  # d'Alembert force of each quadrature particle
        fy = -rho * ay * wq
        if p[ix.O_GRAV] != 0.0:
            fx = fx + rho * gx * wq
            fy = fy + rho * gy * wq
        ds = phi_x @ q  # deflection at the stations
        m = np.sum((xi - x[:, None]) * fy - (d - ds[:, None]) * fx, axis=1)
        # point loads (position in frame 1, force, couple), where the kernel applies them
        points: list[tuple[float, float, float, float, float]] = []
        m1 = body_mass(tk, p)
        if p[ix.O_GRAV] == 0.0:
            points.append((0.5 * L, 0.0, m1 * gx, m1 * gy, 0.0))
        qbar, alpha, _, _ = air_data(yk, p, wind)
        fax, fay, maz = aero_force(qbar, alpha, p)
        if p[ix.O_AERO] != 0.0:
            points.append((float(p[ix.XCP]), 0.0, fax, fay, 0.0))
        else:
            points.append((0.5 * L, 0.0, fax, fay, maz - 0.5 * L * fay))
        if p[ix.O_THRUST] == 0.0:
            T = thrust(tk, p)
            th2 = yk[ix.TH2]
            wmid = float(phi_mid @ q) if mu else 0.0
            points.append((0.5 * L, wmid, T * np.cos(th2), T * np.sin(th2), 0.0))
        if p[ix.JETD] != 0.0:
            # jet damping: a couple on the aft end of the beam (at O), so in M(0) only
            s1 = 0.5 * m1 * L
            le = (s1 - p[ix.M2] * p[ix.R2]) / (m1 + p[ix.M2]) + p[ix.EXIT]
            points.append((0.0, 0.0, 0.0, 0.0, -mass_flow(tk, p) * le * le * w))
        for px, py, Fx, Fy, C in points:
            fwd = (px > x) | ((px == 0.0) & (x == 0.0))
            m += np.where(fwd, (px - x) * Fy - (py - ds) * Fx + C, 0.0)
        out[k] = m
    return out[0] if np.ndim(y) == 1 else out
