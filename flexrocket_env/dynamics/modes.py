"""Cantilever assumed modes and their modal integrals (Eqs. 54-58).

The beam is clamped at the gimbal point O (x = 0) and free at the nose (x = L).  Mode shapes
are normalised so that ``int phi_i^2 dm = m1`` for a uniform beam (Eq. 56), i.e.
``int_0^L phi_i^2 dx = L``.  Integrals are computed by Gauss-Legendre quadrature of the shape
functions, so the closed forms of Eqs. 57-58 are an independent check (see the tests).

All integrals here are per unit mass (divided by m1) or per unit length, so that they stay
constant under the uniform mass loss of the paper; multiply by ``m1(t)`` to get b, g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

__all__ = ["cantilever_roots", "sigma", "mode_shape", "CantileverModes", "cantilever_modes"]


def cantilever_roots(n: int) -> NDArray[np.float64]:
    """First ``n`` roots lambda_i of the cantilever equation ``cos(l) cosh(l) = -1``.

    Solved with Brent's method on ``cos(l) + 1/cosh(l) = 0`` (the same roots, bounded
    for large l) in the bracket around ``(2i - 1) pi / 2``.
    """
    if n < 0:
        raise ValueError(f"n: must be >= 0, got {n}")
    roots = np.empty(n)
    for i in range(n):
        c = (2 * i + 1) * math.pi / 2
        roots[i] = brentq(
            lambda x: math.cos(x) + 1.0 / math.cosh(x),
            c - 1.0,
            c + 1.0,
            xtol=1e-15,
            rtol=4 * np.finfo(float).eps,
        )
    return roots


def sigma(lam: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Eq. (55): sigma_i = (cosh l + cos l) / (sinh l + sin l)."""
    lam = np.asarray(lam, dtype=float)
    return (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))


def _one_minus_sigma(lam: NDArray[np.float64]) -> NDArray[np.float64]:
    # 1 - sigma = (sinh l + sin l - cosh l - cos l)/(sinh l + sin l), with sinh - cosh = -e^-l:
    # no cancellation for large l.
    return (-np.exp(-lam) + np.sin(lam) - np.cos(lam)) / (np.sinh(lam) + np.sin(lam))


def mode_shape(lam: float, xi: NDArray[np.float64], deriv: int = 0) -> NDArray[np.float64]:
    """Eq. (54) and its x-derivatives at ``xi = x/L``, in units of (lambda/L)^deriv.

    Evaluated in a form that is accurate for high mode numbers: the hyperbolic part
    ``cosh z - sigma sinh z = (e^z (1 - sigma) + e^-z (1 + sigma)) / 2``.
    """
    z = lam * np.asarray(xi, dtype=float)
    s = float(sigma(lam))
    oms = float(_one_minus_sigma(np.asarray(lam)))
    ez, emz = np.exp(z - lam) * math.exp(lam) if lam < 700 else np.exp(z), np.exp(-z)
    ch_m_ssh = 0.5 * (ez * oms + emz * (1.0 + s))  # cosh z - s sinh z
    sh_m_sch = 0.5 * (ez * oms - emz * (1.0 + s))  # sinh z - s cosh z
    c, sn = np.cos(z), np.sin(z)
    d = deriv % 4
    if d == 0:
        return ch_m_ssh - c + s * sn
    if d == 1:
        return sh_m_sch + sn + s * c
    if d == 2:
        return ch_m_ssh + c - s * sn
    return sh_m_sch - sn - s * c


@dataclass(frozen=True)
class CantileverModes:
    """Shape data of ``mu`` cantilever modes of a uniform beam of length ``L``.

    Attributes (arrays of length mu unless noted; dimensionless unless noted)
    ----------
    lam : roots lambda_i.
    phi_tip, phi_mid : phi_i(L), phi_i(L/2).
    b_hat : b_i / m1 = (1/L) int phi_i dx  (Eq. 57 divided by m1).
    g_hat : g_i / (m1 L) = (1/L^2) int x phi_i dx  (Eq. 58 divided by m1 L).
    e_hat : (mu, mu) int phi_i phi_j dm / m1 (Eq. 56: identity).
    curv_root : phi_i''(0) L^2 (root curvature per unit q, times L^2).
    kg_tip : (mu, mu) L * (6/(5L)) phi_i(L) phi_j(L): Eq. 65's tip-load geometric stiffness
        per unit thrust, times L.
    kg_axial : (mu, mu) L * int_0^L (1 - x/L) phi_i' phi_j' dx: geometric stiffness per unit
        thrust of an inertia-relieved axial load N(x) = T (1 - x/L), times L.
    """

    length_m: float
    lam: NDArray[np.float64]
    phi_tip: NDArray[np.float64]
    phi_mid: NDArray[np.float64]
    b_hat: NDArray[np.float64]
    g_hat: NDArray[np.float64]
    e_hat: NDArray[np.float64]
    curv_root: NDArray[np.float64]
    kg_tip: NDArray[np.float64]
    kg_axial: NDArray[np.float64]

    @property
    def n(self) -> int:
        """Number of modes mu."""
        return int(self.lam.size)

    def phi(self, x_m: NDArray[np.float64] | float, deriv: int = 0) -> NDArray[np.float64]:
        """Mode shapes (or derivatives, in 1/m^deriv) at stations ``x_m``: shape (..., mu)."""
        x = np.asarray(x_m, dtype=float)
        if np.any((x < 0) | (x > self.length_m * (1 + 1e-12))):
            raise ValueError(f"x_m: stations must lie in [0, {self.length_m}] m")
        xi = x / self.length_m
        out = (
            np.stack(
                [mode_shape(lv, xi, deriv) * (lv / self.length_m) ** deriv for lv in self.lam],
                axis=-1,
            )
            if self.n
            else np.zeros(x.shape + (0,))
        )
        return out

    def stiffness_from_ei(self, ei_Nm2: float) -> NDArray[np.float64]:
        """Modal stiffness k_i = int EI phi_i''^2 dx = lambda_i^4 EI / L^3 (N/m)."""
        return self.lam**4 * ei_Nm2 / self.length_m**3


@lru_cache(maxsize=64)
def _cantilever_modes(n: int, length_m: float, n_quad: int) -> CantileverModes:
    lam = cantilever_roots(n)
    xg, wg = np.polynomial.legendre.leggauss(n_quad)
    # composite Gauss-Legendre on 8 panels of [0, 1]: exact to ~1e-15 for these shapes
    panels = 8
    xi = ((np.arange(panels)[:, None] + (xg[None, :] + 1) / 2) / panels).ravel()
    w = np.tile(wg / (2 * panels), panels)
    phi = np.stack([mode_shape(lv, xi, 0) for lv in lam], axis=-1) if n else np.zeros((xi.size, 0))
    dphi = (
        np.stack([mode_shape(lv, xi, 1) * lv for lv in lam], axis=-1)
        if n
        else np.zeros((xi.size, 0))
    )  # d phi / d xi
    b_hat = w @ phi
    g_hat = (w * xi) @ phi
    e_hat = phi.T @ (w[:, None] * phi)
    # L int (1 - x/L) phi_i' phi_j' dx = int_0^1 (1 - xi) dphi_i/dxi dphi_j/dxi dxi
    kg_axial = dphi.T @ ((w * (1 - xi))[:, None] * dphi)
    one = np.ones(1)
    tip = np.array([mode_shape(lv, one, 0)[0] for lv in lam])
    mid = np.array([mode_shape(lv, 0.5 * one, 0)[0] for lv in lam])
    curv = np.array([mode_shape(lv, 0 * one, 2)[0] * lv**2 for lv in lam])
    kg_tip = 1.2 * np.outer(tip, tip)
    for a in (lam, tip, mid, b_hat, g_hat, e_hat, curv, kg_tip, kg_axial):
        a.setflags(write=False)
    return CantileverModes(length_m, lam, tip, mid, b_hat, g_hat, e_hat, curv, kg_tip, kg_axial)


def cantilever_modes(n: int, length_m: float, n_quad: int = 24) -> CantileverModes:
    """Shape data of the first ``n`` cantilever modes of a uniform beam (cached)."""
    if n < 0:
        raise ValueError(f"n: must be >= 0, got {n}")
    if not length_m > 0:
        raise ValueError(f"length_m: must be > 0, got {length_m}")
    return _cantilever_modes(int(n), float(length_m), int(n_quad))
