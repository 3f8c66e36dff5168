"""Order-n equations of the 3-D flexible rocket with a two-axis gimballed nozzle.

Body 1 is the flexible rocket (frame 1 at the gimbal point O, clamped modes), body 2 the
rigid nozzle hinged at O by a 2-3 gimbal (:mod:`.kinematics3d`).  Generalized speeds: v^O and
w^1 in frame 1 (u1-u6), the modal rates, and in torque mode the two gimbal rates.

Two algorithms share :func:`rhs3d`:

* ``MODE_ACCEL`` -- prescribed gimbal motion, Eqs. (35)-(53): the input is
  ``(d1ddot, d2ddot)``; the gimbal torques that realise it are returned in ``tau``.
* ``MODE_TORQUE`` -- torque-driven gimbal, Appendix Eqs. (A1)-(A6) with the sign of A4
  corrected (erratum 3); the input is ``tau``.

``tau`` = the generalized active forces of the gimbal rates applied *by the body on the
nozzle*: tau_1 about the first gimbal axis y1, tau_2 about z2.  In the plane tau_2 is the
planar kernel's torque (Eq. 72 returns its negative, erratum 4).

Body-1 terms are the exact Kane's equations of the particle kinematics (Eqs. 8-10) written
with the modal integrals of :mod:`.modal3d` (Eqs. 19-34); the second-order blocks ``P``
complete Eqs. (27) and (33) (docs/3d-formulation.md).  Loads per :class:`.params.ModelOptions`
(the planar flags, read from the shared scalar block).

Every function works on flat float64 arrays (:mod:`.layout3d`) so numba can compile it.
The kernel is written as explicit loops over a few small scratch arrays per call, with the
small systems solved in place (:mod:`._small_linalg`): ``@`` and ``np.linalg`` on 6x6 and smaller
matrices cost more in call overhead and temporaries than in arithmetic.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from . import layout as ix
from . import layout3d as lx
from ._jit import njit
from ._small_linalg import inv2, solve_aug
from .kinematics3d import gimbal_dcm_into, quat_rate, quat_to_dcm_into
from .loads import mass_flow, thrust
from .loads3d import aero3d, air_data3d, air_data3d_at, cp_state

__all__ = ["rhs3d", "rhs3d_ws", "work3d", "Work3", "body_terms"]


@njit
def _cx(
    a0: float, a1: float, a2: float, b0: float, b1: float, b2: float
) -> tuple[float, float, float]:
    """Components of the cross product ``a x b``."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit
def _mass_blocks(M: np.ndarray, m: float, s0: float, s1: float, s2: float) -> None:
    """Eq. (20): the m U, -s~ and s~ blocks of ``M = [[m U, -s~], [s~, I]]`` (I untouched)."""
    for a in range(3):
        for b in range(3):
            M[a, b] = 0.0
            M[a, 3 + b] = 0.0
            M[3 + a, b] = 0.0
        M[a, a] = m
    # s~ = [[0, -s2, s1], [s2, 0, -s0], [-s1, s0, 0]]
    M[3, 1], M[3, 2] = -s2, s1
    M[4, 0], M[4, 2] = s2, -s0
    M[5, 0], M[5, 1] = -s1, s0
    M[0, 4], M[0, 5] = s2, -s1
    M[1, 3], M[1, 5] = -s2, s0
    M[2, 3], M[2, 4] = s1, -s0


@njit
def _body_into(
    t: float,
    y: np.ndarray,
    p: np.ndarray,
    md: np.ndarray,
    o: tuple,
    wind: np.ndarray,
    M1: np.ndarray,
    X1: np.ndarray,
    A1: np.ndarray,
    Z1: np.ndarray,
    gv: np.ndarray,
    NtTw: np.ndarray,
    C: np.ndarray,
    C12: np.ndarray,
) -> None:
    """Fill the body-1 blocks ``M1, X1, A1, Z1``, gravity ``gv`` and ``C, C12``.

    See :func:`body_terms`; ``o`` = :func:`.layout3d.modal_offsets`, ``NtTw`` (mu, 3) is
    scratch.  The modal blocks are read from ``md`` at their offsets, C-ordered:
    ``B[a, i] = md[oB + a mu + i]``, ``N[i, a, b] = md[oN + 9 i + 3 a + b]``,
    ``P[i, j, a, b] = md[oP + 9 (i mu + j) + 3 a + b]``, ``D[j, i, a] = md[oD + 3 (j mu + i) + a]``,
    ``K[i, j] = md[oK + i mu + j]`` (no reshaped views: each costs a call in numba).
    """
    mu = int(p[lx.MU3])
    m1 = md[o.m1]
    oS, oI, oB, oG, oN, oP, oD = o.s0, o.i0, o.b, o.g, o.n, o.p, o.d
    oK, oC, oKT, oKD, oRC, oPC = o.k, o.c, o.kgt, o.kgd, o.rc0, o.phic
    XCM = md[o.xcm]
    oPM, oMID, oCP = o.phicm, o.phimid, o.phicp
    q0, qd0 = lx.NQ0, lx.NQ0 + mu  # q_i = y[q0 + i], qdot_i = y[qd0 + i]

    w0, w1, w2 = y[lx.OMG], y[lx.OMG + 1], y[lx.OMG + 2]
    quat_to_dcm_into(y[lx.QUAT : lx.QUAT + 4], C)
    gimbal_dcm_into(y[lx.GYAW], y[lx.GPITCH], C12)
    T = thrust(t, p)
    g = p[ix.G]
    # gravity (inertial -Y) in frame 1: C^t (0, -g, 0)
    gv0, gv1, gv2 = -g * C[1, 0], -g * C[1, 1], -g * C[1, 2]
    gv[0], gv[1], gv[2] = gv0, gv1, gv2

    # Eq. (25): s = S0 + b q
    bq0 = bq1 = bq2 = 0.0
    for i in range(mu):
        qi = y[q0 + i]
        bq0 += md[oB + i] * qi
        bq1 += md[oB + mu + i] * qi
        bq2 += md[oB + 2 * mu + i] * qi
    s0, s1, s2 = md[oS] + bq0, md[oS + 1] + bq1, md[oS + 2] + bq2
    # Eq. (27) completed: I1 = I0 + sum (N_i + N_i^t) q_i + sum_ij P_ij q_i q_j (into M1's
    # lower-right block); G(q)_i = g_i + sum_j q_j d_ji (rotational coupling, into A1);
    # NtTw_i = (N_i^t + sum_j q_j P_ij) w  (Eqs. 22, 33)
    for a in range(3):
        for b in range(3):
            M1[3 + a, 3 + b] = md[oI + 3 * a + b]
        for i in range(mu):
            A1[i, 3 + a] = md[oG + a * mu + i]
    for i in range(mu):
        qi = y[q0 + i]
        nI = oN + 9 * i
        for a in range(3):
            for b in range(3):
                M1[3 + a, 3 + b] += qi * (md[nI + 3 * a + b] + md[nI + 3 * b + a])
            NtTw[i, a] = md[nI + a] * w0 + md[nI + 3 + a] * w1 + md[nI + 6 + a] * w2
        for j in range(mu):
            qj = y[q0 + j]
            qq = qi * qj
            pIJ = oP + 9 * (i * mu + j)
            dJI = oD + 3 * (j * mu + i)
            for a in range(3):
                pa = pIJ + 3 * a
                for b in range(3):
                    M1[3 + a, 3 + b] += qq * md[pa + b]
                A1[i, 3 + a] += qj * md[dJI + a]
                NtTw[i, a] += qj * (md[pa] * w0 + md[pa + 1] * w1 + md[pa + 2] * w2)

    # external loads on body 1 (frame 1, moments about O) and modal forces phi^t f_ext
    f0, f1, f2 = m1 * gv0, m1 * gv1, m1 * gv2
    grav_mid = p[ix.O_GRAV] == 0.0
    if grav_mid:
        # 'midpoint' (Eqs. 64-65): weight at the undeformed mass-centre station
        t0, t1, t2 = _cx(XCM, 0.0, 0.0, m1 * gv0, m1 * gv1, m1 * gv2)
    else:
        t0, t1, t2 = _cx(s0, s1, s2, gv0, gv1, gv2)  # distributed: sum r m g = s x g
    if p[lx.ALPHA_CP3] == 0.0:
        qbar, alpha_t, n2, n3 = air_data3d(C, y[lx.VEL : lx.VEL + 3], y[lx.POS + 1], p, wind)
    else:
        # option alpha_point (v2): the air data of the deformed body at x_cp, the planar
        # loads.air_data_at (Eq. 9) in both lateral planes (loads3d.air_data3d_at)
        r0, r1, r2, e0, e1, e2, sy, sz = cp_state(md, oCP, o.slopecp, y, p)
        qbar, alpha_t, n2, n3 = air_data3d_at(
            C, y[lx.VEL : lx.VEL + 3], y[lx.OMG : lx.OMG + 3], y[lx.POS + 1], p, wind,
            r0, r1, r2, e0, e1, e2, sy, sz,
        )  # fmt: skip
    fx, fn, mp = aero3d(qbar, alpha_t, n2, n3, p)
    fl1, fl2 = fn * n2, fn * n3  # lateral force (0, fn n2, fn n3)
    f0 += fx
    f1 += fl1
    f2 += fl2
    aero_mid = p[ix.O_AERO] == 0.0
    if aero_mid:
        # printed Eq. (64): moment qbar As (Lm Cm + 0.0212 L alpha) about e_m; the lateral
        # force at L/2 in the vibration equations (Eq. 65)
        t1 += mp * -n3
        t2 += mp * n2
    else:
        r0, r1, r2 = p[ix.XCP], 0.0, 0.0
        for i in range(mu):
            qi = y[q0 + i]
            r0 += md[oCP + i] * qi
            r1 += md[oCP + mu + i] * qi
            r2 += md[oCP + 2 * mu + i] * qi
        c0, c1, c2 = _cx(r0, r1, r2, 0.0, fl1, fl2)
        t0 += c0
        t1 += c1
        t2 += c2
    if p[ix.O_THRUST] == 0.0:
        # Eqs. (22), (28), (62): thrust mdot Ve along x2 at the burning centroid r_c on body 1
        ft0, ft1, ft2 = T * C12[0, 0], T * C12[1, 0], T * C12[2, 0]
        r0, r1, r2 = md[oRC], md[oRC + 1], md[oRC + 2]
        for i in range(mu):
            qi = y[q0 + i]
            r0 += md[oPC + i] * qi
            r1 += md[oPC + mu + i] * qi
            r2 += md[oPC + 2 * mu + i] * qi
        f0 += ft0
        f1 += ft1
        f2 += ft2
        c0, c1, c2 = _cx(r0, r1, r2, ft0, ft1, ft2)
        t0 += c0
        t1 += c1
        t2 += c2
    if p[ix.JETD] != 0.0:
        xcg = (md[oS] - p[ix.M2] * p[ix.R2]) / (m1 + p[ix.M2])
        le = xcg + p[ix.EXIT]
        c = mass_flow(t, p) * le * le
        t1 -= c * w1
        t2 -= c * w2

    # Eq. (20): M1 = [[m1 U, -s~], [s~, I1]]
    _mass_blocks(M1, m1, s0, s1, s2)
    # Eq. (22): X1 = {w~(w~ s + 2 b qdot) - f_ext; w~ I1 w + 2 sum N_i^t qdot_i w - t_ext}
    bd0 = bd1 = bd2 = 0.0
    nq0 = nq1 = nq2 = 0.0
    for i in range(mu):
        qdi = y[qd0 + i]
        bd0 += md[oB + i] * qdi
        bd1 += md[oB + mu + i] * qdi
        bd2 += md[oB + 2 * mu + i] * qdi
        nq0 += qdi * NtTw[i, 0]
        nq1 += qdi * NtTw[i, 1]
        nq2 += qdi * NtTw[i, 2]
    c0, c1, c2 = _cx(w0, w1, w2, s0, s1, s2)
    c0, c1, c2 = _cx(w0, w1, w2, c0 + 2.0 * bd0, c1 + 2.0 * bd1, c2 + 2.0 * bd2)
    X1[0], X1[1], X1[2] = c0 - f0, c1 - f1, c2 - f2
    iw0 = M1[3, 3] * w0 + M1[3, 4] * w1 + M1[3, 5] * w2
    iw1 = M1[4, 3] * w0 + M1[4, 4] * w1 + M1[4, 5] * w2
    iw2 = M1[5, 3] * w0 + M1[5, 4] * w1 + M1[5, 5] * w2
    c0, c1, c2 = _cx(w0, w1, w2, iw0, iw1, iw2)
    X1[3], X1[4], X1[5] = c0 + 2.0 * nq0 - t0, c1 + 2.0 * nq1 - t1, c2 + 2.0 * nq2 - t2
    # Eq. (21): A1 = [b^t, G^t] (G^t filled above)
    # Eqs. (31)-(32): Z1 = -w^t D_i w + 2 w . sum_j d_ji qdot_j + K q + C qdot
    #   - (T Kg_T + fx Kg_D) q - phi^t f_ext   (geometric stiffness softens, erratum 2);
    #   Kg_D per unit axial aero force fx at the nose (FE) or, option axial_load_drag (v2),
    #   at x_cp (modal3d.drag_axial_load_fe; the planar axial_load.py per plane)
    for i in range(mu):
        A1[i, 0], A1[i, 1], A1[i, 2] = md[oB + i], md[oB + mu + i], md[oB + 2 * mu + i]
        kq = cq = gq = dq = 0.0
        cr0 = cr1 = cr2 = 0.0
        for j in range(mu):
            qj, qdj = y[q0 + j], y[qd0 + j]
            ij = i * mu + j
            kq += md[oK + ij] * qj
            cq += md[oC + ij] * qdj
            gq += md[oKT + ij] * qj
            dq += md[oKD + ij] * qj
            dJI = oD + 3 * (j * mu + i)
            cr0 += md[dJI] * qdj
            cr1 += md[dJI + 1] * qdj
            cr2 += md[dJI + 2] * qdj
        if grav_mid:
            qm = m1 * (md[oPM + i] * gv0 + md[oPM + mu + i] * gv1 + md[oPM + 2 * mu + i] * gv2)
        else:  # int phi . g dm
            qm = md[oB + i] * gv0 + md[oB + mu + i] * gv1 + md[oB + 2 * mu + i] * gv2
        if aero_mid:
            qm += md[oMID + mu + i] * fl1 + md[oMID + 2 * mu + i] * fl2
        else:
            qm += md[oCP + mu + i] * fl1 + md[oCP + 2 * mu + i] * fl2
        zi = kq + cq - T * gq - fx * dq - qm
        wn = w0 * NtTw[i, 0] + w1 * NtTw[i, 1] + w2 * NtTw[i, 2]
        zi += -wn + 2.0 * (w0 * cr0 + w1 * cr1 + w2 * cr2)
        Z1[i] = zi


@njit
def body_terms(t: float, y: np.ndarray, p: np.ndarray, md: np.ndarray, wind: np.ndarray) -> tuple:
    """Body-1 blocks of Eqs. (19) and (29): ``M1 (6,6), X1 (6,), A1 (mu,6), E1 (mu,mu), Z1``.

    ``M1 {a^O; alpha^1} + A1^t qddot + X1 = 0`` and ``A1 {a^O; alpha^1} + E1 qddot + Z1 = 0``,
    external loads on body 1 included.  Also returns C (frame 1 -> inertial), C12 and the
    gravity vector in frame 1: ``(M1, X1, A1, E1, Z1, C, C12, gv)``.  Fresh arrays (E1 a view
    of ``md``); :func:`rhs3d` fills scratch instead (:func:`_body_into`).
    """
    mu = int(p[lx.MU3])
    o = lx.modal_offsets(mu)
    M1 = np.empty((6, 6))
    X1 = np.empty(6)
    A1 = np.empty((mu, 6))
    Z1 = np.empty(mu)
    gv = np.empty(3)
    NtTw = np.empty((mu, 3))
    dc = np.empty((2, 3, 3))
    C, C12 = dc[0], dc[1]
    _body_into(t, y, p, md, o, wind, M1, X1, A1, Z1, gv, NtTw, C, C12)
    E1 = md[o.e : o.e + mu * mu].reshape((mu, mu))
    return M1, X1, A1, E1, Z1, C, C12, gv


@njit
def rhs3d(
    t: float,
    y: np.ndarray,
    p: np.ndarray,
    md: np.ndarray,
    mode: int,
    u: np.ndarray,
    wind: np.ndarray,
    dy: np.ndarray,
    tau: np.ndarray,
) -> None:
    """State derivative ``dy`` of one 3-D rocket; gimbal torques in ``tau``.

    Parameters
    ----------
    t : time (s).
    y : state, shape (17 + 2 mu,), layout :mod:`.layout3d`.
    p : parameters, shape (param_size3d(),).
    md : modal data at time t, shape (modal_size(mu),) (:class:`.modal3d.ModalSource`).
    mode : ``MODE_ACCEL`` (u = gimbal accelerations, rad/s^2) or ``MODE_TORQUE`` (u = tau, N m).
    u : (2,) input of the mode, (yaw gimbal, pitch gimbal).
    wind : (3,) inertial wind velocity (m/s).
    dy : output, same shape as ``y`` (not aliasing it).
    tau : output (2,), the gimbal torques (by the body on the nozzle, N m).

    A non-finite state or a singular system gives non-finite ``dy`` (no exception).
    """
    rhs3d_ws(t, y, p, md, mode, u, wind, dy, tau, work3d(int(p[lx.MU3])))


#: scratch arrays of :func:`rhs3d_ws` (one set per thread or rocket, reused across calls)
Work3 = namedtuple(  # noqa: PYI024
    "Work3",
    ("M1", "M2", "Mn", "MW", "C", "C12", "X1", "X2v", "Xn", "Wa", "gv", "Ab", "MP", "H", "A1",
     "Z1", "NtTw", "EA"),
)  # fmt: skip


@njit
def work3d(mu: int) -> Work3:
    """Fresh scratch for :func:`rhs3d_ws` with ``mu`` modes."""
    return Work3(
        np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 6)),
        np.empty((3, 3)), np.empty((3, 3)),
        np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(3),
        np.empty((6, 7)), np.empty((6, 2)), np.empty((6, 2)),
        np.empty((mu, 6)), np.empty(mu), np.empty((mu, 3)), np.empty((mu, mu + 7)),
    )  # fmt: skip


@njit
def rhs3d_ws(
    t: float,
    y: np.ndarray,
    p: np.ndarray,
    md: np.ndarray,
    mode: int,
    u: np.ndarray,
    wind: np.ndarray,
    dy: np.ndarray,
    tau: np.ndarray,
    ws: Work3,
) -> None:
    """:func:`rhs3d` on the caller's scratch ``ws`` (:func:`work3d`): no allocation, the
    same arithmetic in the same order (bit-identical results)."""
    mu = int(p[lx.MU3])
    o = lx.modal_offsets(mu)
    M1, M2, Mn, MW, C, C12 = ws.M1, ws.M2, ws.Mn, ws.MW, ws.C, ws.C12
    X1, X2v, Xn, Wa, gv = ws.X1, ws.X2v, ws.Xn, ws.Wa, ws.gv
    Ab, MP, H = ws.Ab, ws.MP, ws.H  # Ab: [Amat | rhs] -> [. | a]
    A1, Z1, NtTw = ws.A1, ws.Z1, ws.NtTw
    EA = ws.EA  # [E1 | A1 | Z1] -> [. | Y | z]

    _body_into(t, y, p, md, o, wind, M1, X1, A1, Z1, gv, NtTw, C, C12)

    # Eqs. (50)-(51): M1_hat = M1 - A1^t E1^-1 A1, X1_hat = X1 - A1^t E1^-1 Z1
    # (Y = E1^-1 A1, z = E1^-1 Z1 from one elimination; M1_hat into Ab, X1_hat into X1)
    oE = o.e
    for i in range(mu):
        for j in range(mu):
            EA[i, j] = md[oE + i * mu + j]
        for c in range(6):
            EA[i, mu + c] = A1[i, c]
        EA[i, mu + 6] = Z1[i]
    solve_aug(EA, mu)
    for r in range(6):
        for c in range(6):
            acc = 0.0
            for i in range(mu):
                acc += A1[i, r] * EA[i, mu + c]
            Ab[r, c] = M1[r, c] - acc
        acc = 0.0
        for i in range(mu):
            acc += A1[i, r] * EA[i, mu + 6]
        X1[r] -= acc

    # nozzle (body 2) in frame 2
    m2, r2, J2, J2x = p[ix.M2], p[ix.R2], p[ix.J2], p[lx.J2X]
    d2, d1d, d2d = y[lx.GPITCH], y[lx.GYAWD], y[lx.GPITCHD]
    w0, w1, w2 = y[lx.OMG], y[lx.OMG + 1], y[lx.OMG + 2]
    # Eq. (38): R = [[sin d2, 0], [cos d2, 0], [0, 1]] (kinematics3d.gimbal_R); I2 = diag
    sd, cd = math.sin(d2), math.cos(d2)
    R00, R10, R21 = sd, cd, 1.0
    I20, I21, I22 = J2x, J2, J2
    # R thetadot and Rdot thetadot (gimbal_Rdot)
    rg0, rg1, rg2 = R00 * d1d, R10 * d1d, R21 * d2d
    rd0, rd1 = cd * d2d * d1d, -sd * d2d * d1d
    # Eq. (37): w^(2) = C12^t w^1 + R thetadot
    v20 = C12[0, 0] * w0 + C12[1, 0] * w1 + C12[2, 0] * w2 + rg0
    v21 = C12[0, 1] * w0 + C12[1, 1] * w1 + C12[2, 1] * w2 + rg1
    v22 = C12[0, 2] * w0 + C12[1, 2] * w1 + C12[2, 2] * w2 + rg2
    # Eq. (41) without the R thetaddot term: [Rdot + C12^t w~ C12 R] thetadot
    c0 = C12[0, 0] * rg0 + C12[0, 1] * rg1 + C12[0, 2] * rg2
    c1 = C12[1, 0] * rg0 + C12[1, 1] * rg1 + C12[1, 2] * rg2
    c2 = C12[2, 0] * rg0 + C12[2, 1] * rg1 + C12[2, 2] * rg2
    c0, c1, c2 = _cx(w0, w1, w2, c0, c1, c2)
    at0 = rd0 + C12[0, 0] * c0 + C12[1, 0] * c1 + C12[2, 0] * c2
    at1 = rd1 + C12[0, 1] * c0 + C12[1, 1] * c1 + C12[2, 1] * c2
    at2 = C12[0, 2] * c0 + C12[1, 2] * c1 + C12[2, 2] * c2
    # Eq. (20) for the nozzle: M2 = [[m2 U, -s2~], [s2~, I2]], s2 = (-m2 r2, 0, 0)
    s20 = -m2 * r2
    _mass_blocks(M2, m2, s20, 0.0, 0.0)
    for a in range(3):
        for b in range(3):
            M2[3 + a, 3 + b] = 0.0
    M2[3, 3], M2[4, 4], M2[5, 5] = I20, I21, I22
    # external loads on the nozzle: weight at its mass centre, thrust along x2 ('gimbal')
    g20 = C12[0, 0] * gv[0] + C12[1, 0] * gv[1] + C12[2, 0] * gv[2]
    g21 = C12[0, 1] * gv[0] + C12[1, 1] * gv[1] + C12[2, 1] * gv[2]
    g22 = C12[0, 2] * gv[0] + C12[1, 2] * gv[1] + C12[2, 2] * gv[2]
    f20, f21, f22 = m2 * g20, m2 * g21, m2 * g22
    if p[ix.O_THRUST] != 0.0:
        f20 += thrust(t, p)
    t20, t21, t22 = _cx(s20, 0.0, 0.0, g20, g21, g22)
    # Eq. (46) with the velocity part of alpha_t: X2v = M2 {0; at_v} + {w2~w2~ s2 - f2; ...}
    c0, c1, c2 = _cx(v20, v21, v22, s20, 0.0, 0.0)
    c0, c1, c2 = _cx(v20, v21, v22, c0, c1, c2)
    X2v[0], X2v[1], X2v[2] = c0 - f20, c1 - f21, c2 - f22
    c0, c1, c2 = _cx(v20, v21, v22, I20 * v20, I21 * v21, I22 * v22)
    X2v[3], X2v[4], X2v[5] = c0 - t20, c1 - t21, c2 - t22
    for r in range(6):
        X2v[r] += M2[r, 3] * at0 + M2[r, 4] * at1 + M2[r, 5] * at2
    # Eq. (44): W = diag(C12^t, C12^t); Eq. (A1): Pi = [0; R]; MP = M2 Pi
    for r in range(6):
        MP[r, 0] = M2[r, 3] * R00 + M2[r, 4] * R10
        MP[r, 1] = M2[r, 5] * R21

    if mode == lx.MODE_ACCEL:
        # Eq. (46): X2 = X2v + M2 {0; R thetaddot}; Eq. (53): [W^t M2 W + M1_hat] a = -(...)
        for r in range(6):
            Xn[r] = X2v[r] + (MP[r, 0] * u[0] + MP[r, 1] * u[1])
            for c in range(6):
                Mn[r, c] = M2[r, c]
        mi00 = mi01 = mi10 = mi11 = 0.0
    else:
        # Eqs. (A2)-(A4): mu_g = R^t I2 R; M = [U - M2 Pi mu^-1 Pi^t] M2;
        # X = [U - M2 Pi mu^-1 Pi^t] X2 + M2 Pi mu^-1 tau  (erratum 3: + sign)
        # (diagonal: the columns of R are orthogonal and I2 is diagonal)
        mg00 = R00 * I20 * R00 + R10 * I21 * R10
        mg11 = R21 * I22 * R21
        mi00, mi01, mi10, mi11 = inv2(mg00, 0.0, 0.0, mg11)
        for r in range(6):
            H[r, 0] = MP[r, 0] * mi00 + MP[r, 1] * mi10
            H[r, 1] = MP[r, 0] * mi01 + MP[r, 1] * mi11
        pt0 = R00 * X2v[3] + R10 * X2v[4]  # Pi^t X2v
        pt1 = R21 * X2v[5]
        for r in range(6):
            for c in range(6):
                Mn[r, c] = M2[r, c] - (H[r, 0] * MP[c, 0] + H[r, 1] * MP[c, 1])
            Xn[r] = (X2v[r] - (H[r, 0] * pt0 + H[r, 1] * pt1)) + (H[r, 0] * u[0] + H[r, 1] * u[1])
    # Eq. (53) / (A5): [W^t Mn W + M1_hat] a = -(W^t Xn + X1_hat)
    for r in range(6):
        for bj in range(2):
            for b in range(3):
                MW[r, 3 * bj + b] = (
                    Mn[r, 3 * bj] * C12[b, 0]
                    + Mn[r, 3 * bj + 1] * C12[b, 1]
                    + Mn[r, 3 * bj + 2] * C12[b, 2]
                )
    for bi in range(2):
        for a in range(3):
            r = 3 * bi + a
            for c in range(6):
                Ab[r, c] += (
                    C12[a, 0] * MW[3 * bi, c]
                    + C12[a, 1] * MW[3 * bi + 1, c]
                    + C12[a, 2] * MW[3 * bi + 2, c]
                )
            wx = C12[a, 0] * Xn[3 * bi] + C12[a, 1] * Xn[3 * bi + 1] + C12[a, 2] * Xn[3 * bi + 2]
            Ab[r, 6] = -(wx + X1[r])
    solve_aug(Ab, 6)
    # hinge term Pi^t (M2 W a + X2) (X2v in torque mode); W a = {C12^t a_O; C12^t alpha}
    for bi in range(2):
        for c in range(3):
            Wa[3 * bi + c] = (
                C12[0, c] * Ab[3 * bi, 6]
                + C12[1, c] * Ab[3 * bi + 1, 6]
                + C12[2, c] * Ab[3 * bi + 2, 6]
            )
    h3 = h4 = h5 = 0.0
    for j in range(6):
        h3 += M2[3, j] * Wa[j]
        h4 += M2[4, j] * Wa[j]
        h5 += M2[5, j] * Wa[j]
    if mode == lx.MODE_ACCEL:
        # gimbal torques: tau = Pi^t (M2 W a + X2)  (Eq. 72 is -tau_2 in the plane)
        x3, x4, x5 = Xn[3], Xn[4], Xn[5]
        tau0 = R00 * (h3 + x3) + R10 * (h4 + x4)
        tau1 = R21 * (h5 + x5)
        gdd0, gdd1 = u[0], u[1]
    else:
        # Eq. (A6): thetaddot = -mu^-1 [Pi^t (M2 W a + X2) - tau]
        x3, x4, x5 = X2v[3], X2v[4], X2v[5]
        e0 = u[0] - (R00 * (h3 + x3) + R10 * (h4 + x4))
        e1 = u[1] - R21 * (h5 + x5)
        gdd0 = mi00 * e0 + mi01 * e1
        gdd1 = mi10 * e0 + mi11 * e1
        tau0, tau1 = u[0], u[1]

    # kinematics: Eq. (35) a^O = vdot + w~ v, Eq. (36) alpha^1 = wdot; position and attitude
    v0, v1, v2 = y[lx.VEL], y[lx.VEL + 1], y[lx.VEL + 2]
    wv0, wv1, wv2 = _cx(w0, w1, w2, v0, v1, v2)
    for c in range(3):
        dy[lx.POS + c] = C[c, 0] * v0 + C[c, 1] * v1 + C[c, 2] * v2
        dy[lx.OMG + c] = Ab[3 + c, 6]
    dy[lx.VEL] = Ab[0, 6] - wv0
    dy[lx.VEL + 1] = Ab[1, 6] - wv1
    dy[lx.VEL + 2] = Ab[2, 6] - wv2
    quat_rate(y[lx.QUAT : lx.QUAT + 4], y[lx.OMG : lx.OMG + 3], dy[lx.QUAT : lx.QUAT + 4])
    dy[lx.GYAW] = d1d
    dy[lx.GPITCH] = d2d
    dy[lx.GYAWD] = gdd0
    dy[lx.GPITCHD] = gdd1
    # Eq. (48): qddot = -E1^-1 (A1 a + Z1) = -(Y a + z)
    for i in range(mu):
        acc = EA[i, mu + 6]
        for c in range(6):
            acc += EA[i, mu + c] * Ab[c, 6]
        dy[lx.NQ0 + i] = y[lx.NQ0 + mu + i]
        dy[lx.NQ0 + mu + i] = -acc
    tau[0] = tau0
    tau[1] = tau1
