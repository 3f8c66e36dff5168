"""Order-n equations of the planar flexible rocket with a gimballed nozzle.

Body 1 is the beam (frame 1 at the gimbal point O), body 2 the rigid nozzle hinged at O.
Generalized speeds: body-axis velocity of O (u1, u2), pitch rate w = theta1_dot, modal rates,
and, in torque mode, the nozzle rate theta2_dot.

Two algorithms share one kernel, :func:`rhs`:

* ``MODE_ACCEL`` -- prescribed nozzle motion (Eqs. 35-53 in the plane, Eqs. 59-68): the input
  is theta2_ddot; the return value is the gimbal torque that realises it.
* ``MODE_TORQUE`` -- torque-driven nozzle (Appendix, Eqs. A1-A6, with the sign of A4
  corrected, erratum 3): the input is the gimbal torque; theta2_ddot follows from Eq. (A6).

Sign of the torque: flexrocket reports ``tau``, the torque applied *by the body on the nozzle*
about +z (positive turns the nozzle to positive theta2).  Eq. (72) returns ``-tau``
(erratum 4).

Every function works on flat float64 arrays (layouts in :mod:`.layout`) so numba can compile
it; :func:`rhs_batch` runs the same kernel over many rockets.
"""

from __future__ import annotations

import math

import numpy as np

from . import layout as ix
from ._jit import njit, prange
from .loads import aero_force, air_data, body_mass, mass_flow, thrust


@njit
def _solve3(a: np.ndarray, b: np.ndarray) -> None:
    """Solve the 3x3 system a x = b in place (Gaussian elimination, partial pivoting)."""
    for k in range(3):
        piv = k
        for r in range(k + 1, 3):
            if abs(a[r, k]) > abs(a[piv, k]):
                piv = r
        if piv != k:
            for c in range(3):
                tmp = a[k, c]
                a[k, c] = a[piv, c]
                a[piv, c] = tmp
            tmp = b[k]
            b[k] = b[piv]
            b[piv] = tmp
        for r in range(k + 1, 3):
            f = a[r, k] / a[k, k]
            for c in range(k, 3):
                a[r, c] -= f * a[k, c]
            b[r] -= f * b[k]
    for k in range(2, -1, -1):
        s = b[k]
        for c in range(k + 1, 3):
            s -= a[k, c] * b[c]
        b[k] = s / a[k, k]


@njit
def rhs(t: float, y: np.ndarray, p: np.ndarray, mode: int, u: float, wind: float,
        dy: np.ndarray) -> float:
    """State derivative ``dy`` of one rocket; returns the gimbal torque tau (N m).

    Parameters
    ----------
    t : time (s).
    y : state, shape (8 + 2 mu,), layout :mod:`.layout`.
    p : packed parameters, shape (param_size(mu),).
    mode : ``MODE_ACCEL`` (u = theta2_ddot, rad/s^2) or ``MODE_TORQUE`` (u = tau, N m).
    u : the input of the mode.
    wind : horizontal wind speed (m/s, +X downrange).
    dy : output, same shape as ``y``.
    """
    mu = int(p[ix.MU])
    Lb = p[ix.L]
    m1 = body_mass(t, p)
    T = thrust(t, p)
    g = p[ix.G]
    m2, r2, J2 = p[ix.M2], p[ix.R2], p[ix.J2]
    th1, u1, u2, w = y[ix.TH1], y[ix.U1], y[ix.U2], y[ix.W]
    th2, th2d = y[ix.TH2], y[ix.TH2D]
    c1, sn1 = math.cos(th1), math.sin(th1)
    C, S = math.cos(th2), math.sin(th2)
    o = ix.P0
    q0, qd0 = ix.NQ0, ix.NQ0 + mu

    # Modal integrals of the uniform beam at the current mass (Eqs. 56-58, 63, 27)
    b = np.empty(mu)
    gm = np.empty(mu)
    s2 = 0.0  # Eq. (63): s2 = sum b_i q_i
    bqd = 0.0  # sum b_i qdot_i
    qqd = 0.0  # sum q_i qdot_i
    qsq = 0.0  # sum q_i^2
    wmid = 0.0  # w(L/2) = sum phi_i(L/2) q_i
    for i in range(mu):
        b[i] = m1 * p[o + 2 * mu + i]
        gm[i] = m1 * Lb * p[o + 3 * mu + i]
        qi, qdi = y[q0 + i], y[qd0 + i]
        s2 += b[i] * qi
        bqd += b[i] * qdi
        qqd += qi * qdi
        qsq += qi * qi
        wmid += p[o + 5 * mu + i] * qi
    s1 = 0.5 * m1 * Lb  # Eq. (63)
    # J1 about O: m1 L^2/3 plus the deformation term int d^2 dm = m1 |q|^2 (Eq. 27)
    J1 = m1 * Lb * Lb / 3.0 + m1 * qsq

    # External loads on body 1 in frame-1 axes (Eq. 64)
    qbar, alpha, _ua1, _ua2 = air_data(y, p, wind)
    fax, fay, maz = aero_force(qbar, alpha, p)
    gx, gy = -g * sn1, -g * c1
    fx = fax + m1 * gx
    fy = fay + m1 * gy
    if p[ix.O_GRAV] == 0.0:
        tz = maz - m1 * g * 0.5 * Lb * c1  # weight at (L/2, 0), Eq. (64)
    else:
        tz = maz + s1 * gy - s2 * gx  # distributed: s x (m g) with s = (s1, s2)
    if p[ix.O_THRUST] == 0.0:
        # Eq. (62): thrust mdot Ve (cos th2, sin th2) at r_c = (L/2, w(L/2)) on body 1
        fx += T * C
        fy += T * S
        tz += 0.5 * Lb * T * S - wmid * T * C
    if p[ix.JETD] != 0.0:
        # jet damping -|mdot| l_e^2 w, l_e from the system mass centre to the nozzle exit
        xcg = (s1 - m2 * r2) / (m1 + m2)
        le = xcg + p[ix.EXIT]
        tz -= mass_flow(t, p) * le * le * w

    # Eq. (22)/(62): X1 = velocity terms minus external loads (with the exact
    # d(J1)/dt w = 2 w m1 q.qdot term that the printed Eq. 62 drops)
    X1 = np.empty(3)
    X1[0] = -w * w * s1 - 2.0 * w * bqd - fx
    X1[1] = -w * w * s2 - fy
    X1[2] = 2.0 * w * m1 * qqd - tz
    # Eq. (61): M1
    Mh = np.empty((3, 3))
    Mh[0, 0], Mh[0, 1], Mh[0, 2] = m1, 0.0, -s2
    Mh[1, 0], Mh[1, 1], Mh[1, 2] = 0.0, m1, s1
    Mh[2, 0], Mh[2, 1], Mh[2, 2] = -s2, s1, J1

    # Eq. (65) with errata 1-2: Z1 = (k_i - m1 w^2) q_i + damping - T Kg q - modal loads
    Z = np.empty(mu)
    for i in range(mu):
        ki = p[o + i]
        qi = y[q0 + i]
        zi = (ki - m1 * w * w) * qi + 2.0 * p[o + mu + i] * math.sqrt(ki * m1) * y[qd0 + i]
        kgq = 0.0
        for j in range(mu):
            kgq += p[o + 7 * mu + i * mu + j] * y[q0 + j]
        zi -= T * kgq
        if p[ix.O_GRAV] == 0.0:
            zi -= m1 * gy * p[o + 5 * mu + i]  # weight at L/2 (Eq. 65)
        else:
            zi -= gy * b[i]  # distributed: int phi_i g_y dm
        if p[ix.O_AERO] == 0.0:
            zi -= fay * p[o + 5 * mu + i]  # lateral aero force at L/2 (Eq. 65)
        else:
            zi -= fay * p[o + 6 * mu + i]  # at the centre of pressure
        Z[i] = zi

    # Eqs. (50)-(51): M1_hat = M1 - A1^T E1^-1 A1, X1_hat = X1 - A1^T E1^-1 Z1,
    # with A1 rows (0, b_i, g_i) (Eq. 59) and E1 = m1 I (Eq. 60)
    Xh = np.empty(3)
    Xh[0], Xh[1], Xh[2] = X1[0], X1[1], X1[2]
    for i in range(mu):
        Mh[1, 1] -= b[i] * b[i] / m1
        Mh[1, 2] -= b[i] * gm[i] / m1
        Mh[2, 2] -= gm[i] * gm[i] / m1
        Xh[1] -= b[i] * Z[i] / m1
        Xh[2] -= gm[i] * Z[i] / m1
    Mh[2, 1] = Mh[1, 2]

    # Nozzle, Eqs. (66)-(67) in frame 2; X2p is X2 without the alpha_t term
    w2 = w + th2d
    sa, ca = math.sin(th1 + th2), math.cos(th1 + th2)
    Fn = T if p[ix.O_THRUST] != 0.0 else 0.0  # thrust along x2 through O
    X2p0 = m2 * w2 * w2 * r2 + m2 * g * sa - Fn
    X2p1 = m2 * g * ca
    X2p2 = -m2 * g * r2 * ca
    c2y = -m2 * r2  # third column of M2 is (0, -m2 r2, J2)
    # Mn = M2 (prescribed) or M of Eq. (A3) = M2 - M2 Pi mu^-1 Pi^T M2 (torque), mu = J2
    Myy = m2
    Myz = c2y
    Mzz = J2
    locked = False
    th2dd = u
    if mode == ix.MODE_TORQUE:
        lim = p[ix.TH2LIM]
        locked = (th2 >= lim and th2d >= 0.0) or (th2 <= -lim and th2d <= 0.0)
        if not locked:
            Myy = m2 - c2y * c2y / J2
            Myz = 0.0
            Mzz = 0.0
    Mn00 = m2
    # Xn: Eq. (46) (prescribed) or Eq. (A4) (torque): X = X2p + c (tau - X2p_z)/J2
    if mode == ix.MODE_TORQUE and not locked:
        f = (u - X2p2) / J2
        Xn0, Xn1, Xn2 = X2p0, X2p1 + c2y * f, X2p2 + J2 * f
    else:
        if mode == ix.MODE_TORQUE:
            th2dd = 0.0
        Xn0, Xn1, Xn2 = X2p0, X2p1 + c2y * th2dd, X2p2 + J2 * th2dd

    # Eq. (53)/(A5): [W^t Mn W + M1_hat] a + (W^t Xn + X1_hat) = 0, W of Eq. (68)
    # W^t diag-block: rows of W are (C, S), (-S, C); W^t Mn W for Mn = [[m2,0,0],[0,Myy,Myz],
    # [0,Myz,Mzz]]
    A = Mh
    A[0, 0] += Mn00 * C * C + Myy * S * S
    A[0, 1] += (Mn00 - Myy) * C * S
    A[1, 0] = A[0, 1]
    A[1, 1] += Mn00 * S * S + Myy * C * C
    A[0, 2] += -S * Myz
    A[2, 0] = A[0, 2]
    A[1, 2] += C * Myz
    A[2, 1] = A[1, 2]
    A[2, 2] += Mzz
    rhsv = np.empty(3)
    rhsv[0] = -(C * Xn0 - S * Xn1 + Xh[0])
    rhsv[1] = -(S * Xn0 + C * Xn1 + Xh[1])
    rhsv[2] = -(Xn2 + Xh[2])
    _solve3(A, rhsv)
    aO1, aO2, al = rhsv[0], rhsv[1], rhsv[2]

    # nozzle rotation equation: tau = Pi^t (M2 W a + X2)  (Eq. 72 = -tau, erratum 4)
    wa1 = -S * aO1 + C * aO2  # y2 component of W a
    hinge = c2y * wa1 + J2 * al + X2p2  # Pi^t (M2 W a + X2p)
    if mode == ix.MODE_TORQUE and not locked:
        th2dd = (u - hinge) / J2  # Eq. (A6)
        tau = u
    elif mode == ix.MODE_TORQUE:
        tau = u  # actuator torque; the stop reacts the rest
    else:
        tau = hinge + J2 * th2dd

    # Kinematics (Eqs. 35-36, 71) and modal back-substitution (Eq. 48)
    dy[ix.X] = u1 * c1 - u2 * sn1
    dy[ix.Y] = u1 * sn1 + u2 * c1
    dy[ix.TH1] = w
    dy[ix.U1] = aO1 + w * u2
    dy[ix.U2] = aO2 - w * u1
    dy[ix.W] = al
    dy[ix.TH2] = 0.0 if locked else th2d
    dy[ix.TH2D] = th2dd
    for i in range(mu):
        dy[q0 + i] = y[qd0 + i]
        dy[qd0 + i] = -(b[i] * aO2 + gm[i] * al + Z[i]) / m1
    return tau


@njit(parallel=False)
def rhs_batch(t: float, Y: np.ndarray, P: np.ndarray, mode: int, U: np.ndarray,
              wind: np.ndarray, dY: np.ndarray, tau: np.ndarray) -> None:
    """:func:`rhs` for a batch: Y (N, n), P (N, np), U and wind (N,); writes dY and tau."""
    for k in range(Y.shape[0]):
        tau[k] = rhs(t, Y[k], P[k], mode, U[k], wind[k], dY[k])
