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
"""

from __future__ import annotations

import numpy as np

from . import layout as ix
from . import layout3d as lx
from ._jit import njit
from .kinematics3d import gimbal_dcm, gimbal_R, gimbal_Rdot, quat_rate, quat_to_dcm, skew
from .loads import mass_flow, thrust
from .loads3d import aero3d, air_data3d

__all__ = ["rhs3d", "body_terms"]


@njit
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


@njit
def body_terms(t: float, y: np.ndarray, p: np.ndarray, md: np.ndarray, wind: np.ndarray) -> tuple:
    """Body-1 blocks of Eqs. (19) and (29): ``M1 (6,6), X1 (6,), A1 (mu,6), E1 (mu,mu), Z1``.

    ``M1 {a^O; alpha^1} + A1^t qddot + X1 = 0`` and ``A1 {a^O; alpha^1} + E1 qddot + Z1 = 0``,
    external loads on body 1 included.  Also returns C (frame 1 -> inertial) and C12.
    """
    mu = int(p[lx.MU3])
    o = lx.modal_offsets(mu)
    m1 = md[o[0]]
    S0 = md[o[1] : o[1] + 3]
    I0 = md[o[2] : o[2] + 9].reshape((3, 3))
    B = md[o[3] : o[3] + 3 * mu].reshape((3, mu))
    G0 = md[o[4] : o[4] + 3 * mu].reshape((3, mu))
    N = md[o[5] : o[5] + 9 * mu].reshape((mu, 3, 3))
    E = md[o[6] : o[6] + mu * mu].reshape((mu, mu))
    P = md[o[7] : o[7] + 9 * mu * mu].reshape((mu, mu, 3, 3))
    D = md[o[8] : o[8] + 3 * mu * mu].reshape((mu, mu, 3))
    K = md[o[9] : o[9] + mu * mu].reshape((mu, mu))
    Cd = md[o[10] : o[10] + mu * mu].reshape((mu, mu))
    KGT = md[o[11] : o[11] + mu * mu].reshape((mu, mu))
    KGD = md[o[12] : o[12] + mu * mu].reshape((mu, mu))
    RC0 = md[o[13] : o[13] + 3]
    PHIC = md[o[14] : o[14] + 3 * mu].reshape((3, mu))
    XCM = md[o[15]]
    PHICM = md[o[16] : o[16] + 3 * mu].reshape((3, mu))
    PHIMID = md[o[17] : o[17] + 3 * mu].reshape((3, mu))
    PHICP = md[o[18] : o[18] + 3 * mu].reshape((3, mu))

    q = y[lx.NQ0 : lx.NQ0 + mu].copy()
    qd = y[lx.NQ0 + mu : lx.NQ0 + 2 * mu].copy()
    v = y[lx.VEL : lx.VEL + 3].copy()
    w = y[lx.OMG : lx.OMG + 3].copy()
    C = quat_to_dcm(y[lx.QUAT : lx.QUAT + 4])
    C12 = gimbal_dcm(y[lx.GYAW], y[lx.GPITCH])
    T = thrust(t, p)
    g = p[ix.G]
    gv = -g * C[1, :].copy()  # gravity (inertial -Y) in frame 1: C^t (0, -g, 0)

    # Eq. (25): s = S0 + b q; Eq. (27) completed: I1 = I0 + sum (N_i + N_i^t) q_i
    #   + sum_ij P_ij q_i q_j; G(q)_i = g_i + sum_j q_j d_ji (rotational coupling)
    s = S0 + B @ q
    I1 = I0.copy()
    Gq = G0.copy()
    NtTw = np.zeros((mu, 3))  # (N_i^t + sum_j q_j P_ij) w  (Eqs. 22, 33)
    for i in range(mu):
        I1 += q[i] * (N[i] + N[i].T)
        Nt = N[i].T.copy()
        for j in range(mu):
            I1 += q[i] * q[j] * P[i, j]
            Gq[:, i] += q[j] * D[j, i]
            Nt += q[j] * P[i, j]
        NtTw[i] = Nt @ w

    # external loads on body 1 (frame 1, moments about O) and modal forces phi^t f_ext
    F1 = m1 * gv
    T1 = np.zeros(3)
    Qm = np.zeros(mu)
    if p[ix.O_GRAV] == 0.0:
        # 'midpoint' (Eqs. 64-65): weight at the undeformed mass-centre station
        T1 += _cross(np.array([XCM, 0.0, 0.0]), m1 * gv)
        Qm += m1 * (PHICM.T @ gv)
    else:
        T1 += _cross(s, gv)  # distributed: sum r m g = s x g
        Qm += B.T @ gv  # int phi . g dm
    qbar, alpha_t, n2, n3 = air_data3d(C, v, y[lx.POS + 1], p, wind)
    fx, fn, mp = aero3d(qbar, alpha_t, n2, n3, p)
    flat = np.array([0.0, fn * n2, fn * n3])
    F1[0] += fx
    F1 += flat
    if p[ix.O_AERO] == 0.0:
        # printed Eq. (64): moment qbar As (Lm Cm + 0.0212 L alpha) about e_m; the lateral
        # force at L/2 in the vibration equations (Eq. 65)
        T1 += mp * np.array([0.0, -n3, n2])
        Qm += PHIMID.T @ flat
    else:
        rcp = np.array([p[ix.XCP], 0.0, 0.0]) + PHICP @ q
        T1 += _cross(rcp, flat)
        Qm += PHICP.T @ flat
    if p[ix.O_THRUST] == 0.0:
        # Eqs. (22), (28), (62): thrust mdot Ve along x2 at the burning centroid r_c on body 1
        ft = T * C12[:, 0].copy()
        rc = RC0 + PHIC @ q
        F1 += ft
        T1 += _cross(rc, ft)
    if p[ix.JETD] != 0.0:
        xcg = (S0[0] - p[ix.M2] * p[ix.R2]) / (m1 + p[ix.M2])
        le = xcg + p[ix.EXIT]
        c = mass_flow(t, p) * le * le
        T1[1] -= c * w[1]
        T1[2] -= c * w[2]

    # Eq. (20): M1 = [[m1 U, -s~], [s~, I1]]
    M1 = np.zeros((6, 6))
    st = skew(s)
    for a in range(3):
        M1[a, a] = m1
    M1[:3, 3:] = -st
    M1[3:, :3] = st
    M1[3:, 3:] = I1
    # Eq. (22): X1 = {w~(w~ s + 2 b qdot) - f_ext; w~ I1 w + 2 sum N_i^t qdot_i w - t_ext}
    X1 = np.zeros(6)
    X1[:3] = _cross(w, _cross(w, s) + 2.0 * (B @ qd)) - F1
    X1[3:] = _cross(w, I1 @ w) + 2.0 * (qd @ NtTw) - T1
    # Eq. (21): A1 = [b^t, G^t]
    A1 = np.zeros((mu, 6))
    A1[:, :3] = B.T
    A1[:, 3:] = Gq.T
    # Eqs. (31)-(32): Z1 = -w^t D_i w + 2 w . sum_j d_ji qdot_j + K q + C qdot
    #   - (T Kg_T + fx Kg_D) q - phi^t f_ext   (geometric stiffness softens, erratum 2)
    Z1 = K @ q + Cd @ qd - T * (KGT @ q) - fx * (KGD @ q) - Qm
    for i in range(mu):
        cor = np.zeros(3)
        for j in range(mu):
            cor += D[j, i] * qd[j]
        Z1[i] += -(w @ NtTw[i]) + 2.0 * (w @ cor)
    return M1, X1, A1, E, Z1, C, C12, gv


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
    dy : output, same shape as ``y``.
    tau : output (2,), the gimbal torques (by the body on the nozzle, N m).
    """
    mu = int(p[lx.MU3])
    M1, X1, A1, E, Z1, C, C12, gv = body_terms(t, y, p, md, wind)

    # Eqs. (50)-(51): M1_hat = M1 - A1^t E1^-1 A1, X1_hat = X1 - A1^t E1^-1 Z1
    if mu > 0:
        Y = np.linalg.solve(E, A1)
        z = np.linalg.solve(E, Z1)
        M1h = M1 - A1.T @ Y
        X1h = X1 - A1.T @ z
    else:
        Y = np.zeros((0, 6))
        z = np.zeros(0)
        M1h, X1h = M1, X1

    # nozzle (body 2) in frame 2
    m2, r2, J2, J2x = p[ix.M2], p[ix.R2], p[ix.J2], p[lx.J2X]
    d2, d1d, d2d = y[lx.GPITCH], y[lx.GYAWD], y[lx.GPITCHD]
    R = gimbal_R(d2)
    Rd = gimbal_Rdot(d2, d2d)
    gd = np.array([d1d, d2d])
    w = y[lx.OMG : lx.OMG + 3].copy()
    C12t = C12.T.copy()
    # Eq. (37): w^(2) = C12^t w^1 + R thetadot
    w2 = C12t @ w + R @ gd
    # Eq. (41) without the R thetaddot term: [Rdot + C12^t w~ C12 R] thetadot
    at_v = (Rd + C12t @ skew(w) @ C12 @ R) @ gd
    s2 = np.array([-m2 * r2, 0.0, 0.0])
    I2 = np.diag(np.array([J2x, J2, J2]))
    M2 = np.zeros((6, 6))
    s2t = skew(s2)
    for a in range(3):
        M2[a, a] = m2
    M2[:3, 3:] = -s2t
    M2[3:, :3] = s2t
    M2[3:, 3:] = I2
    # external loads on the nozzle: weight at its mass centre, thrust along x2 ('gimbal')
    g2 = C12t @ gv
    f2 = m2 * g2
    if p[ix.O_THRUST] != 0.0:
        f2[0] += thrust(t, p)
    t2 = _cross(s2, g2)
    # Eq. (46) with the velocity part of alpha_t: X2v = M2 {0; at_v} + {w2~w2~ s2 - f2; ...}
    X2v = np.zeros(6)
    X2v[:3] = _cross(w2, _cross(w2, s2)) - f2
    X2v[3:] = _cross(w2, I2 @ w2) - t2
    X2v += M2[:, 3:].copy() @ at_v
    # Eq. (44): W = diag(C12^t, C12^t); Eq. (A1): Pi = [0; R]
    Wm = np.zeros((6, 6))
    Wm[:3, :3] = C12t
    Wm[3:, 3:] = C12t
    Pi = np.zeros((6, 2))
    Pi[3:, :] = R
    MP = M2 @ Pi

    if mode == lx.MODE_ACCEL:
        # Eq. (46): X2 = X2v + M2 {0; R thetaddot}; Eq. (53): [W^t M2 W + M1_hat] a = -(...)
        X2 = X2v + MP @ u
        Amat = Wm.T @ M2 @ Wm + M1h
        a = np.linalg.solve(Amat, -(Wm.T @ X2 + X1h))
        # gimbal torques: tau = Pi^t (M2 W a + X2)  (Eq. 72 is -tau_2 in the plane)
        tq = Pi.T @ (M2 @ (Wm @ a) + X2)
        gdd = u.copy()
    else:
        # Eqs. (A2)-(A4): mu_g = R^t I2 R; M = [U - M2 Pi mu^-1 Pi^t] M2;
        # X = [U - M2 Pi mu^-1 Pi^t] X2 + M2 Pi mu^-1 tau  (erratum 3: + sign)
        mug = R.T @ I2 @ R
        H = MP @ np.linalg.inv(mug)
        Mn = M2 - H @ MP.T
        Xn = X2v - H @ (Pi.T @ X2v) + H @ u
        # Eq. (A5)
        Amat = Wm.T @ Mn @ Wm + M1h
        a = np.linalg.solve(Amat, -(Wm.T @ Xn + X1h))
        # Eq. (A6): thetaddot = -mu^-1 [Pi^t (M2 W a + X2) - tau]
        gdd = np.linalg.solve(mug, u - Pi.T @ (M2 @ (Wm @ a) + X2v))
        tq = u.copy()

    # kinematics: Eq. (35) a^O = vdot + w~ v, Eq. (36) alpha^1 = wdot; position and attitude
    v = y[lx.VEL : lx.VEL + 3].copy()
    dpos = C @ v
    wxv = _cross(w, v)
    for k in range(3):
        dy[lx.POS + k] = dpos[k]
        dy[lx.VEL + k] = a[k] - wxv[k]
        dy[lx.OMG + k] = a[3 + k]
    quat_rate(y[lx.QUAT : lx.QUAT + 4], w, dy[lx.QUAT : lx.QUAT + 4])
    dy[lx.GYAW] = d1d
    dy[lx.GPITCH] = d2d
    dy[lx.GYAWD] = gdd[0]
    dy[lx.GPITCHD] = gdd[1]
    # Eq. (48): qddot = -E1^-1 (A1 a + Z1)
    qdd = -(np.ascontiguousarray(Y) @ a + z)
    for i in range(mu):
        dy[lx.NQ0 + i] = y[lx.NQ0 + mu + i]
        dy[lx.NQ0 + mu + i] = qdd[i]
    tau[0] = tq[0]
    tau[1] = tq[1]
