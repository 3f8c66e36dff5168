"""The order-n 3-D kernel of :mod:`.kernel3d` over a block of rockets, batch-major.

:func:`rhs3d_batch` evaluates :func:`.kernel3d.rhs3d_ws` for ``nb`` rockets at once: every
array is laid out (quantity, rocket) -- the state ``Y`` (n, nb), the modal rows ``MD``
(modal_size, nb), the scratch of :class:`WorkB` -- and every scalar of the scalar kernel is
computed in a loop over the block (``for b in range(nb)``, innermost), which LLVM compiles to
vector instructions across rockets (AVX2: four doubles per instruction).  The scalar kernel
stays the reference (single rockets, the offline simulation, the v1 stop lock).

Same arithmetic in the same order as :func:`.kernel3d.rhs3d_ws`, lane by lane: the same
expressions, the same summation order of every modal sum, the two eliminations with the
same partial pivoting (:func:`_solve_aug_b`, the row exchanges done per rocket), and
division with IEEE semantics (``error_model="numpy"``: ``x / 0`` is inf or NaN, exactly
:func:`._small_linalg.safe_div`).  Results are bit-identical to the scalar kernel
(``tests/test_kernel3d_batch.py``).  The parts with transcendental functions (direction
cosines, gimbal angles, air density and air data) run per rocket in scalar code.

Scope: the option flags (``O_GRAV``, ``O_AERO``, ``O_THRUST``, ``JETD``) are read from the
block's first rocket and must be the same for every rocket of the block (:func:`uniform_block`;
they are model options, the same for every rocket of an env); the aerodynamic point
``alpha_point`` (``ALPHA_CP3``, v2) is not implemented here (the caller uses the scalar
kernel for it).  Modes ``MODE_ACCEL`` and ``MODE_TORQUE`` (Eqs. 35-53, A1-A6).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from . import layout as ix
from . import layout3d as lx
from ._jit import njit
from .loads import density
from .loads3d import aero3d

__all__ = ["rhs3d_batch", "work3d_batch", "WorkB", "uniform_block"]

# rows of the per-rocket scalar scratch ``S`` (one row per scalar of the scalar kernel)
(_S0, _S1, _S2, _T, _F0, _F1, _F2, _TQ0, _TQ1, _TQ2, _FX, _FL1, _FL2, _BD0, _BD1, _BD2,
 _NQ0, _NQ1, _NQ2, _KQ, _CQ, _GQ, _DQ, _CR0, _CR1, _CR2, _SD, _CD, _MI00, _MI01, _MI10,
 _MI11, _ACC, _AMAX, _FAC, _RG0, _RG1, _RG2, _V0, _V1, _V2, _E0, _E1, _E2, _X0, _X1, _X2,
 _AT0, _AT1, _AT2, _G0, _G1, _G2, _H3, _H4, _H5, NS) = range(57)  # fmt: skip

#: batch scratch of :func:`rhs3d_batch` (arrays (rows, nb); ``piv`` the pivot rows)
WorkB = namedtuple(  # noqa: PYI024
    "WorkB",
    ("S", "M1", "M2", "Mn", "MW", "C", "C12", "X1", "X2v", "Xn", "Wa", "gv", "Ab", "MP", "H",
     "A1", "Z1", "NtTw", "EA", "piv"),
)  # fmt: skip


@njit
def work3d_batch(mu: int, nb: int) -> WorkB:
    """Fresh scratch of :func:`rhs3d_batch` for ``nb`` rockets of ``mu`` modes."""
    return WorkB(
        np.empty((NS, nb)), np.empty((36, nb)), np.empty((36, nb)), np.empty((36, nb)),
        np.empty((36, nb)), np.empty((9, nb)), np.empty((9, nb)), np.empty((6, nb)),
        np.empty((6, nb)), np.empty((6, nb)), np.empty((6, nb)), np.empty((3, nb)),
        np.empty((42, nb)), np.empty((12, nb)), np.empty((12, nb)), np.empty((6 * mu, nb)),
        np.empty((mu, nb)), np.empty((3 * mu, nb)), np.empty((mu * (mu + 7), nb)),
        np.empty(nb, dtype=np.int64),
    )  # fmt: skip


@njit
def uniform_block(P: np.ndarray) -> bool:
    """Whether the rockets ``P`` (nb, n_params) share the option flags :func:`rhs3d_batch`
    reads from its first rocket, and none uses the aerodynamic point (``ALPHA_CP3``)."""
    for b in range(P.shape[0]):
        if P[b, lx.ALPHA_CP3] != 0.0:
            return False
        for k in (ix.O_GRAV, ix.O_AERO, ix.O_THRUST, ix.JETD, lx.MU3):
            if P[b, k] != P[0, k]:
                return False
    return True


@njit(error_model="numpy")
def _mass_blocks_b(M: np.ndarray, m: np.ndarray, s0: np.ndarray, s1: np.ndarray,
                   s2: np.ndarray) -> None:  # fmt: skip
    """Eq. (20) over the block: the m U, -s~ and s~ blocks of ``M`` (36, nb) (I untouched)."""
    nb = M.shape[1]
    for a in range(3):
        for c in range(3):
            for b in range(nb):
                M[6 * a + c, b] = 0.0
                M[6 * a + 3 + c, b] = 0.0
                M[6 * (3 + a) + c, b] = 0.0
    for a in range(3):
        for b in range(nb):
            M[7 * a, b] = m[b]
    for b in range(nb):
        # s~ = [[0, -s2, s1], [s2, 0, -s0], [-s1, s0, 0]]
        M[19, b], M[20, b] = -s2[b], s1[b]
        M[24, b], M[26, b] = s2[b], -s0[b]
        M[30, b], M[31, b] = -s1[b], s0[b]
        M[4, b], M[5, b] = s2[b], -s1[b]
        M[9, b], M[11, b] = -s2[b], s0[b]
        M[15, b], M[16, b] = s1[b], -s0[b]


@njit(error_model="numpy")
def _solve_aug_b(Ab: np.ndarray, n: int, ncol: int, S: np.ndarray, piv: np.ndarray) -> None:
    """:func:`._small_linalg.solve_aug` over the block: ``Ab`` (n ncol, nb) holds each rocket's
    ``[A | B]`` row-major; Gaussian elimination with the same partial pivoting (row exchanges
    per rocket) and the same operation order, so each rocket's X is bit-identical."""
    nb = Ab.shape[1]
    amax, fac, acc = S[_AMAX], S[_FAC], S[_ACC]
    for k in range(n):
        kk = k * ncol + k
        for b in range(nb):
            piv[b] = k
            amax[b] = abs(Ab[kk, b])
        for i in range(k + 1, n):
            ik = i * ncol + k
            for b in range(nb):
                v = abs(Ab[ik, b])
                if v > amax[b]:
                    amax[b] = v
                    piv[b] = i
        for b in range(nb):
            pb = piv[b]
            if pb != k:
                for j in range(k, ncol):
                    tmp = Ab[k * ncol + j, b]
                    Ab[k * ncol + j, b] = Ab[pb * ncol + j, b]
                    Ab[pb * ncol + j, b] = tmp
        for i in range(k + 1, n):
            ik = i * ncol + k
            for b in range(nb):
                fac[b] = Ab[ik, b] / Ab[kk, b]
            for j in range(k + 1, ncol):
                ij, kj = i * ncol + j, k * ncol + j
                for b in range(nb):
                    Ab[ij, b] -= fac[b] * Ab[kj, b]
    for k in range(n - 1, -1, -1):
        kk = k * ncol + k
        for j in range(n, ncol):
            kj = k * ncol + j
            for b in range(nb):
                acc[b] = Ab[kj, b]
            for c in range(k + 1, n):
                kc, cj = k * ncol + c, c * ncol + j
                for b in range(nb):
                    acc[b] -= Ab[kc, b] * Ab[cj, b]
            for b in range(nb):
                Ab[kj, b] = acc[b] / Ab[kk, b]


@njit(error_model="numpy")
def _body_b(
    t: np.ndarray,
    Y: np.ndarray,
    P: np.ndarray,
    PT: np.ndarray,
    MD: np.ndarray,
    o: tuple,
    W: np.ndarray,
    w: WorkB,
) -> None:
    """:func:`.kernel3d._body_into` over the block: ``M1, X1, A1, Z1, gv, C, C12`` of ``w``
    (Eqs. 19-34, 62-65); ``P`` (nb, n_params) and its transpose ``PT``, wind ``W`` (3, nb)."""
    nb = Y.shape[1]
    mu = int(P[0, lx.MU3])
    S, M1, X1, A1, Z1, NtTw, C, C12, gv = w.S, w.M1, w.X1, w.A1, w.Z1, w.NtTw, w.C, w.C12, w.gv
    oS, oI, oB, oG, oN, oP, oD = o.s0, o.i0, o.b, o.g, o.n, o.p, o.d
    oK, oC, oKT, oKD, oRC, oPC = o.k, o.c, o.kgt, o.kgd, o.rc0, o.phic
    oPM, oMID, oCP = o.phicm, o.phimid, o.phicp
    q0, qd0 = lx.NQ0, lx.NQ0 + mu
    OM, VL = lx.OMG, lx.VEL
    grav_mid = P[0, ix.O_GRAV] == 0.0
    aero_mid = P[0, ix.O_AERO] == 0.0
    thrust_body = P[0, ix.O_THRUST] == 0.0
    jet = P[0, ix.JETD] != 0.0

    # Eq. (25): s = S0 + b q
    for a in range(3):
        for b in range(nb):
            S[_S0 + a, b] = 0.0
    for i in range(mu):
        for a in range(3):
            for b in range(nb):
                S[_S0 + a, b] += MD[oB + a * mu + i, b] * Y[q0 + i, b]
    for a in range(3):
        for b in range(nb):
            S[_S0 + a, b] = MD[oS + a, b] + S[_S0 + a, b]

    # per rocket (transcendental functions): direction cosines (kinematics3d), gravity in
    # frame 1, thrust, air data (loads3d.air_data3d) and aerodynamic loads (aero3d)
    for b in range(nb):
        p = P[b]
        qw, qx, qy, qz = Y[lx.QUAT, b], Y[lx.QUAT + 1, b], Y[lx.QUAT + 2, b], Y[lx.QUAT + 3, b]
        nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if nq == 0.0:
            nq = math.nan
        qw, qx, qy, qz = qw / nq, qx / nq, qy / nq, qz / nq
        C[0, b] = 1 - 2 * (qy * qy + qz * qz)
        C[1, b] = 2 * (qx * qy - qw * qz)
        C[2, b] = 2 * (qx * qz + qw * qy)
        C[3, b] = 2 * (qx * qy + qw * qz)
        C[4, b] = 1 - 2 * (qx * qx + qz * qz)
        C[5, b] = 2 * (qy * qz - qw * qx)
        C[6, b] = 2 * (qx * qz - qw * qy)
        C[7, b] = 2 * (qy * qz + qw * qx)
        C[8, b] = 1 - 2 * (qx * qx + qy * qy)
        # C12 = Ry(d1) Rz(d2)
        d1, d2 = Y[lx.GYAW, b], Y[lx.GPITCH, b]
        c1, s1, c2, s2 = math.cos(d1), math.sin(d1), math.cos(d2), math.sin(d2)
        C12[0, b], C12[1, b], C12[2, b] = c1 * c2, -c1 * s2, s1
        C12[3, b], C12[4, b], C12[5, b] = s2, c2, 0.0
        C12[6, b], C12[7, b], C12[8, b] = -s1 * c2, s1 * s2, c1
        S[_SD, b], S[_CD, b] = s2, c2  # math.sin(d2), math.cos(d2) of the nozzle (Eq. 38)
        S[_T, b] = p[ix.THRUST] if t[b] < p[ix.TBURN] else 0.0
        g = p[ix.G]
        gv0, gv1, gv2 = -g * C[3, b], -g * C[4, b], -g * C[5, b]
        gv[0, b], gv[1, b], gv[2, b] = gv0, gv1, gv2
        m1 = MD[o.m1, b]
        S[_F0, b], S[_F1, b], S[_F2, b] = m1 * gv0, m1 * gv1, m1 * gv2
        if grav_mid:
            # 'midpoint' (Eqs. 64-65): weight at the undeformed mass-centre station
            a0, a1, a2 = MD[o.xcm, b], 0.0, 0.0
            b0, b1, b2 = m1 * gv0, m1 * gv1, m1 * gv2
        else:  # distributed: sum r m g = s x g
            a0, a1, a2 = S[_S0, b], S[_S1, b], S[_S2, b]
            b0, b1, b2 = gv0, gv1, gv2
        S[_TQ0, b] = a1 * b2 - a2 * b1
        S[_TQ1, b] = a2 * b0 - a0 * b2
        S[_TQ2, b] = a0 * b1 - a1 * b0
        # loads3d.air_data3d: ua = v^O - C^t wind
        w0, w1, w2 = W[0, b], W[1, b], W[2, b]
        ua0 = Y[VL, b] - (C[0, b] * w0 + C[3, b] * w1 + C[6, b] * w2)
        ua1 = Y[VL + 1, b] - (C[1, b] * w0 + C[4, b] * w1 + C[7, b] * w2)
        ua2 = Y[VL + 2, b] - (C[2, b] * w0 + C[5, b] * w1 + C[8, b] * w2)
        vp = math.sqrt(ua1 * ua1 + ua2 * ua2)
        v2 = ua0 * ua0 + vp * vp
        alpha = math.atan2(vp, ua0) if v2 > 0.0 else 0.0
        n2, n3 = (ua1 / vp, ua2 / vp) if vp > 0.0 else (0.0, 0.0)
        qbar = 0.5 * density(Y[lx.POS + 1, b], p) * v2
        fx, fn, mp = aero3d(qbar, alpha, n2, n3, p)
        S[_FX, b] = fx
        S[_FL1, b], S[_FL2, b] = fn * n2, fn * n3  # lateral force (0, fn n2, fn n3)
        if aero_mid:
            # printed Eq. (64): moment about e_m; lateral force at L/2 in Eq. (65)
            S[_TQ1, b] += mp * -n3
            S[_TQ2, b] += mp * n2
    for b in range(nb):
        S[_F0, b] += S[_FX, b]
        S[_F1, b] += S[_FL1, b]
        S[_F2, b] += S[_FL2, b]
    if not aero_mid:
        # lateral force at the deformed centre of pressure r = (x_cp, 0, 0) + phi_cp q
        for b in range(nb):
            S[_CR0, b] = PT[ix.XCP, b]
            S[_CR1, b] = 0.0
            S[_CR2, b] = 0.0
        for i in range(mu):
            for a in range(3):
                for b in range(nb):
                    S[_CR0 + a, b] += MD[oCP + a * mu + i, b] * Y[q0 + i, b]
        for b in range(nb):
            r0, r1, r2 = S[_CR0, b], S[_CR1, b], S[_CR2, b]
            fl1, fl2 = S[_FL1, b], S[_FL2, b]
            S[_TQ0, b] += r1 * fl2 - r2 * fl1
            S[_TQ1, b] += r2 * 0.0 - r0 * fl2
            S[_TQ2, b] += r0 * fl1 - r1 * 0.0
    if thrust_body:
        # Eqs. (22), (28), (62): thrust along x2 at the burning centroid r_c on body 1
        for a in range(3):
            for b in range(nb):
                S[_CR0 + a, b] = MD[oRC + a, b]
        for i in range(mu):
            for a in range(3):
                for b in range(nb):
                    S[_CR0 + a, b] += MD[oPC + a * mu + i, b] * Y[q0 + i, b]
        for b in range(nb):
            T = S[_T, b]
            ft0, ft1, ft2 = T * C12[0, b], T * C12[3, b], T * C12[6, b]
            r0, r1, r2 = S[_CR0, b], S[_CR1, b], S[_CR2, b]
            S[_F0, b] += ft0
            S[_F1, b] += ft1
            S[_F2, b] += ft2
            S[_TQ0, b] += r1 * ft2 - r2 * ft1
            S[_TQ1, b] += r2 * ft0 - r0 * ft2
            S[_TQ2, b] += r0 * ft1 - r1 * ft0
    if jet:
        for b in range(nb):
            m1, m2 = MD[o.m1, b], PT[ix.M2, b]
            xcg = (MD[oS, b] - m2 * PT[ix.R2, b]) / (m1 + m2)
            le = xcg + PT[ix.EXIT, b]
            c = (PT[ix.MFLOW, b] if t[b] < PT[ix.TBURN, b] else 0.0) * le * le
            S[_TQ1, b] -= c * Y[OM + 1, b]
            S[_TQ2, b] -= c * Y[OM + 2, b]

    # Eq. (27) completed: I1 = I0 + sum (N_i + N_i^t) q_i + sum_ij P_ij q_i q_j (M1's lower
    # right block); G(q)_i = g_i + sum_j q_j d_ji (into A1); NtTw_i = (N_i^t + sum_j q_j P_ij) w
    for a in range(3):
        for c in range(3):
            for b in range(nb):
                M1[6 * (3 + a) + 3 + c, b] = MD[oI + 3 * a + c, b]
        for i in range(mu):
            for b in range(nb):
                A1[6 * i + 3 + a, b] = MD[oG + a * mu + i, b]
    for i in range(mu):
        nI = oN + 9 * i
        for a in range(3):
            for c in range(3):
                r = 6 * (3 + a) + 3 + c
                for b in range(nb):
                    M1[r, b] += Y[q0 + i, b] * (MD[nI + 3 * a + c, b] + MD[nI + 3 * c + a, b])
            for b in range(nb):
                NtTw[3 * i + a, b] = (
                    MD[nI + a, b] * Y[OM, b]
                    + MD[nI + 3 + a, b] * Y[OM + 1, b]
                    + MD[nI + 6 + a, b] * Y[OM + 2, b]
                )
        for j in range(mu):
            pIJ = oP + 9 * (i * mu + j)
            dJI = oD + 3 * (j * mu + i)
            for a in range(3):
                pa = pIJ + 3 * a
                for c in range(3):
                    r = 6 * (3 + a) + 3 + c
                    for b in range(nb):
                        M1[r, b] += (Y[q0 + i, b] * Y[q0 + j, b]) * MD[pa + c, b]
                for b in range(nb):
                    A1[6 * i + 3 + a, b] += Y[q0 + j, b] * MD[dJI + a, b]
                for b in range(nb):
                    NtTw[3 * i + a, b] += Y[q0 + j, b] * (
                        MD[pa, b] * Y[OM, b] + MD[pa + 1, b] * Y[OM + 1, b]
                        + MD[pa + 2, b] * Y[OM + 2, b]
                    )  # fmt: skip

    # Eq. (20): M1 = [[m1 U, -s~], [s~, I1]]
    _mass_blocks_b(M1, MD[o.m1], S[_S0], S[_S1], S[_S2])
    # Eq. (22): X1 = {w~(w~ s + 2 b qdot) - f_ext; w~ I1 w + 2 sum N_i^t qdot_i w - t_ext}
    for a in range(3):
        for b in range(nb):
            S[_BD0 + a, b] = 0.0
            S[_NQ0 + a, b] = 0.0
    for i in range(mu):
        for a in range(3):
            for b in range(nb):
                S[_BD0 + a, b] += MD[oB + a * mu + i, b] * Y[qd0 + i, b]
            for b in range(nb):
                S[_NQ0 + a, b] += Y[qd0 + i, b] * NtTw[3 * i + a, b]
    for b in range(nb):
        w0, w1, w2 = Y[OM, b], Y[OM + 1, b], Y[OM + 2, b]
        s0, s1, s2 = S[_S0, b], S[_S1, b], S[_S2, b]
        c0, c1, c2 = w1 * s2 - w2 * s1, w2 * s0 - w0 * s2, w0 * s1 - w1 * s0
        e0, e1, e2 = c0 + 2.0 * S[_BD0, b], c1 + 2.0 * S[_BD1, b], c2 + 2.0 * S[_BD2, b]
        c0, c1, c2 = w1 * e2 - w2 * e1, w2 * e0 - w0 * e2, w0 * e1 - w1 * e0
        X1[0, b], X1[1, b], X1[2, b] = c0 - S[_F0, b], c1 - S[_F1, b], c2 - S[_F2, b]
        iw0 = M1[21, b] * w0 + M1[22, b] * w1 + M1[23, b] * w2
        iw1 = M1[27, b] * w0 + M1[28, b] * w1 + M1[29, b] * w2
        iw2 = M1[33, b] * w0 + M1[34, b] * w1 + M1[35, b] * w2
        c0, c1, c2 = w1 * iw2 - w2 * iw1, w2 * iw0 - w0 * iw2, w0 * iw1 - w1 * iw0
        X1[3, b] = c0 + 2.0 * S[_NQ0, b] - S[_TQ0, b]
        X1[4, b] = c1 + 2.0 * S[_NQ1, b] - S[_TQ1, b]
        X1[5, b] = c2 + 2.0 * S[_NQ2, b] - S[_TQ2, b]
    # Eq. (21): A1 = [b^t, G^t]; Eqs. (31)-(32): Z1 = -w^t D_i w + 2 w . sum_j d_ji qdot_j
    #   + K q + C qdot - (T Kg_T + fx Kg_D) q - phi^t f_ext  (geometric stiffness, erratum 2)
    for i in range(mu):
        for a in range(3):
            for b in range(nb):
                A1[6 * i + a, b] = MD[oB + a * mu + i, b]
        for k in range(_KQ, _CR2 + 1):
            for b in range(nb):
                S[k, b] = 0.0
        for j in range(mu):
            ij = i * mu + j
            dJI = oD + 3 * (j * mu + i)
            for b in range(nb):
                S[_KQ, b] += MD[oK + ij, b] * Y[q0 + j, b]
            for b in range(nb):
                S[_CQ, b] += MD[oC + ij, b] * Y[qd0 + j, b]
            for b in range(nb):
                S[_GQ, b] += MD[oKT + ij, b] * Y[q0 + j, b]
            for b in range(nb):
                S[_DQ, b] += MD[oKD + ij, b] * Y[q0 + j, b]
            for a in range(3):
                for b in range(nb):
                    S[_CR0 + a, b] += MD[dJI + a, b] * Y[qd0 + j, b]
        if grav_mid:
            for b in range(nb):
                Z1[i, b] = MD[o.m1, b] * (
                    MD[oPM + i, b] * w.gv[0, b] + MD[oPM + mu + i, b] * w.gv[1, b]
                    + MD[oPM + 2 * mu + i, b] * w.gv[2, b]
                )  # fmt: skip
        else:  # int phi . g dm
            for b in range(nb):
                Z1[i, b] = (
                    MD[oB + i, b] * w.gv[0, b] + MD[oB + mu + i, b] * w.gv[1, b]
                    + MD[oB + 2 * mu + i, b] * w.gv[2, b]
                )  # fmt: skip
        oF = oMID if aero_mid else oCP
        for b in range(nb):
            qm = Z1[i, b] + (MD[oF + mu + i, b] * S[_FL1, b] + MD[oF + 2 * mu + i, b] * S[_FL2, b])
            zi = S[_KQ, b] + S[_CQ, b] - S[_T, b] * S[_GQ, b] - S[_FX, b] * S[_DQ, b] - qm
            w0, w1, w2 = Y[OM, b], Y[OM + 1, b], Y[OM + 2, b]
            wn = w0 * NtTw[3 * i, b] + w1 * NtTw[3 * i + 1, b] + w2 * NtTw[3 * i + 2, b]
            zi += -wn + 2.0 * (w0 * S[_CR0, b] + w1 * S[_CR1, b] + w2 * S[_CR2, b])
            Z1[i, b] = zi


@njit(error_model="numpy")
def rhs3d_batch(
    t: np.ndarray,
    Y: np.ndarray,
    P: np.ndarray,
    PT: np.ndarray,
    MD: np.ndarray,
    mode: int,
    U: np.ndarray,
    W: np.ndarray,
    DY: np.ndarray,
    TAU: np.ndarray,
    w: WorkB,
) -> None:
    """:func:`.kernel3d.rhs3d_ws` of ``nb`` rockets, batch-major (bit-identical per rocket).

    Parameters
    ----------
    t : (nb,) times (s).
    Y : (17 + 2 mu, nb) states, column b the state of rocket b (layout :mod:`.layout3d`).
    P, PT : (nb, n_params) parameters and their transpose (n_params, nb).
    MD : (modal_size(mu), nb) modal data at each rocket's time.
    mode : ``MODE_ACCEL`` or ``MODE_TORQUE`` (the same for the block).
    U : (2, nb) inputs of the mode; W : (3, nb) inertial wind (m/s).
    DY : output (17 + 2 mu, nb); TAU : output (2, nb), the gimbal torques (N m).
    w : scratch, :func:`work3d_batch`.
    """
    nb = Y.shape[1]
    mu = int(P[0, lx.MU3])
    o = lx.modal_offsets(mu)
    S, M1, M2, Mn, MW, C, C12 = w.S, w.M1, w.M2, w.Mn, w.MW, w.C, w.C12
    X1, X2v, Xn, Wa, gv = w.X1, w.X2v, w.Xn, w.Wa, w.gv
    Ab, MP, H, A1, Z1, EA = w.Ab, w.MP, w.H, w.A1, w.Z1, w.EA
    OM, ne = lx.OMG, mu + 7

    _body_b(t, Y, P, PT, MD, o, W, w)

    # Eqs. (50)-(51): M1_hat = M1 - A1^t E1^-1 A1, X1_hat = X1 - A1^t E1^-1 Z1
    # (EA = [E1 | A1 | Z1] -> [. | Y | z] by one elimination; M1_hat into Ab, X1_hat into X1)
    oE = o.e
    for i in range(mu):
        for j in range(mu):
            for b in range(nb):
                EA[i * ne + j, b] = MD[oE + i * mu + j, b]
        for c in range(6):
            for b in range(nb):
                EA[i * ne + mu + c, b] = A1[6 * i + c, b]
        for b in range(nb):
            EA[i * ne + mu + 6, b] = Z1[i, b]
    _solve_aug_b(EA, mu, ne, S, w.piv)
    acc = S[_ACC]
    for r in range(6):
        for c in range(7):
            for b in range(nb):
                acc[b] = 0.0
            for i in range(mu):
                for b in range(nb):
                    acc[b] += A1[6 * i + r, b] * EA[i * ne + mu + c, b]
            if c < 6:
                for b in range(nb):
                    Ab[7 * r + c, b] = M1[6 * r + c, b] - acc[b]
            else:
                for b in range(nb):
                    X1[r, b] -= acc[b]

    # nozzle (body 2) in frame 2; Eq. (20) for the nozzle: M2 = [[m2 U, -s2~], [s2~, I2]],
    # s2 = (-m2 r2, 0, 0), I2 = diag(J2x, J2, J2)
    for b in range(nb):
        S[_FAC, b] = -PT[ix.M2, b] * PT[ix.R2, b]
        S[_ACC, b] = 0.0
    _mass_blocks_b(M2, PT[ix.M2], S[_FAC], S[_ACC], S[_ACC])
    for a in range(3):
        for c in range(3):
            for b in range(nb):
                M2[6 * (3 + a) + 3 + c, b] = 0.0
    for b in range(nb):
        M2[21, b], M2[28, b], M2[35, b] = PT[lx.J2X, b], PT[ix.J2, b], PT[ix.J2, b]
    torque = mode != lx.MODE_ACCEL
    gthrust = PT[ix.O_THRUST, 0] != 0.0
    # one stored row per loop below (LLVM vectorises a loop over few arrays); rows of S:
    # rg = R thetadot, v = w^(2), e = C12 R thetadot, x = w~ e, at, g2 = C12^t g
    for b in range(nb):
        S[_RG0, b] = S[_SD, b] * Y[lx.GYAWD, b]  # Eq. (38): R = [[sin, 0], [cos, 0], [0, 1]]
    for b in range(nb):
        S[_RG1, b] = S[_CD, b] * Y[lx.GYAWD, b]
    for b in range(nb):
        S[_RG2, b] = 1.0 * Y[lx.GPITCHD, b]
    for a in range(3):
        # Eq. (37): w^(2) = C12^t w^1 + R thetadot
        for b in range(nb):
            S[_V0 + a, b] = (
                C12[a, b] * Y[OM, b] + C12[3 + a, b] * Y[OM + 1, b]
                + C12[6 + a, b] * Y[OM + 2, b] + S[_RG0 + a, b]
            )  # fmt: skip
    for c in range(3):
        # Eq. (41) without the R thetaddot term: [Rdot + C12^t w~ C12 R] thetadot
        for b in range(nb):
            S[_E0 + c, b] = (
                C12[3 * c, b] * S[_RG0, b] + C12[3 * c + 1, b] * S[_RG1, b]
                + C12[3 * c + 2, b] * S[_RG2, b]
            )  # fmt: skip
    for b in range(nb):
        S[_X0, b] = Y[OM + 1, b] * S[_E2, b] - Y[OM + 2, b] * S[_E1, b]
    for b in range(nb):
        S[_X1, b] = Y[OM + 2, b] * S[_E0, b] - Y[OM, b] * S[_E2, b]
    for b in range(nb):
        S[_X2, b] = Y[OM, b] * S[_E1, b] - Y[OM + 1, b] * S[_E0, b]
    for b in range(nb):  # Rdot thetadot
        S[_AT0, b] = S[_CD, b] * Y[lx.GPITCHD, b] * Y[lx.GYAWD, b]
    for b in range(nb):
        S[_AT1, b] = -S[_SD, b] * Y[lx.GPITCHD, b] * Y[lx.GYAWD, b]
    for a in range(2):
        for b in range(nb):
            S[_AT0 + a, b] = (
                S[_AT0 + a, b] + C12[a, b] * S[_X0, b] + C12[3 + a, b] * S[_X1, b]
                + C12[6 + a, b] * S[_X2, b]
            )  # fmt: skip
    for b in range(nb):
        S[_AT2, b] = C12[2, b] * S[_X0, b] + C12[5, b] * S[_X1, b] + C12[8, b] * S[_X2, b]
    for a in range(3):
        for b in range(nb):
            S[_G0 + a, b] = (
                C12[a, b] * gv[0, b] + C12[3 + a, b] * gv[1, b] + C12[6 + a, b] * gv[2, b]
            )
    # Eq. (46) with the velocity part of alpha_t: X2v = M2 {0; at_v} + {w2~w2~ s2 - f2; ...}
    # with s2 = (s20, 0, 0) (S[_FAC]), f2 = m2 g2 (+ thrust along x2, 'gimbal'), the weight's
    # moment t2 = s2 x g2 and the nozzle's inertia diag(J2x, J2, J2)
    for r in range(6):
        for b in range(nb):
            X2v[r, b] = (
                M2[6 * r + 3, b] * S[_AT0, b] + M2[6 * r + 4, b] * S[_AT1, b]
                + M2[6 * r + 5, b] * S[_AT2, b]
            )  # fmt: skip
    for b in range(nb):
        f20 = PT[ix.M2, b] * S[_G0, b]
        if gthrust:
            f20 += S[_T, b]
        v20, v21, v22, s20 = S[_V0, b], S[_V1, b], S[_V2, b], S[_FAC, b]
        x1, x2 = v22 * s20 - v20 * 0.0, v20 * 0.0 - v21 * s20
        X2v[0, b] = (v21 * x2 - v22 * x1 - f20) + X2v[0, b]
    for b in range(nb):
        v20, v21, v22, s20 = S[_V0, b], S[_V1, b], S[_V2, b], S[_FAC, b]
        x0, x2 = v21 * 0.0 - v22 * 0.0, v20 * 0.0 - v21 * s20
        X2v[1, b] = (v22 * x0 - v20 * x2 - PT[ix.M2, b] * S[_G1, b]) + X2v[1, b]
    for b in range(nb):
        v20, v21, v22, s20 = S[_V0, b], S[_V1, b], S[_V2, b], S[_FAC, b]
        x0, x1 = v21 * 0.0 - v22 * 0.0, v22 * s20 - v20 * 0.0
        X2v[2, b] = (v20 * x1 - v21 * x0 - PT[ix.M2, b] * S[_G2, b]) + X2v[2, b]
    for b in range(nb):
        v21, v22, J2 = S[_V1, b], S[_V2, b], PT[ix.J2, b]
        t20 = 0.0 * S[_G2, b] - 0.0 * S[_G1, b]
        X2v[3, b] = (v21 * (J2 * v22) - v22 * (J2 * v21) - t20) + X2v[3, b]
    for b in range(nb):
        v20, v22 = S[_V0, b], S[_V2, b]
        t21 = 0.0 * S[_G0, b] - S[_FAC, b] * S[_G2, b]
        X2v[4, b] = (v22 * (PT[lx.J2X, b] * v20) - v20 * (PT[ix.J2, b] * v22) - t21) + X2v[4, b]
    for b in range(nb):
        v20, v21 = S[_V0, b], S[_V1, b]
        t22 = S[_FAC, b] * S[_G1, b] - 0.0 * S[_G0, b]
        X2v[5, b] = (v20 * (PT[ix.J2, b] * v21) - v21 * (PT[lx.J2X, b] * v20) - t22) + X2v[5, b]
    # Eq. (44): W = diag(C12^t, C12^t); Eq. (A1): Pi = [0; R]; MP = M2 Pi
    for r in range(6):
        for b in range(nb):
            MP[2 * r, b] = M2[6 * r + 3, b] * S[_SD, b] + M2[6 * r + 4, b] * S[_CD, b]
        for b in range(nb):
            MP[2 * r + 1, b] = M2[6 * r + 5, b] * 1.0
    if not torque:
        # Eq. (46): X2 = X2v + M2 {0; R thetaddot}; Eq. (53): [W^t M2 W + M1_hat] a = -(...)
        for r in range(6):
            for b in range(nb):
                Xn[r, b] = X2v[r, b] + (MP[2 * r, b] * U[0, b] + MP[2 * r + 1, b] * U[1, b])
            for c in range(6):
                for b in range(nb):
                    Mn[6 * r + c, b] = M2[6 * r + c, b]
    else:
        # Eqs. (A2)-(A4): mu_g = R^t I2 R; M = [U - M2 Pi mu^-1 Pi^t] M2;
        # X = [U - M2 Pi mu^-1 Pi^t] X2 + M2 Pi mu^-1 tau  (erratum 3: + sign); inv2
        for b in range(nb):
            R00, R10 = S[_SD, b], S[_CD, b]
            mg00 = R00 * PT[lx.J2X, b] * R00 + R10 * PT[ix.J2, b] * R10
            mg11 = 1.0 * PT[ix.J2, b] * 1.0
            det = mg00 * mg11 - 0.0 * 0.0
            S[_MI00, b], S[_MI01, b] = mg11 / det, -0.0 / det
            S[_MI10, b], S[_MI11, b] = -0.0 / det, mg00 / det
        for r in range(6):
            for b in range(nb):
                H[2 * r, b] = MP[2 * r, b] * S[_MI00, b] + MP[2 * r + 1, b] * S[_MI10, b]
            for b in range(nb):
                H[2 * r + 1, b] = MP[2 * r, b] * S[_MI01, b] + MP[2 * r + 1, b] * S[_MI11, b]
        for b in range(nb):  # Pi^t X2v
            S[_X0, b] = S[_SD, b] * X2v[3, b] + S[_CD, b] * X2v[4, b]
        for b in range(nb):
            S[_X1, b] = 1.0 * X2v[5, b]
        for r in range(6):
            for c in range(6):
                for b in range(nb):
                    Mn[6 * r + c, b] = M2[6 * r + c, b] - (
                        H[2 * r, b] * MP[2 * c, b] + H[2 * r + 1, b] * MP[2 * c + 1, b]
                    )
            for b in range(nb):
                Xn[r, b] = X2v[r, b] - (H[2 * r, b] * S[_X0, b] + H[2 * r + 1, b] * S[_X1, b])
            for b in range(nb):
                Xn[r, b] = Xn[r, b] + (H[2 * r, b] * U[0, b] + H[2 * r + 1, b] * U[1, b])
    # Eq. (53) / (A5): [W^t Mn W + M1_hat] a = -(W^t Xn + X1_hat)
    for r in range(6):
        for bj in range(2):
            for c in range(3):
                for b in range(nb):
                    MW[6 * r + 3 * bj + c, b] = (
                        Mn[6 * r + 3 * bj, b] * C12[3 * c, b]
                        + Mn[6 * r + 3 * bj + 1, b] * C12[3 * c + 1, b]
                        + Mn[6 * r + 3 * bj + 2, b] * C12[3 * c + 2, b]
                    )
    for bi in range(2):
        for a in range(3):
            r = 3 * bi + a
            for c in range(6):
                for b in range(nb):
                    Ab[7 * r + c, b] += (
                        C12[3 * a, b] * MW[6 * (3 * bi) + c, b]
                        + C12[3 * a + 1, b] * MW[6 * (3 * bi + 1) + c, b]
                        + C12[3 * a + 2, b] * MW[6 * (3 * bi + 2) + c, b]
                    )
            for b in range(nb):
                wx = (
                    C12[3 * a, b] * Xn[3 * bi, b] + C12[3 * a + 1, b] * Xn[3 * bi + 1, b]
                    + C12[3 * a + 2, b] * Xn[3 * bi + 2, b]
                )  # fmt: skip
                Ab[7 * r + 6, b] = -(wx + X1[r, b])
    _solve_aug_b(Ab, 6, 7, S, w.piv)
    # hinge term Pi^t (M2 W a + X2) (X2v in torque mode); W a = {C12^t a_O; C12^t alpha}
    for bi in range(2):
        for c in range(3):
            for b in range(nb):
                Wa[3 * bi + c, b] = (
                    C12[c, b] * Ab[7 * (3 * bi) + 6, b]
                    + C12[3 + c, b] * Ab[7 * (3 * bi + 1) + 6, b]
                    + C12[6 + c, b] * Ab[7 * (3 * bi + 2) + 6, b]
                )
    VL, NQ = lx.VEL, lx.NQ0
    for a in range(3):
        for b in range(nb):
            S[_H3 + a, b] = 0.0
        for j in range(6):
            for b in range(nb):
                S[_H3 + a, b] += M2[6 * (3 + a) + j, b] * Wa[j, b]
    if not torque:
        # gimbal torques: tau = Pi^t (M2 W a + X2)  (Eq. 72 is -tau_2 in the plane)
        for b in range(nb):
            TAU[0, b] = S[_SD, b] * (S[_H3, b] + Xn[3, b]) + S[_CD, b] * (S[_H4, b] + Xn[4, b])
        for b in range(nb):
            TAU[1, b] = 1.0 * (S[_H5, b] + Xn[5, b])
        for b in range(nb):
            DY[lx.GYAWD, b] = U[0, b]
        for b in range(nb):
            DY[lx.GPITCHD, b] = U[1, b]
    else:
        # Eq. (A6): thetaddot = -mu^-1 [Pi^t (M2 W a + X2) - tau]
        for b in range(nb):
            S[_X0, b] = U[0, b] - (
                S[_SD, b] * (S[_H3, b] + X2v[3, b]) + S[_CD, b] * (S[_H4, b] + X2v[4, b])
            )
        for b in range(nb):
            S[_X1, b] = U[1, b] - 1.0 * (S[_H5, b] + X2v[5, b])
        for b in range(nb):
            DY[lx.GYAWD, b] = S[_MI00, b] * S[_X0, b] + S[_MI01, b] * S[_X1, b]
        for b in range(nb):
            DY[lx.GPITCHD, b] = S[_MI10, b] * S[_X0, b] + S[_MI11, b] * S[_X1, b]
        for a in range(2):
            for b in range(nb):
                TAU[a, b] = U[a, b]
    # kinematics: Eq. (35) a^O = vdot + w~ v, Eq. (36) alpha^1 = wdot
    for c in range(3):
        for b in range(nb):
            DY[lx.POS + c, b] = (
                C[3 * c, b] * Y[VL, b] + C[3 * c + 1, b] * Y[VL + 1, b]
                + C[3 * c + 2, b] * Y[VL + 2, b]
            )  # fmt: skip
        for b in range(nb):
            DY[OM + c, b] = Ab[7 * (3 + c) + 6, b]
    for b in range(nb):
        DY[VL, b] = Ab[6, b] - (Y[OM + 1, b] * Y[VL + 2, b] - Y[OM + 2, b] * Y[VL + 1, b])
    for b in range(nb):
        DY[VL + 1, b] = Ab[13, b] - (Y[OM + 2, b] * Y[VL, b] - Y[OM, b] * Y[VL + 2, b])
    for b in range(nb):
        DY[VL + 2, b] = Ab[20, b] - (Y[OM, b] * Y[VL + 1, b] - Y[OM + 1, b] * Y[VL, b])
    # quaternion rate 1/2 q (x) (0, w) (kinematics3d.quat_rate)
    Q = lx.QUAT
    for b in range(nb):
        DY[Q, b] = 0.5 * (-Y[Q + 1, b] * Y[OM, b] - Y[Q + 2, b] * Y[OM + 1, b]
                          - Y[Q + 3, b] * Y[OM + 2, b])  # fmt: skip
    for b in range(nb):
        DY[Q + 1, b] = 0.5 * (Y[Q, b] * Y[OM, b] + Y[Q + 2, b] * Y[OM + 2, b]
                              - Y[Q + 3, b] * Y[OM + 1, b])  # fmt: skip
    for b in range(nb):
        DY[Q + 2, b] = 0.5 * (Y[Q, b] * Y[OM + 1, b] + Y[Q + 3, b] * Y[OM, b]
                              - Y[Q + 1, b] * Y[OM + 2, b])  # fmt: skip
    for b in range(nb):
        DY[Q + 3, b] = 0.5 * (Y[Q, b] * Y[OM + 2, b] + Y[Q + 1, b] * Y[OM + 1, b]
                              - Y[Q + 2, b] * Y[OM, b])  # fmt: skip
    for b in range(nb):
        DY[lx.GYAW, b] = Y[lx.GYAWD, b]
    for b in range(nb):
        DY[lx.GPITCH, b] = Y[lx.GPITCHD, b]
    # Eq. (48): qddot = -E1^-1 (A1 a + Z1) = -(Y a + z)
    for i in range(mu):
        for b in range(nb):
            acc[b] = EA[i * ne + mu + 6, b]
        for c in range(6):
            for b in range(nb):
                acc[b] += EA[i * ne + mu + c, b] * Ab[7 * c + 6, b]
        for b in range(nb):
            DY[NQ + i, b] = Y[NQ + mu + i, b]
            DY[NQ + mu + i, b] = -acc[b]
