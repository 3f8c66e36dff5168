"""3-D external loads: air data and the generalised Eq. (64) aerodynamics.

Atmosphere (Eq. 73), thrust, mass flow and body mass come from :mod:`.loads` unchanged (the
3-D parameter vector shares the planar scalar block).  Here the planar ``alpha`` becomes the
*total* angle of attack ``alpha_t = atan2(|(ua2, ua3)|, ua1)`` of the air-relative velocity
of O in frame 1, and the normal force acts in the plane of incidence along
``e_n = (0, n2, n3) = (0, ua2, ua3)/|(ua2, ua3)|``; with ``cy_alpha < 0`` it opposes the
lateral velocity.  The printed moment acts about ``e_m = x1 x e_n = (0, -n3, n2)``.  In the
pitch plane (ua3 = 0) this is exactly the planar Eq. (64): ``alpha_t n2 = alpha``.
"""

from __future__ import annotations

import math

import numpy as np

from . import layout as ix
from . import layout3d as lx
from ._jit import njit
from .loads import density

__all__ = ["air_data3d", "aero3d"]


@njit
def air_data3d(
    C: np.ndarray, vel: np.ndarray, height: float, p: np.ndarray, wind: np.ndarray
) -> tuple[float, float, float, float]:
    """(qbar Pa, alpha_t rad, n2, n3) for inertial wind ``wind`` (3,) m/s.

    Air-relative velocity of O in frame 1: ``ua = v^O - C^t wind``.
    """
    ua0 = vel[0] - (C[0, 0] * wind[0] + C[1, 0] * wind[1] + C[2, 0] * wind[2])
    ua1 = vel[1] - (C[0, 1] * wind[0] + C[1, 1] * wind[1] + C[2, 1] * wind[2])
    ua2 = vel[2] - (C[0, 2] * wind[0] + C[1, 2] * wind[1] + C[2, 2] * wind[2])
    vp = math.sqrt(ua1 * ua1 + ua2 * ua2)
    v2 = ua0 * ua0 + vp * vp
    alpha = math.atan2(vp, ua0) if v2 > 0.0 else 0.0
    n2, n3 = (ua1 / vp, ua2 / vp) if vp > 0.0 else (0.0, 0.0)
    return 0.5 * density(height, p) * v2, alpha, n2, n3


@njit
def aero3d(
    qbar: float, alpha_t: float, n2: float, n3: float, p: np.ndarray
) -> tuple[float, float, float]:
    """Axial force (N, along x1), normal force (N, along e_n) and printed moment (N m, e_m).

    ``Cx = cx0 + cx_alpha a`` with ``a`` the pitch-plane component ``alpha_t n2`` (option
    ``signed_pitch``) or ``alpha_t`` (``total``); ``Cy = cy_alpha alpha_t``; printed moment
    ``qbar As (Lm Cm + 0.0212 L alpha_t)`` (Eq. 64).
    """
    a = alpha_t * p[ix.ASCALE]
    qs = qbar * p[ix.AS]
    ax = a * n2 if p[lx.O_AXALPHA] == 0.0 else a
    fx = qs * (p[ix.CX0] + p[ix.CXA] * ax)
    fn = qs * p[ix.CYA] * a
    mp = qs * (p[ix.LM] * p[ix.CMA] * a + p[ix.CMX] * p[ix.L] * a)
    return fx, fn, mp
