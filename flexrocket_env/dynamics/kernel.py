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
it; batched callers (the env step kernel, ``flexrocket_env/envs/_kernels.py``) loop the
same function over the rows of a batch.
"""

from __future__ import annotations

import math

import numpy as np

from . import layout as ix
from ._jit import njit
from .loads import aero_air_data, aero_force, air_data, body_mass, mass_flow, thrust


@njit
def _solve_sym3(
    a00: float,
    a01: float,
    a02: float,
    a11: float,
    a12: float,
    a22: float,
    b0: float,
    b1: float,
    b2: float,
) -> tuple[float, float, float]:
    """Solve the symmetric positive-definite 3x3 system A x = b by LDL^T (no allocation)."""
    d0 = a00
    l10 = a01 / d0
    l20 = a02 / d0
    d1 = a11 - l10 * a01
    l21 = (a12 - l20 * a01) / d1
    d2 = a22 - l20 * a02 - l21 * l21 * d1
    z0 = b0
    z1 = b1 - l10 * z0
    z2 = b2 - l20 * z0 - l21 * z1
    x2 = z2 / d2
    x1 = z1 / d1 - l21 * x2
    x0 = z0 / d0 - l10 * x1 - l20 * x2
    return x0, x1, x2


@njit
def _base_solve(
    torque_driven: bool,
    v: float,
    M00: float,
    M01: float,
    M02: float,
    M11: float,
    M12: float,
    M22: float,
    X10: float,
    X11: float,
    X12: float,
    m2: float,
    c2y: float,
    J2: float,
    C: float,
    S: float,
    X2p0: float,
    X2p1: float,
    X2p2: float,
) -> tuple[float, float, float, float]:
    """Base accelerations (a_O1, a_O2, alpha1) and hinge term Pi^t (M2 W a + X2p).

    ``torque_driven``: the nozzle is free under the torque ``v`` (Eqs. A3-A5); otherwise its
    relative acceleration is prescribed, theta2_ddot = ``v`` (Eqs. 46, 53).
    """
    if torque_driven:
        # Eq. (A3): M = [U - M2 Pi mu^-1 Pi^t] M2 with Pi = e3, mu = J2 (Eqs. A1-A2)
        Myy, Myz, Mzz = m2 - c2y * c2y / J2, 0.0, 0.0
        # Eq. (A4), sign corrected (erratum 3): X = [U - M2 Pi mu^-1 Pi^t] X2 + M2 Pi mu^-1 tau
        f = (v - X2p2) / J2
        Xn0, Xn1, Xn2 = X2p0, X2p1 + c2y * f, X2p2 + J2 * f
    else:
        # Eq. (46): X2 = M2 {0; alpha_t} + X2p with alpha_t = theta2_ddot
        Myy, Myz, Mzz = m2, c2y, J2
        Xn0, Xn1, Xn2 = X2p0, X2p1 + c2y * v, X2p2 + J2 * v
    # Eq. (53)/(A5): [W^t Mn W + M1_hat] a + (W^t Xn + X1_hat) = 0, W of Eq. (68);
    # Mn = [[m2, 0, 0], [0, Myy, Myz], [0, Myz, Mzz]] in frame 2
    aO1, aO2, al = _solve_sym3(
        M00 + m2 * C * C + Myy * S * S,
        M01 + (m2 - Myy) * C * S,
        M02 - S * Myz,
        M11 + m2 * S * S + Myy * C * C,
        M12 + C * Myz,
        M22 + Mzz,
        -(C * Xn0 - S * Xn1 + X10),
        -(S * Xn0 + C * Xn1 + X11),
        -(Xn2 + X12),
    )
    # nozzle rotation equation: Pi^t (M2 W a + X2p), with (W a)_y2 = -S a_O1 + C a_O2
    hinge = c2y * (-S * aO1 + C * aO2) + J2 * al + X2p2
    return aO1, aO2, al, hinge


@njit
def rhs(
    t: float, y: np.ndarray, p: np.ndarray, mode: int, u: float, wind: float, dy: np.ndarray
) -> float:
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
    # modal blocks of the parameter vector (records.PARAMS)
    bs, pb = ix.block_start, ix.PB
    oK, oZ, oB, oG = bs(pb.stiffness_Npm, mu), bs(pb.zeta, mu), bs(pb.b_hat, mu), bs(pb.g_hat, mu)
    oMID, oCP, oKG = bs(pb.phi_mid, mu), bs(pb.phi_cp, mu), bs(pb.kg, mu)
    oKD = bs(pb.kg_drag, mu)
    q0, qd0 = ix.NQ0, ix.NQ0 + mu

    # Modal integrals of the uniform beam at the current mass: b_i = m1 b_hat_i (Eq. 57),
    # g_i = m1 L g_hat_i (Eq. 58); s2 = sum b_i q_i (Eq. 63)
    s2 = 0.0
    bqd = 0.0  # sum b_i qdot_i
    qqd = 0.0  # sum q_i qdot_i
    qsq = 0.0  # sum q_i^2
    wmid = 0.0  # w(L/2) = sum phi_i(L/2) q_i
    for i in range(mu):
        bi = m1 * p[oB + i]
        qi, qdi = y[q0 + i], y[qd0 + i]
        s2 += bi * qi
        bqd += bi * qdi
        qqd += qi * qdi
        qsq += qi * qi
        wmid += p[oMID + i] * qi
    s1 = 0.5 * m1 * Lb  # Eq. (63)
    # J1 about O: m1 L^2/3 plus the deformation term int d^2 dm = m1 |q|^2 (Eq. 27)
    J1 = m1 * Lb * Lb / 3.0 + m1 * qsq

    # External loads on body 1 in frame-1 axes (Eq. 64); the air data at O, or (option
    # alpha_point, v1) at the deformed centre of pressure (loads.aero_air_data)
    if p[ix.ALPHA_CP] == 0.0:  # the branch here, not in aero_air_data: v0 rhs speed
        qbar, alpha, _ua1, _ua2 = air_data(y, p, wind)
    else:
        qbar, alpha = aero_air_data(y, p, wind)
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
    X10 = -w * w * s1 - 2.0 * w * bqd - fx
    X11 = -w * w * s2 - fy
    X12 = 2.0 * w * m1 * qqd - tz
    # Eq. (61): M1 = [[m1, 0, -s2], [0, m1, s1], [-s2, s1, J1]]
    M00, M01, M02, M11, M12, M22 = m1, 0.0, -s2, m1, s1, J1

    # Eq. (65) with errata 1-2: Z1_i = (k_i - m1 w^2) q_i + 2 zeta_i sqrt(k_i m1) qdot_i
    #   - T sum_j Kg_ij q_j - (modal external force).  Z1 is kept in dy's modal-rate slots
    #   until the back-substitution of Eq. (48).  Option axial_load_drag (v1): the axial
    #   load adds the drag D = -f_x at x_cp, - D sum_j Kg_D,ij q_j (dynamics/axial_load.py)
    drag = -fax if p[ix.DRAG_KG] != 0.0 else 0.0
    # Eqs. (50)-(51): M1_hat = M1 - A1^T E1^-1 A1, X1_hat = X1 - A1^T E1^-1 Z1, with A1 rows
    #   (0, b_i, g_i) (Eq. 59) and E1 = m1 I (Eq. 60)
    for i in range(mu):
        ki = p[oK + i]
        qi = y[q0 + i]
        bi = m1 * p[oB + i]
        gi = m1 * Lb * p[oG + i]
        zi = (ki - m1 * w * w) * qi + 2.0 * p[oZ + i] * math.sqrt(ki * m1) * y[qd0 + i]
        kgq = 0.0
        for j in range(mu):
            kgq += p[oKG + i * mu + j] * y[q0 + j]
        zi -= T * kgq
        if drag != 0.0:  # the drag's sum only where the option is on (v0 rhs speed)
            kdq = 0.0
            for j in range(mu):
                kdq += p[oKD + i * mu + j] * y[q0 + j]
            zi -= drag * kdq
        if p[ix.O_GRAV] == 0.0:
            zi -= m1 * gy * p[oMID + i]  # weight at L/2 (Eq. 65)
        else:
            zi -= gy * bi  # distributed: int phi_i g_y dm
        if p[ix.O_AERO] == 0.0:
            zi -= fay * p[oMID + i]  # lateral aero force at L/2 (Eq. 65)
        else:
            zi -= fay * p[oCP + i]  # at the centre of pressure
        dy[qd0 + i] = zi
        M11 -= bi * bi / m1
        M12 -= bi * gi / m1
        M22 -= gi * gi / m1
        X11 -= bi * zi / m1
        X12 -= gi * zi / m1

    # Nozzle, Eqs. (66)-(67) in frame 2; X2p is X2 without the alpha_t term
    w2 = w + th2d
    sa, ca = math.sin(th1 + th2), math.cos(th1 + th2)
    Fn = T if p[ix.O_THRUST] != 0.0 else 0.0  # thrust along x2 through O
    X2p0 = m2 * w2 * w2 * r2 + m2 * g * sa - Fn
    X2p1 = m2 * g * ca
    X2p2 = -m2 * g * r2 * ca
    c2y = -m2 * r2  # M2 Pi = third column of M2 = (0, -m2 r2, J2)
    locked = False
    if mode == ix.MODE_TORQUE:
        aO1, aO2, al, hinge = _base_solve(
            True, u, M00, M01, M02, M11, M12, M22, X10, X11, X12,
            m2, c2y, J2, C, S, X2p0, X2p1, X2p2,
        )  # fmt: skip
        th2dd = (u - hinge) / J2  # Eq. (A6)
        lim = p[ix.TH2LIM]
        # on an angle stop the nozzle locks to the body only while the free motion would
        # push it further out; a torque that pulls it back frees it at once
        if (th2 >= lim and th2d >= 0.0 and th2dd > 0.0) or (
            th2 <= -lim and th2d <= 0.0 and th2dd < 0.0
        ):
            locked = True
            th2dd = 0.0
            aO1, aO2, al, hinge = _base_solve(
                False, 0.0, M00, M01, M02, M11, M12, M22, X10, X11, X12,
                m2, c2y, J2, C, S, X2p0, X2p1, X2p2,
            )  # fmt: skip
        tau = u  # the actuator torque; on the stop, the stop reacts the rest
    else:
        th2dd = u
        aO1, aO2, al, hinge = _base_solve(
            False, u, M00, M01, M02, M11, M12, M22, X10, X11, X12,
            m2, c2y, J2, C, S, X2p0, X2p1, X2p2,
        )  # fmt: skip
        tau = hinge + J2 * th2dd  # Eq. (72) = -tau (erratum 4)

    # Kinematics (Eqs. 35-36, 71) and modal back-substitution (Eq. 48):
    # qddot = -E1^-1 (A1 a + Z1)
    dy[ix.X] = u1 * c1 - u2 * sn1
    dy[ix.Y] = u1 * sn1 + u2 * c1
    dy[ix.TH1] = w
    dy[ix.U1] = aO1 + w * u2
    dy[ix.U2] = aO2 - w * u1
    dy[ix.W] = al
    dy[ix.TH2] = 0.0 if locked else th2d
    dy[ix.TH2D] = th2dd
    for i in range(mu):
        zi = dy[qd0 + i]
        dy[q0 + i] = y[qd0 + i]
        dy[qd0 + i] = -(m1 * p[oB + i] * aO2 + m1 * Lb * p[oG + i] * al + zi) / m1
    return tau
