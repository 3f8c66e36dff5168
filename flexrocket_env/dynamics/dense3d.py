"""Dense reference formulation of the 3-D rocket: Kane's equations from particle kinematics.

An *independent* check of the order-n kernel (:func:`.kernel3d.rhs3d`).  It uses no modal
integral: the full mass matrix and forcing of Kane's equations for variable-mass particles
(Eqs. 3-6) are summed directly over the particles of :meth:`.modal3d.ModalSource.particles`
(the FE lumped masses, or Gauss particles with the closed-form shapes):

* particle k at ``r_k = p_k + Phi_k q`` (Eq. 7), velocity ``v^O + w x r_k + Phi_k qdot``
  (Eq. 8), partial velocities (Eq. 9) and velocity remainder
  ``w x v^O + w x (w x r_k) + 2 w x Phi_k qdot`` (Eq. 10 with Eq. 35);
* each section's roll inertia ``diag(j_k, 0, 0)`` rides with frame 1 (torsion ignored);
* the nozzle: mass centre ``r_c = C12 (-r2, 0, 0)``, relative angular velocity written
  directly from the gimbal axes, ``w_rel = d1dot y1 + d2dot Ry(d1) z`` (not from R of
  Eq. 38), inertia about its mass centre ``diag(J2x, J2 - m2 r2^2, J2 - m2 r2^2)``.

Generalized speeds ``z = (v^O (3), w^1 (3), qdot (mu), d1dot, d2dot)``; ``M zdot = F - R``.
Elastic, damping and geometric-stiffness forces and the load stations come from the
:class:`.modal3d.ModalData` (they are not inertia terms).  Also: energy, linear and angular
momentum for the conservation tests.  Slow numpy; for tests only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import layout3d as lx
from .kinematics3d import gimbal_dcm, quat_to_dcm
from .modal3d import ModalData, ModalSource
from .params import ModelOptions
from .params3d import Vehicle3D

__all__ = [
    "dense_rhs3d",
    "mass_matrix3d",
    "kinetic_energy3d",
    "strain_energy3d",
    "linear_momentum3d",
    "angular_momentum3d",
]

FloatArray = NDArray[np.float64]
_E = np.eye(3)


def _ry(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class _Kin:
    """Partial velocities (n_s, ...) and remainders of all particles and the nozzle."""

    z: FloatArray
    m: FloatArray
    r: FloatArray  # (n, 3)
    V: FloatArray  # (n_s, n, 3)
    at: FloatArray  # (n, 3)
    jsum: float
    rc: FloatArray
    Vc: FloatArray  # (n_s, 3)
    Oc: FloatArray  # (n_s, 3)
    atc: FloatArray
    Ic: FloatArray  # (3, 3) frame 1
    alc_t: FloatArray  # angular-acceleration remainder of the nozzle
    Om2: FloatArray
    C: FloatArray
    C12: FloatArray
    mu: int


def _kin(t: float, y: FloatArray, veh: Vehicle3D, src: ModalSource) -> _Kin:
    pos, m, phi, jr = src.particles(t)
    mu = phi.shape[2]
    ns = 8 + mu
    q = y[lx.NQ0 : lx.NQ0 + mu]
    qd = y[lx.NQ0 + mu : lx.NQ0 + 2 * mu]
    v, w = y[lx.VEL : lx.VEL + 3], y[lx.OMG : lx.OMG + 3]
    d1, d2, d1d, d2d = y[lx.GYAW], y[lx.GPITCH], y[lx.GYAWD], y[lx.GPITCHD]
    z = np.concatenate((v, w, qd, [d1d, d2d]))
    r = pos + phi @ q  # Eq. (7)
    rdot = phi @ qd
    V = np.zeros((ns, r.shape[0], 3))
    for a in range(3):
        V[a, :, a] = 1.0
        V[3 + a] = np.cross(_E[a], r)
    V[6 : 6 + mu] = np.transpose(phi, (2, 0, 1))
    at = np.cross(w, v) + np.cross(w, np.cross(w, r)) + 2.0 * np.cross(w, rdot)
    # nozzle
    nz = veh.nozzle
    C12 = gimbal_dcm(d1, d2)
    rc = C12 @ np.array([-nz.cg_aft_of_gimbal_m, 0.0, 0.0])
    ez2 = _ry(d1) @ _E[2]
    H = np.column_stack((_E[1], ez2))  # relative angular velocity = H (d1dot, d2dot)
    Hdot_gd = np.cross(d1d * _E[1], ez2) * d2d  # (dH/dt) gdot
    wrel = H @ np.array([d1d, d2d])
    Om2 = w + wrel
    Vc = np.zeros((ns, 3))
    Oc = np.zeros((ns, 3))
    for a in range(3):
        Vc[a, a] = 1.0
        Vc[3 + a] = np.cross(_E[a], rc)
        Oc[3 + a] = _E[a]
    for b in range(2):
        Vc[6 + mu + b] = np.cross(H[:, b], rc)
        Oc[6 + mu + b] = H[:, b]
    atc = (
        np.cross(w, v)
        + np.cross(Hdot_gd, rc)
        + np.cross(Om2, np.cross(wrel, rc))
        + np.cross(w, np.cross(Om2, rc))
    )
    jc = nz.inertia_about_gimbal_kgm2 - nz.mass_kg * nz.cg_aft_of_gimbal_m**2
    Ic = C12 @ np.diag([nz.roll_inertia_kgm2, jc, jc]) @ C12.T
    alc_t = Hdot_gd + np.cross(w, wrel)
    C = quat_to_dcm(y[lx.QUAT : lx.QUAT + 4])
    return _Kin(z, m, r, V, at, float(jr.sum()), rc, Vc, Oc, atc, Ic, alc_t, Om2, C, C12, mu)


def _mass(k: _Kin, m2: float) -> FloatArray:
    M = np.einsum("rkc,skc,k->rs", k.V, k.V, k.m)
    M[3, 3] += k.jsum  # section roll inertias about x1
    M += m2 * k.Vc @ k.Vc.T + k.Oc @ k.Ic @ k.Oc.T
    return 0.5 * (M + M.T)


def _point(ns: int, mu: int, r: FloatArray, phi_pt: FloatArray | None) -> FloatArray:
    """Partial velocities (n_s, 3) of a body-1 point at r; phi_pt None: no modal work."""
    V = np.zeros((ns, 3))
    for a in range(3):
        V[a, a] = 1.0
        V[3 + a] = np.cross(_E[a], r)
    if phi_pt is not None:
        V[6 : 6 + mu] = phi_pt.T
    return V


def _forcing(
    t: float,
    y: FloatArray,
    veh: Vehicle3D,
    opt: ModelOptions,
    md: ModalData,
    k: _Kin,
    wind: FloatArray,
) -> tuple[FloatArray, float]:
    mu, ns = k.mu, 8 + k.mu
    q, qd = y[lx.NQ0 : lx.NQ0 + mu], y[lx.NQ0 + mu : lx.NQ0 + 2 * mu]
    w = y[lx.OMG : lx.OMG + 3]
    nz, pr, ae = veh.nozzle, veh.propulsion, veh.aero
    m2 = nz.mass_kg
    burning = t < pr.burn_time_s
    T = pr.mass_flow_kgps * pr.isp_s * veh.g0_mps2 if (opt.thrust and burning) else 0.0
    g = veh.gravity_mps2 if opt.gravity != "off" else 0.0
    gv = k.C.T @ np.array([0.0, -g, 0.0])
    m1 = float(k.m.sum())
    # inertia remainders (Eq. 5)
    F = -np.einsum("rkc,kc,k->r", k.V, k.at, k.m) - m2 * k.Vc @ k.atc
    Jw = np.array([k.jsum * w[0], 0.0, 0.0])
    F[3:6] -= np.cross(w, Jw)
    F -= k.Oc @ (k.Ic @ k.alc_t + np.cross(k.Om2, k.Ic @ k.Om2))
    # gravity
    if opt.gravity == "distributed":
        F += np.einsum("rkc,c,k->r", k.V, gv, k.m)
    elif opt.gravity == "midpoint":
        F += _point(ns, mu, np.array([md.x_cm, 0.0, 0.0]), md.phi_cm) @ (m1 * gv)
    F += m2 * k.Vc @ gv
    # thrust (Eq. 6), along x2
    ft = T * k.C12[:, 0]
    if opt.thrust_path == "centroid":
        F += _point(ns, mu, md.rc0 + md.phi_c @ q, None) @ ft
    else:
        F += _point(ns, mu, np.zeros(3), None) @ ft
    # aerodynamics: total angle of attack in the plane of incidence
    fx = 0.0
    if opt.aero != "off":
        ua = y[lx.VEL : lx.VEL + 3] - k.C.T @ wind
        vp = math.hypot(ua[1], ua[2])
        alpha = math.atan2(vp, ua[0]) if ua @ ua > 0 else 0.0
        n = np.array([0.0, ua[1], ua[2]]) / vp if vp > 0 else np.zeros(3)
        at = veh.atmosphere
        rho = at.rho0_kgpm3 * math.exp(-at.decay_per_m * y[lx.POS + 1])
        qs = 0.5 * rho * (ua @ ua) * ae.reference_area_m2
        a = alpha * (180.0 / math.pi if ae.alpha_unit == "deg" else 1.0)
        ax = a * n[1] if ae.axial_alpha == "signed_pitch" else a
        fx = qs * (ae.cx0 + ae.cx_alpha * ax)
        flat = qs * ae.cy_alpha * a * n
        if opt.aero == "printed":
            F += _point(ns, mu, np.zeros(3), md.phi_mid) @ (flat + fx * _E[0])
            mp = qs * (
                ae.moment_length_m * ae.cm_alpha * a
                + ae.printed_moment_alpha * veh.beam.length_m * a
            )
            F[3:6] += mp * np.cross(_E[0], n)
        else:
            xcp = min(max(ae.center_of_pressure_m, 0.0), veh.beam.length_m)
            F += _point(ns, mu, np.array([xcp, 0, 0]) + md.phi_cp @ q, md.phi_cp) @ flat
            F += _point(ns, mu, np.zeros(3), None) @ (fx * _E[0])
    if opt.jet_damping and burning:
        xcg = (md.s0[0] - m2 * nz.cg_aft_of_gimbal_m) / (m1 + m2)
        le = xcg + nz.exit_aft_of_gimbal_m
        F[4:6] -= pr.mass_flow_kgps * le * le * w[1:3]
    # elastic forces, damping and geometric stiffness (Eqs. 16-18, 31; erratum 2)
    F[6 : 6 + mu] += -md.K @ q - md.C @ qd + (T * md.kg_thrust + fx * md.kg_drag) @ q
    return F, T


def mass_matrix3d(t: float, y: FloatArray, vehicle: Vehicle3D, source: ModalSource) -> FloatArray:
    """Mass matrix of Kane's equations (n_s = 8 + mu), speeds (v, w, qdot, gimbal rates)."""
    k = _kin(t, np.asarray(y, float), vehicle, source)
    return _mass(k, vehicle.nozzle.mass_kg)


def dense_rhs3d(
    t: float,
    y: FloatArray,
    vehicle: Vehicle3D,
    options: ModelOptions,
    source: ModalSource,
    mode: int,
    u: FloatArray,
    wind: FloatArray = (0.0, 0.0, 0.0),
) -> tuple[FloatArray, FloatArray]:
    """State derivative and gimbal torques from a dense solve (same contract as ``rhs3d``).

    Returns
    -------
    dy : (17 + 2 mu,) state derivative.
    tau : (2,) gimbal torques (by the body on the nozzle, N m).
    """
    y = np.asarray(y, dtype=float)
    u = np.asarray(u, dtype=float)
    k = _kin(t, y, vehicle, source)
    md = source.data(t)
    M = _mass(k, vehicle.nozzle.mass_kg)
    F, _ = _forcing(t, y, vehicle, options, md, k, np.asarray(wind, float))
    mu = k.mu
    g = slice(6 + mu, 8 + mu)
    if mode == lx.MODE_TORQUE:
        F[g] += u
        zd = np.linalg.solve(M, F)
        tau = u.copy()
    else:
        r = slice(0, 6 + mu)
        zr = np.linalg.solve(M[r, r], F[r] - M[r, g] @ u)
        zd = np.concatenate((zr, u))
        tau = M[g] @ zd - F[g]
    v, w = y[lx.VEL : lx.VEL + 3], y[lx.OMG : lx.OMG + 3]
    dy = np.empty_like(y)
    dy[lx.POS : lx.POS + 3] = k.C @ v
    qt = y[lx.QUAT : lx.QUAT + 4]
    Om = np.array(
        [
            [0, -w[0], -w[1], -w[2]],
            [w[0], 0, w[2], -w[1]],
            [w[1], -w[2], 0, w[0]],
            [w[2], w[1], -w[0], 0],
        ]
    )
    dy[lx.QUAT : lx.QUAT + 4] = 0.5 * Om @ qt
    dy[lx.VEL : lx.VEL + 3] = zd[0:3]
    dy[lx.OMG : lx.OMG + 3] = zd[3:6]
    dy[lx.GYAW], dy[lx.GPITCH] = y[lx.GYAWD], y[lx.GPITCHD]
    dy[lx.GYAWD], dy[lx.GPITCHD] = zd[6 + mu], zd[7 + mu]
    dy[lx.NQ0 : lx.NQ0 + mu] = y[lx.NQ0 + mu : lx.NQ0 + 2 * mu]
    dy[lx.NQ0 + mu :] = zd[6 : 6 + mu]
    return dy, tau


# -- invariants (inertial components) -----------------------------------------------------
def _velocities(k: _Kin) -> tuple[FloatArray, FloatArray, FloatArray]:
    vk = np.einsum("rkc,r->kc", k.V, k.z)
    vc = k.Vc.T @ k.z
    return vk, vc, k.Oc.T @ k.z


def kinetic_energy3d(t: float, y: FloatArray, vehicle: Vehicle3D, source: ModalSource) -> float:
    """Kinetic energy of the particles, section roll inertias and nozzle (J)."""
    k = _kin(t, np.asarray(y, float), vehicle, source)
    vk, vc, Om = _velocities(k)
    w = k.z[3:6]
    m2 = vehicle.nozzle.mass_kg
    return float(
        0.5 * k.m @ np.sum(vk * vk, axis=1)
        + 0.5 * k.jsum * w[0] ** 2
        + 0.5 * m2 * vc @ vc
        + 0.5 * Om @ k.Ic @ Om
    )


def strain_energy3d(t: float, y: FloatArray, source: ModalSource) -> float:
    """Modal strain energy 1/2 q^t K q (J)."""
    md = source.data(t)
    q = np.asarray(y, float)[lx.NQ0 : lx.NQ0 + md.mu]
    return float(0.5 * q @ md.K @ q)


def linear_momentum3d(
    t: float, y: FloatArray, vehicle: Vehicle3D, source: ModalSource
) -> FloatArray:
    """Linear momentum of body and nozzle, inertial components (kg m/s)."""
    k = _kin(t, np.asarray(y, float), vehicle, source)
    vk, vc, _ = _velocities(k)
    return k.C @ (k.m @ vk + vehicle.nozzle.mass_kg * vc)


def angular_momentum3d(
    t: float, y: FloatArray, vehicle: Vehicle3D, source: ModalSource
) -> FloatArray:
    """Angular momentum about the inertial origin, inertial components (kg m^2/s)."""
    y = np.asarray(y, float)
    k = _kin(t, y, vehicle, source)
    vk, vc, Om = _velocities(k)
    ro = y[lx.POS : lx.POS + 3]
    Rk = ro + k.r @ k.C.T
    Vk = vk @ k.C.T
    h = np.sum(k.m[:, None] * np.cross(Rk, Vk), axis=0)
    h += k.C @ np.array([k.jsum * k.z[3], 0.0, 0.0])
    m2 = vehicle.nozzle.mass_kg
    h += m2 * np.cross(ro + k.C @ k.rc, k.C @ vc) + k.C @ (k.Ic @ Om)
    return h
