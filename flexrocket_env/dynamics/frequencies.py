"""Bending frequencies: clamped natural, thrust-softened effective, and free-flight.

* natural: the clamped cantilever modes with the current mass, w_i^2 = k_i / m1(t)
  (uniform mass loss keeps k_i, so frequencies rise as mass burns; physics notes item 9).
* effective: the clamped modes with the thrust-induced geometric stiffness,
  eig(K - T Kg) / m1 (Eq. 65 with erratum 2, or the axial-load form).
* free-flight: the coupled system, nozzle locked, no thrust or aerodynamics, about the
  undeformed state: the generalized eigenproblem of the modal stiffness and the condensed modal
  mass E1 - A1 M_rr^-1 A1^T, with M_rr the rigid inertia of body and nozzle about O.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import eigh

from . import layout as ix
from .loads import body_mass, thrust


def _blocks(p: NDArray[np.float64], t: float) -> tuple[int, float, NDArray, NDArray]:
    mu = int(p[ix.MU])
    o = ix.offsets(mu)
    return mu, body_mass(t, p), p[o["K"]], p[o["KG"]].reshape(mu, mu)


def natural_hz(p: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """Clamped natural frequencies at time t (Hz), shape (mu,)."""
    mu, m1, k, _ = _blocks(p, t)
    return np.sqrt(k / m1) / (2 * np.pi)


def effective_hz(p: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """Clamped frequencies with the thrust geometric stiffness at time t (Hz), ascending.

    A negative eigenvalue (buckled under thrust) is reported as 0 Hz.
    """
    mu, m1, k, kg = _blocks(p, t)
    if mu == 0:
        return np.zeros(0)
    lam = np.linalg.eigvalsh(np.diag(k) - thrust(t, p) * kg) / m1
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)


def free_flight_hz(p: NDArray[np.float64], t: float, theta2: float = 0.0) -> NDArray[np.float64]:
    """Coupled free-free elastic frequencies (nozzle locked at ``theta2``) at time t (Hz)."""
    mu, m1, k, _ = _blocks(p, t)
    if mu == 0:
        return np.zeros(0)
    o = ix.offsets(mu)
    L, m2, r2, J2 = p[ix.L], p[ix.M2], p[ix.R2], p[ix.J2]
    b = m1 * p[o["BH"]]
    g = m1 * L * p[o["GH"]]
    c, s = np.cos(theta2), np.sin(theta2)
    # rigid inertia about O in frame 1: body (Eq. 61 at q = 0) + nozzle (W^t M2 W, Eq. 66)
    m2f = np.array([[m2, 0, 0], [0, m2, -m2 * r2], [0, -m2 * r2, J2]])
    Wm = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
    Mrr = np.array([[m1, 0, 0], [0, m1, 0.5 * m1 * L], [0, 0.5 * m1 * L, m1 * L**2 / 3]])
    Mrr = Mrr + Wm.T @ m2f @ Wm
    A = np.zeros((mu, 3))
    A[:, 1], A[:, 2] = b, g
    Mq = m1 * np.eye(mu) - A @ np.linalg.solve(Mrr, A.T)
    lam = eigh(np.diag(k), Mq, eigvals_only=True)
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
