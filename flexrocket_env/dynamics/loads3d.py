"""3-D external loads: air data and the generalised Eq. (64) aerodynamics.

Atmosphere (Eq. 73), thrust, mass flow and body mass come from :mod:`.loads` unchanged (the
3-D parameter vector shares the planar scalar block).  Here the planar ``alpha`` becomes the
*total* angle of attack ``alpha_t = atan2(|(ua2, ua3)|, ua1)`` of the air-relative velocity
of O in frame 1, and the normal force acts in the plane of incidence along
``e_n = (0, n2, n3) = (0, ua2, ua3)/|(ua2, ua3)|``; with ``cy_alpha < 0`` it opposes the
lateral velocity.  The printed moment acts about ``e_m = x1 x e_n = (0, -n3, n2)``.  In the
pitch plane (ua3 = 0) this is exactly the planar Eq. (64): ``alpha_t n2 = alpha``.

With the option ``alpha_point = center_of_pressure`` (flag ``layout3d.ALPHA_CP3``,
FlexRocket3D-v2) the force takes the air data of the deformed body at the centre of pressure
instead
(:func:`air_data3d_at`, :func:`cp_state`), the planar :func:`.loads.air_data_at` in both
lateral planes (docs/paper-notes.md, "FlexRocket-v1 fidelity terms"); as in the plane the
force keeps its frame-1 directions (the normal force along ``e_n`` of the local incidence, the
axial force along x1: the tilt with the local slope, a follower-force term, is not modelled).
"""

from __future__ import annotations

import math

import numpy as np

from . import layout as ix
from . import layout3d as lx
from ._jit import njit
from .loads import density

__all__ = ["air_data3d", "air_data3d_at", "aero3d", "cp_state"]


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
def air_data3d_at(
    C: np.ndarray,
    vel: np.ndarray,
    omg: np.ndarray,
    height: float,
    p: np.ndarray,
    wind: np.ndarray,
    r0: float,
    r1: float,
    r2: float,
    e0: float,
    e1: float,
    e2: float,
    sy: float,
    sz: float,
) -> tuple[float, float, float, float]:
    """(qbar Pa, alpha_t rad, n2, n3) of the body point at r = (r0, r1, r2) (m, frame 1, the
    deformed position) moving elastically at e = (e0, e1, e2) (m/s), whose section is turned
    by the elastic slopes sy = d w_y / dx (about z1) and sz = d w_z / dx (about -y1).

    Eq. (8) for the particle at r: v = v^O + w x r + Phi qdot, relative to the air
    ``v - C^t wind``; in the section's axes ``R^t v`` with R = exp(skew(rho)),
    rho = (0, -sz, sy) (the rotation of the accelerometer's deformed axes, envs/_kernels3d.py);
    alpha_t, e_n from those local components as :func:`air_data3d`; qbar the local one
    (density at the height of O, as the planar :func:`.loads.air_data_at`).  In the pitch plane
    (w = w3 z1, r = (x, d, 0), sz = 0): alpha_t n2 = atan2(ua2 + w x + d_dot, ua1 - w d) - sy,
    the planar air data at the centre of pressure.
    """
    ua0 = vel[0] - (C[0, 0] * wind[0] + C[1, 0] * wind[1] + C[2, 0] * wind[2])
    ua1 = vel[1] - (C[0, 1] * wind[0] + C[1, 1] * wind[1] + C[2, 1] * wind[2])
    ua2 = vel[2] - (C[0, 2] * wind[0] + C[1, 2] * wind[1] + C[2, 2] * wind[2])
    w0, w1, w2 = omg[0], omg[1], omg[2]
    # Eq. (8): v^O + w x r + Phi qdot, air-relative, frame 1
    v0 = ua0 + (w1 * r2 - w2 * r1) + e0
    v1 = ua1 + (w2 * r0 - w0 * r2) + e1
    v2 = ua2 + (w0 * r1 - w1 * r0) + e2
    # R^t v = v - sa (rho x v) + ca rho x (rho x v) (Rodrigues), rho = (0, ry, rz)
    ry, rz = -sz, sy
    th2 = ry * ry + rz * rz
    if th2 > 1e-16:
        th = math.sqrt(th2)
        sa, ca = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    else:
        sa, ca = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    x0, x1, x2 = ry * v2 - rz * v1, rz * v0, -ry * v0  # rho x v
    xx0, xx1, xx2 = ry * x2 - rz * x1, rz * x0, -ry * x0  # rho x (rho x v)
    l0 = v0 - sa * x0 + ca * xx0
    l1 = v1 - sa * x1 + ca * xx1
    l2 = v2 - sa * x2 + ca * xx2
    vp = math.sqrt(l1 * l1 + l2 * l2)
    vv = l0 * l0 + vp * vp
    alpha = math.atan2(vp, l0) if vv > 0.0 else 0.0
    n2, n3 = (l1 / vp, l2 / vp) if vp > 0.0 else (0.0, 0.0)
    return 0.5 * density(height, p) * vv, alpha, n2, n3


@njit
def cp_state(
    md: np.ndarray, o_cp: int, o_sl: int, y: np.ndarray, p: np.ndarray
) -> tuple[float, float, float, float, float, float, float, float]:
    """The deformed centre of pressure from the modal data ``md`` (shapes at ``o_cp``, slopes
    at ``o_sl``, each (3, mu) C-ordered): r = (x_cp, 0, 0) + Phi(x_cp) q (Eq. 7), its elastic
    velocity Phi(x_cp) qdot and the slopes (sy, sz) = (d w_y/dx, d w_z/dx) = Phi'(x_cp) q."""
    mu = int(p[lx.MU3])
    q0, qd0 = lx.NQ0, lx.NQ0 + mu
    r0, r1, r2 = p[ix.XCP], 0.0, 0.0
    e0 = e1 = e2 = sy = sz = 0.0
    for i in range(mu):
        qi, qdi = y[q0 + i], y[qd0 + i]
        a0, a1, a2 = md[o_cp + i], md[o_cp + mu + i], md[o_cp + 2 * mu + i]
        r0 += a0 * qi
        r1 += a1 * qi
        r2 += a2 * qi
        e0 += a0 * qdi
        e1 += a1 * qdi
        e2 += a2 * qdi
        sy += md[o_sl + mu + i] * qi
        sz += md[o_sl + 2 * mu + i] * qi
    return r0, r1, r2, e0, e1, e2, sy, sz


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
