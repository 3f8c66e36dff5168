"""Order-n equations of the planar flexible rocket, batched and differentiable in torch.

The torch twin of :func:`flexrocket_env.dynamics.kernel.rhs`: the same algorithms, equation
by equation and in the same order of operations, written as tensor operations over a batch
of N rockets (rows), so that autograd differentiates them with respect to the state, the
inputs, the time and every packed parameter, on the CPU or a GPU, in float64.

* ``MODE_ACCEL`` -- prescribed nozzle motion (Eqs. 35-53, 59-68): the input is theta2_ddot;
  the kernel returns the gimbal torque that realises it.
* ``MODE_TORQUE`` -- torque-driven nozzle (Appendix, Eqs. A1-A6, with the sign of A4
  corrected, erratum 3): the input is the gimbal torque; theta2_ddot follows from Eq. (A6).

``tau`` is the torque applied *by the body on the nozzle* about +z; Eq. (72) returns
``-tau`` (erratum 4).  Body 1 is the beam (frame 1 at the gimbal point O), body 2 the rigid
nozzle hinged at O.  The model switches packed in the parameter vector (thrust path,
gravity and aero forms, jet damping, geometric stiffness, modal damping, and FlexRocket-v1's
air data at the deformed centre of pressure and drag in the axial load) are chosen per row
with ``torch.where``, and so is the angle-stop lock of the torque mode: no Python branch on
a tensor value, no host synchronisation.
"""

from __future__ import annotations

import torch
from torch import Tensor

from ..dynamics.layout import MODE_ACCEL, MODE_TORQUE
from ._batch import STATE, P, S, as_batch, assemble, dot, matvec, param_block, state_block
from .loads import aero_air_data, aero_force, body_mass, mass_flow, thrust

__all__ = ["rhs", "MODE_ACCEL", "MODE_TORQUE"]


def _solve_sym3(
    a00: Tensor,
    a01: Tensor,
    a02: Tensor,
    a11: Tensor,
    a12: Tensor,
    a22: Tensor,
    b0: Tensor,
    b1: Tensor,
    b2: Tensor,
) -> tuple[Tensor, Tensor, Tensor]:
    """Solve the symmetric positive-definite 3x3 systems A x = b of a batch by LDL^T."""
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


def _base_solve(
    torque_driven: bool,
    v: Tensor,
    M1: tuple[Tensor, ...],
    X1: tuple[Tensor, Tensor, Tensor],
    m2: Tensor,
    c2y: Tensor,
    J2: Tensor,
    C: Tensor,
    S_: Tensor,
    X2p: tuple[Tensor, Tensor, Tensor],
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Base accelerations (a_O1, a_O2, alpha1) and hinge term Pi^t (M2 W a + X2p).

    ``torque_driven``: the nozzle is free under the torque ``v`` (Eqs. A3-A5); otherwise its
    relative acceleration is prescribed, theta2_ddot = ``v`` (Eqs. 46, 53).  ``M1`` is the
    condensed inertia (M00, M01, M02, M11, M12, M22), ``X1`` the condensed X1_hat.
    """
    M00, M01, M02, M11, M12, M22 = M1
    X10, X11, X12 = X1
    X2p0, X2p1, X2p2 = X2p
    if torque_driven:
        # Eq. (A3): M = [U - M2 Pi mu^-1 Pi^t] M2 with Pi = e3, mu = J2 (Eqs. A1-A2)
        Myy = m2 - c2y * c2y / J2
        Myz = Mzz = torch.zeros_like(m2)
        # Eq. (A4), sign corrected (erratum 3): X = [U - M2 Pi mu^-1 Pi^t] X2 + M2 Pi mu^-1 tau
        f = (v - X2p2) / J2
    else:
        # Eq. (46): X2 = M2 {0; alpha_t} + X2p with alpha_t = theta2_ddot
        Myy, Myz, Mzz = m2, c2y, J2
        f = v
    Xn0, Xn1, Xn2 = X2p0, X2p1 + c2y * f, X2p2 + J2 * f
    # Eq. (53)/(A5): [W^t Mn W + M1_hat] a + (W^t Xn + X1_hat) = 0, W of Eq. (68);
    # Mn = [[m2, 0, 0], [0, Myy, Myz], [0, Myz, Mzz]] in frame 2
    aO1, aO2, al = _solve_sym3(
        M00 + m2 * C * C + Myy * S_ * S_,
        M01 + (m2 - Myy) * C * S_,
        M02 - S_ * Myz,
        M11 + m2 * S_ * S_ + Myy * C * C,
        M12 + C * Myz,
        M22 + Mzz,
        -(C * Xn0 - S_ * Xn1 + X10),
        -(S_ * Xn0 + C * Xn1 + X11),
        -(Xn2 + X12),
    )
    # nozzle rotation equation: Pi^t (M2 W a + X2p), with (W a)_y2 = -S a_O1 + C a_O2
    hinge = c2y * (-S_ * aO1 + C * aO2) + J2 * al + X2p2
    return aO1, aO2, al, hinge


def rhs(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    mode: int,
    u: Tensor | float,
    wind: Tensor | float = 0.0,
) -> tuple[Tensor, Tensor]:
    """State derivative and gimbal torque of a batch of N rockets.

    Parameters
    ----------
    t : time (s), a number or (N,).
    y : states, (N, 8 + 2 mu), layout :data:`flexrocket_env.records.STATE`.
    p : packed parameters, (PARAMS.size(mu),) shared by the batch or (N, PARAMS.size(mu)),
        layout :data:`flexrocket_env.records.PARAMS`.
    mode : ``MODE_ACCEL`` (u = theta2_ddot, rad/s^2) or ``MODE_TORQUE`` (u = tau, N m), for
        the whole batch.
    u : the input of the mode, a number or (N,).
    wind : horizontal wind speed (m/s, +X downrange), a number or (N,).

    Returns
    -------
    dy : (N, 8 + 2 mu) state derivative.
    tau : (N,) gimbal torque (N m).
    """
    if mode not in (MODE_ACCEL, MODE_TORQUE):
        raise ValueError(
            f"mode: must be MODE_ACCEL ({MODE_ACCEL}) or MODE_TORQUE ({MODE_TORQUE}), got {mode}"
        )
    y, p, mu, sc = as_batch(y, p, t=t, u=u, wind=wind)
    t, u, wind = sc["t"], sc["u"], sc["wind"]
    Lb = p[:, P.length_m]
    m1 = body_mass(t, p)
    T = thrust(t, p)
    g = p[:, P.gravity_mps2]
    m2, r2, J2 = p[:, P.nozzle_mass_kg], p[:, P.nozzle_cg_m], p[:, P.nozzle_inertia_kgm2]
    th1, u1, u2, w = y[:, S.theta1_rad], y[:, S.u1_mps], y[:, S.u2_mps], y[:, S.theta1_rate_radps]
    th2, th2d = y[:, S.theta2_rad], y[:, S.theta2_rate_radps]
    c1, sn1 = torch.cos(th1), torch.sin(th1)
    C, S_ = torch.cos(th2), torch.sin(th2)
    # modal blocks (N, mu) of the parameters and the state (records.PARAMS, records.STATE)
    k = param_block(p, "stiffness_Npm", mu)
    zeta = param_block(p, "zeta", mu)
    bh, gh = param_block(p, "b_hat", mu), param_block(p, "g_hat", mu)
    phimid, phicp = param_block(p, "phi_mid", mu), param_block(p, "phi_cp", mu)
    kg = param_block(p, "kg", mu).reshape(y.shape[0], mu, mu)  # row-major K_g[i, j]
    kgd = param_block(p, "kg_drag", mu).reshape(y.shape[0], mu, mu)  # per unit drag (v1)
    q, qd = state_block(y, "q", mu), state_block(y, "q_rate", mu)
    flag = {n: p[:, getattr(P, n)] != 0.0 for n in ("thrust_at_gimbal", "distributed_gravity")}
    m1c = m1[:, None]

    # Modal integrals of the uniform beam at the current mass: b_i = m1 b_hat_i (Eq. 57),
    # g_i = m1 L g_hat_i (Eq. 58); s2 = sum b_i q_i (Eq. 63)
    b = m1c * bh
    gi = m1c * Lb[:, None] * gh
    s2 = dot(b, q)
    bqd = dot(b, qd)  # sum b_i qdot_i
    qqd = dot(q, qd)  # sum q_i qdot_i
    qsq = dot(q, q)  # sum q_i^2
    wmid = dot(phimid, q)  # w(L/2) = sum phi_i(L/2) q_i
    s1 = 0.5 * m1 * Lb  # Eq. (63)
    # J1 about O: m1 L^2/3 plus the deformation term int d^2 dm = m1 |q|^2 (Eq. 27)
    J1 = m1 * Lb * Lb / 3.0 + m1 * qsq

    # External loads on body 1 in frame-1 axes (Eq. 64); the air data at O, or (flag
    # alpha_at_cp, option alpha_point, v1) at the deformed centre of pressure, per row
    qbar, alpha = aero_air_data(y, p, wind)
    fax, fay, maz = aero_force(qbar, alpha, p)
    gx, gy = -g * sn1, -g * c1
    fx = fax + m1 * gx
    fy = fay + m1 * gy
    tz = torch.where(
        flag["distributed_gravity"],
        maz + s1 * gy - s2 * gx,  # distributed: s x (m g) with s = (s1, s2)
        maz - m1 * g * 0.5 * Lb * c1,  # weight at (L/2, 0), Eq. (64)
    )
    # Eq. (62): thrust mdot Ve (cos th2, sin th2) at r_c = (L/2, w(L/2)) on body 1
    centroid = ~flag["thrust_at_gimbal"]
    fx = torch.where(centroid, fx + T * C, fx)
    fy = torch.where(centroid, fy + T * S_, fy)
    tz = torch.where(centroid, tz + (0.5 * Lb * T * S_ - wmid * T * C), tz)
    # jet damping -|mdot| l_e^2 w, l_e from the system mass centre to the nozzle exit
    xcg = (s1 - m2 * r2) / (m1 + m2)
    le = xcg + p[:, P.exit_m]
    tz = torch.where(p[:, P.jet_damping] != 0.0, tz - mass_flow(t, p) * le * le * w, tz)

    # Eq. (22)/(62): X1 = velocity terms minus external loads (with the exact
    # d(J1)/dt w = 2 w m1 q.qdot term that the printed Eq. 62 drops)
    X10 = -w * w * s1 - 2.0 * w * bqd - fx
    X11 = -w * w * s2 - fy
    X12 = 2.0 * w * m1 * qqd - tz
    # Eq. (61): M1 = [[m1, 0, -s2], [0, m1, s1], [-s2, s1, J1]]
    M00, M01, M02, M11, M12, M22 = m1, torch.zeros_like(m1), -s2, m1, s1, J1

    # Eq. (65) with errata 1-2: Z1_i = (k_i - m1 w^2) q_i + 2 zeta_i sqrt(k_i m1) qdot_i
    #   - T sum_j Kg_ij q_j - (modal external force)
    wc = w[:, None]
    Z1 = (k - m1c * wc * wc) * q + 2.0 * zeta * torch.sqrt(k * m1c) * qd
    Z1 = Z1 - T[:, None] * matvec(kg, q)
    # option axial_load_drag (flag drag_axial_load, v1): the axial load adds the drag
    #   D = -f_x at x_cp, - D sum_j Kg_D,ij q_j (dynamics/axial_load.py)
    drag = torch.where(p[:, P.drag_axial_load] != 0.0, -fax, torch.zeros_like(fax))
    Z1 = Z1 - drag[:, None] * matvec(kgd, q)
    Z1 = torch.where(
        flag["distributed_gravity"][:, None],
        Z1 - gy[:, None] * b,  # distributed: int phi_i g_y dm
        Z1 - m1c * gy[:, None] * phimid,  # weight at L/2 (Eq. 65)
    )
    Z1 = torch.where(
        (p[:, P.normal_force_aero] != 0.0)[:, None],
        Z1 - fay[:, None] * phicp,  # at the centre of pressure
        Z1 - fay[:, None] * phimid,  # lateral aero force at L/2 (Eq. 65)
    )
    # Eqs. (50)-(51): M1_hat = M1 - A1^T E1^-1 A1, X1_hat = X1 - A1^T E1^-1 Z1, with A1 rows
    #   (0, b_i, g_i) (Eq. 59) and E1 = m1 I (Eq. 60); one mode after the other, in the
    #   numba kernel's order of operations
    for i in range(mu):
        bi, gii, zi = b[:, i], gi[:, i], Z1[:, i]
        M11 = M11 - bi * bi / m1
        M12 = M12 - bi * gii / m1
        M22 = M22 - gii * gii / m1
        X11 = X11 - bi * zi / m1
        X12 = X12 - gii * zi / m1
    M1 = (M00, M01, M02, M11, M12, M22)
    X1 = (X10, X11, X12)

    # Nozzle, Eqs. (66)-(67) in frame 2; X2p is X2 without the alpha_t term
    w2 = w + th2d
    sa, ca = torch.sin(th1 + th2), torch.cos(th1 + th2)
    Fn = torch.where(flag["thrust_at_gimbal"], T, torch.zeros_like(T))  # along x2 through O
    X2p = (m2 * w2 * w2 * r2 + m2 * g * sa - Fn, m2 * g * ca, -m2 * g * r2 * ca)
    c2y = -m2 * r2  # M2 Pi = third column of M2 = (0, -m2 r2, J2)
    nozzle = (m2, c2y, J2, C, S_, X2p)
    if mode == MODE_TORQUE:
        aO1, aO2, al, hinge = _base_solve(True, u, M1, X1, *nozzle)
        th2dd = (u - hinge) / J2  # Eq. (A6)
        lim = p[:, P.theta2_limit_rad]
        # on an angle stop the nozzle locks to the body only while the free motion would
        # push it further out; a torque that pulls it back frees it at once
        locked = ((th2 >= lim) & (th2d >= 0.0) & (th2dd > 0.0)) | (
            (th2 <= -lim) & (th2d <= 0.0) & (th2dd < 0.0)
        )
        zero = torch.zeros_like(u)
        lO1, lO2, lal, _ = _base_solve(False, zero, M1, X1, *nozzle)
        aO1 = torch.where(locked, lO1, aO1)
        aO2 = torch.where(locked, lO2, aO2)
        al = torch.where(locked, lal, al)
        th2dd = torch.where(locked, zero, th2dd)
        th2rate = torch.where(locked, zero, th2d)
        tau = u  # the actuator torque; on the stop, the stop reacts the rest
    else:
        th2dd = u
        aO1, aO2, al, hinge = _base_solve(False, u, M1, X1, *nozzle)
        th2rate = th2d
        tau = hinge + J2 * th2dd  # Eq. (72) = -tau (erratum 4)

    # Kinematics (Eqs. 35-36, 71) and modal back-substitution (Eq. 48):
    # qddot = -E1^-1 (A1 a + Z1)
    qdd = -(b * aO2[:, None] + gi * al[:, None] + Z1) / m1c
    col = {
        S.x_m: u1 * c1 - u2 * sn1,
        S.y_m: u1 * sn1 + u2 * c1,
        S.theta1_rad: w,
        S.u1_mps: aO1 + w * u2,
        S.u2_mps: aO2 - w * u1,
        S.theta1_rate_radps: al,
        S.theta2_rad: th2rate,
        S.theta2_rate_radps: th2dd,
    }
    pieces = {i: v[:, None] for i, v in col.items()}
    pieces[STATE.index("q", mu)] = qd
    pieces[STATE.index("q_rate", mu)] = qdd
    return assemble(y.shape[1], pieces), tau
