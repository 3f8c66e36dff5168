"""Bending moments along the 3-D body by force summation, in both bending planes.

The 3-D counterpart of :mod:`.section_loads`.  Body 1 of the general formulation is a set of
particles k (the lumped masses of :mod:`.fe_beam`, or the Gauss points of the closed-form
family: :meth:`.modal3d.ModalSource.particles`) at r_k = p_k + Phi_k q in frame 1, with
masses m_k(t) and section roll inertias J_k about x1.  At a station x, with c(x) = (x, 0, 0)
+ Phi(x) q the deformed station point, the moment vector of everything forward of x is

    M(x) = sum_k [(r_k - c) x m_k (g - a_k)] - sum_k J_k (alpha_x e_1 + w x w_x e_1)
           + sum over the point loads forward of x of [(r_P - c) x F_P + C_P]

with a_k the particle acceleration of Eq. (10) in 3-D (a_O + alpha x r + w x (w x r) + 2 w x
Phi qdot + Phi qddot) and the external loads placed exactly where :func:`.kernel3d.rhs3d`
applies them: gravity on every particle (``distributed``) or the weight at (x_cm, 0, 0)
(``midpoint``); the aerodynamic lateral force at the deformed centre of pressure and the
axial force on the axis at (x_cp, 0, 0) (``normal_force``), or both at (L/2, 0, 0) with the
printed moment as a couple there (``printed``); the thrust at the deformed burning centroid
(``centroid``; ``gimbal``: on the nozzle, not on the beam); the jet-damping couple at O.
So M(0) is the moment the nozzle's hinge puts on the body: its components along the two
gimbal axes are the gimbal torques (y1: tau_1, z2: tau_2), the third is the hinge's
constraint torque (tests/test_station_loads3d.py).

The bending moments are M_pitch = M . e_z1 (the sign of EI w_y'', the planar M) and M_yaw =
-M . e_y1 (the sign of EI w_z''), their resultant sqrt(M_pitch^2 + M_yaw^2).

Two implementations: :func:`bending_moments3d` (NumPy, per station a direct sum over the
particles forward of it: the offline reference) and the JIT pair :func:`load_tables3d` /
:func:`station_moments3d` that the ``FlexRocket3D-v1`` step kernel calls at every RK4
substep: the particle loads are summed once from the nose to the root, so each station costs
a cross product (M(x) = T(x) - c(x) x F(x) with F, T the running sums of the forces and of
their moments about O).  The particle tables are sampled at the times of the env's modal
table and interpolated like it (exact for frozen shapes, where the masses are linear in the
burned mass).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numpy.typing import NDArray

from . import layout as ix
from . import layout3d as lx
from ._jit import njit
from .kinematics3d import gimbal_dcm_into, quat_to_dcm_into
from .loads import mass_flow, thrust
from .loads3d import aero3d, air_data3d, air_data3d_at, cp_state

__all__ = [
    "LoadTables3D",
    "load_tables3d",
    "station_moments3d",
    "bending_moments3d",
    "resultant",
    "max_load3d",
    "sensor_grid3d",
]

FloatArray = NDArray[np.float64]

#: the station-load tables of a 3-D core (``nt`` rows over the burn, ``np`` particles, ``ns``
#: stations, lateral components (y, z) of the mode vectors, C-ordered [k, c, i]):
#: ``LX`` (np,) particle stations (ascending); ``LM``, ``LR`` (nt, np) particle masses and
#: section roll inertias; ``LPHI`` (nt, np 2 mu) particle mode vectors; ``SX`` (ns,) the load
#: stations; ``SPH`` (nt, ns 2 mu) the mode vectors at them; ``ALLOW`` (ns,) the allowable
#: moments (N m); ``GX`` (ng,) the sensor grid and ``GW``, ``GT`` (nt, ng 2 mu) the mode
#: vectors and their slopes at its nodes (the dispersed IMU station: Hermite interpolation,
#: exact for the FE shapes).  ns = 0: no station loads (v0).
LoadTables3D = namedtuple(  # noqa: PYI024
    "LoadTables3D", ("LX", "LM", "LR", "LPHI", "SX", "SPH", "ALLOW", "GX", "GW", "GT")
)


def _lateral(a: FloatArray) -> FloatArray:
    """(..., 3, mu) mode vectors -> (..., 2, mu) lateral (y, z) components."""
    return np.ascontiguousarray(a[..., 1:, :])


def load_tables3d(src, times: FloatArray, x_m: FloatArray, allow: FloatArray) -> LoadTables3D:
    """Sample the particles of ``src`` (:class:`.modal3d.ModalSource`) and the mode vectors at
    the stations ``x_m`` (m from O) at ``times`` (s: the modal table's rows).

    The particles must lie on the undeformed axis with lateral mode vectors (both families
    do); they are sorted by station.
    """
    times = np.asarray(times, dtype=float)
    x = np.asarray(x_m, dtype=float)
    nt, ns = times.size, x.size
    pos, m, phi, roll = load_particles(src, float(times[0]), x)
    order = np.argsort(pos[:, 0], kind="stable")
    if np.any(pos[:, 1:] != 0.0) or np.any(phi[:, 0, :] != 0.0):
        raise ValueError("particles: the load tables need particles on the axis, lateral modes")
    n, mu = pos.shape[0], phi.shape[2]
    LM, LR = np.empty((nt, n)), np.empty((nt, n))
    LPHI = np.empty((nt, n * 2 * mu))
    SPH = np.empty((nt, ns * 2 * mu))
    gx = _grid(src)
    GW, GT = np.empty((nt, gx.size * 2 * mu)), np.empty((nt, gx.size * 2 * mu))
    for j, t in enumerate(times):
        pos_j, m_j, phi_j, roll_j = load_particles(src, float(t), x)
        LM[j], LR[j] = m_j[order], roll_j[order]
        LPHI[j] = _lateral(phi_j[order]).ravel()
        SPH[j] = np.stack([_lateral(src.station(float(t), float(s))) for s in x]).ravel()
        GW[j], GT[j] = sensor_grid3d(src, float(t), gx)
    out = LoadTables3D(
        np.ascontiguousarray(pos[order, 0]), LM, LR, LPHI, x.copy(), SPH,
        np.ascontiguousarray(allow, dtype=float), gx, GW, GT,
    )  # fmt: skip
    for a in out:
        a.setflags(write=False)
    return out


def load_particles(
    src, t: float, x_m: FloatArray, n_gauss: int = 6
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The particles of the force summation at time t: the FE body's lumped masses (the
    model's own mass distribution), or for the closed-form family (a continuous uniform
    beam) ``n_gauss`` Gauss-Legendre points in every interval between the stations ``x_m``
    and the nose, so that the sum forward of each station is a quadrature of its integral
    (its modal integrals then match the closed forms to round-off)."""
    if src.body is not None:
        return src.particles(t)
    v = src.vehicle
    L = v.beam.length_m
    edges = np.unique(np.concatenate([[0.0], np.asarray(x_m, dtype=float), [L]]))
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    a, b = edges[:-1, None], edges[1:, None]
    xs = (a + 0.5 * (b - a) * (xg[None, :] + 1.0)).ravel()
    ws = (0.5 * (b - a) * wg[None, :]).ravel()
    bases = src.bases_at(t)
    m1 = src.data(t).m1
    m = m1 * ws / L
    phi = np.zeros((xs.size, 3, 2 * bases[0].n))
    n = bases[0].n
    for pl in (0, 1):
        phi[:, 1 + pl, pl * n : (pl + 1) * n] = bases[pl].phi(xs)
    pos = np.zeros((xs.size, 3))
    pos[:, 0] = xs
    return pos, m, phi, m * v.beam.roll_radius_of_gyration_m**2


def _grid(src) -> FloatArray:
    """The sensor grid: the FE mesh nodes (Hermite shapes: exact), else 24 equal elements."""
    body = src.body
    if body is not None:
        return np.asarray(body.mesh.x, dtype=float).copy()
    return np.linspace(0.0, src.vehicle.beam.length_m, 25)


def sensor_grid3d(src, t: float, gx: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Lateral mode vectors and slopes at the grid nodes ``gx`` at time t, flat (ng 2 mu)."""
    w = np.stack([_lateral(src.station(t, float(s))) for s in gx])
    th = np.stack([_lateral(src.station(t, float(s), 1)) for s in gx])
    return w.ravel(), th.ravel()


def empty_load_tables3d(nt: int) -> LoadTables3D:
    """No station loads (v0): empty tables of the right types."""
    z1, z2 = np.zeros(0), np.zeros((nt, 0))
    for a in (z1, z2):
        a.setflags(write=False)  # the v1 tables' array types: one compiled kernel for both
    return LoadTables3D(z1, z2, z2, z2, z1, z2, z1, z1, z2, z2)


@njit
def _lerp(tab: np.ndarray, j: int, f: float, k: int) -> float:
    return tab[j, k] + f * (tab[j + 1, k] - tab[j, k])


@njit
def station_moments3d(
    t: float,
    y: np.ndarray,
    dy: np.ndarray,
    p: np.ndarray,
    TAB: np.ndarray,
    j: int,
    f: float,
    wind: np.ndarray,
    lt: LoadTables3D,
    out: np.ndarray,
) -> None:
    """Moment vectors (N m, frame 1) at the stations of ``lt`` into ``out`` (ns, 3).

    ``dy``: the state derivative at (t, y) (:func:`.kernel3d.rhs3d` with the step's input);
    ``TAB`` the packed modal table and (j, f) the table coordinate of t
    (:func:`.modal_table3d.table_coordinate`), which also interpolates the particle tables.
    Loads and sign: the module docstring.
    """
    mu = int(p[lx.MU3])
    o = lx.modal_offsets(mu)
    q0, qd0 = lx.NQ0, lx.NQ0 + mu
    n, ns = lt.LX.shape[0], lt.SX.shape[0]
    m2 = 2 * mu
    Cm = np.empty((3, 3))
    C12 = np.empty((3, 3))
    quat_to_dcm_into(y[lx.QUAT : lx.QUAT + 4], Cm)
    gimbal_dcm_into(y[lx.GYAW], y[lx.GPITCH], C12)
    g = p[ix.G]
    gv0, gv1, gv2 = -g * Cm[1, 0], -g * Cm[1, 1], -g * Cm[1, 2]
    og = 1.0 if p[ix.O_GRAV] != 0.0 else 0.0
    w0, w1, w2 = y[lx.OMG], y[lx.OMG + 1], y[lx.OMG + 2]
    al0, al1, al2 = dy[lx.OMG], dy[lx.OMG + 1], dy[lx.OMG + 2]
    v0, v1, v2 = y[lx.VEL], y[lx.VEL + 1], y[lx.VEL + 2]
    # Eq. (35): a_O = vdot + w x v
    aO0 = dy[lx.VEL] + (w1 * v2 - w2 * v1)
    aO1 = dy[lx.VEL + 1] + (w2 * v0 - w0 * v2)
    aO2 = dy[lx.VEL + 2] + (w0 * v1 - w1 * v0)
    # running sums from the nose: force F and moment about O, T
    F0 = F1 = F2 = 0.0
    T0 = T1 = T2 = 0.0
    k = n - 1
    for s in range(ns - 1, -1, -1):
        xs = lt.SX[s]
        while k >= 0 and (lt.LX[k] > xs or xs == 0.0):
            mk = _lerp(lt.LM, j, f, k)
            Jk = _lerp(lt.LR, j, f, k)
            b = k * m2
            d1 = d2 = e1 = e2 = h1 = h2 = 0.0
            for i in range(mu):
                py = _lerp(lt.LPHI, j, f, b + i)
                pz = _lerp(lt.LPHI, j, f, b + mu + i)
                qi, qdi, qddi = y[q0 + i], y[qd0 + i], dy[qd0 + i]
                d1 += py * qi
                d2 += pz * qi
                e1 += py * qdi
                e2 += pz * qdi
                h1 += py * qddi
                h2 += pz * qddi
            r0, r1, r2 = lt.LX[k], d1, d2
            # Eq. (10): a = a_O + alpha x r + w x (w x r) + 2 w x d_dot + d_ddot
            c0 = w1 * r2 - w2 * r1
            c1 = w2 * r0 - w0 * r2
            c2 = w0 * r1 - w1 * r0
            a0 = aO0 + (al1 * r2 - al2 * r1) + (w1 * c2 - w2 * c1) + 2.0 * (w1 * e2 - w2 * e1)
            a1 = aO1 + (al2 * r0 - al0 * r2) + (w2 * c0 - w0 * c2) + 2.0 * (-w0 * e2) + h1
            a2 = aO2 + (al0 * r1 - al1 * r0) + (w0 * c1 - w1 * c0) + 2.0 * (w0 * e1) + h2
            f0 = mk * (og * gv0 - a0)
            f1 = mk * (og * gv1 - a1)
            f2 = mk * (og * gv2 - a2)
            F0 += f0
            F1 += f1
            F2 += f2
            # r x f, and the section's roll inertia: -(J alpha_x e1 + w x (J w_x e1))
            T0 += r1 * f2 - r2 * f1 - Jk * al0
            T1 += r2 * f0 - r0 * f2 - Jk * w0 * w2
            T2 += r0 * f1 - r1 * f0 + Jk * w0 * w1
            k -= 1
        bs = s * m2
        ds1 = ds2 = 0.0
        for i in range(mu):
            ds1 += _lerp(lt.SPH, j, f, bs + i) * y[q0 + i]
            ds2 += _lerp(lt.SPH, j, f, bs + mu + i) * y[q0 + i]
        # M = T - c x F about the deformed station point c = (x, ds1, ds2)
        out[s, 0] = T0 - (ds1 * F2 - ds2 * F1)
        out[s, 1] = T1 - (ds2 * F0 - xs * F2)
        out[s, 2] = T2 - (xs * F1 - ds1 * F0)
    _point_loads(t, y, p, TAB, j, f, o, Cm, C12, gv0, gv1, gv2, wind, lt, out)


@njit
def _add_point(
    out: np.ndarray,
    lt: LoadTables3D,
    j: int,
    f: float,
    y: np.ndarray,
    mu: int,
    xb: float,
    px: float,
    py: float,
    pz: float,
    F0: float,
    F1: float,
    F2: float,
    C0: float,
    C1: float,
    C2: float,
) -> None:
    """A load F at (px, py, pz) with a couple C, on the section at station ``xb``: into every
    station behind it (a load at the station itself counts only at the root, as in
    :mod:`.section_loads`)."""
    q0 = lx.NQ0
    for s in range(lt.SX.shape[0]):
        xs = lt.SX[s]
        if not (xb > xs or (xb == 0.0 and xs == 0.0)):
            continue
        bs = s * 2 * mu
        ds1 = ds2 = 0.0
        for i in range(mu):
            ds1 += _lerp(lt.SPH, j, f, bs + i) * y[q0 + i]
            ds2 += _lerp(lt.SPH, j, f, bs + mu + i) * y[q0 + i]
        r0, r1, r2 = px - xs, py - ds1, pz - ds2
        out[s, 0] += r1 * F2 - r2 * F1 + C0
        out[s, 1] += r2 * F0 - r0 * F2 + C1
        out[s, 2] += r0 * F1 - r1 * F0 + C2


@njit
def _point_loads(t, y, p, TAB, j, f, o, Cm, C12, gv0, gv1, gv2, wind, lt, out) -> None:  # noqa: ANN001
    """The point loads of :func:`.kernel3d.rhs3d` on body 1 (module docstring)."""
    mu = int(p[lx.MU3])
    q0 = lx.NQ0
    L = p[ix.L]
    m1 = _lerp(TAB, j, f, o.m1)
    if p[ix.O_GRAV] == 0.0:  # 'midpoint': the weight at the undeformed mass-centre station
        xcm = _lerp(TAB, j, f, o.xcm)
        _add_point(out, lt, j, f, y, mu, xcm, xcm, 0.0, 0.0,
                   m1 * gv0, m1 * gv1, m1 * gv2, 0.0, 0.0, 0.0)  # fmt: skip
    if p[lx.ALPHA_CP3] == 0.0:
        qbar, alpha_t, n2, n3 = air_data3d(Cm, y[lx.VEL : lx.VEL + 3], y[lx.POS + 1], p, wind)
    else:  # the kernel's air data at the deformed cp (kernel3d._body_into, loads3d.cp_state)
        qd0 = q0 + mu
        r0, r1, r2 = p[ix.XCP], 0.0, 0.0
        e0 = e1 = e2 = sy = sz = 0.0
        for i in range(mu):
            qi, qdi = y[q0 + i], y[qd0 + i]
            a0 = _lerp(TAB, j, f, o.phicp + i)
            a1 = _lerp(TAB, j, f, o.phicp + mu + i)
            a2 = _lerp(TAB, j, f, o.phicp + 2 * mu + i)
            r0 += a0 * qi
            r1 += a1 * qi
            r2 += a2 * qi
            e0 += a0 * qdi
            e1 += a1 * qdi
            e2 += a2 * qdi
            sy += _lerp(TAB, j, f, o.slopecp + mu + i) * qi
            sz += _lerp(TAB, j, f, o.slopecp + 2 * mu + i) * qi
        qbar, alpha_t, n2, n3 = air_data3d_at(
            Cm, y[lx.VEL : lx.VEL + 3], y[lx.OMG : lx.OMG + 3], y[lx.POS + 1], p, wind,
            r0, r1, r2, e0, e1, e2, sy, sz,
        )  # fmt: skip
    fx, fn, mp = aero3d(qbar, alpha_t, n2, n3, p)
    fl1, fl2 = fn * n2, fn * n3
    if p[ix.O_AERO] == 0.0:
        # 'printed': the force at L/2 with the couple that makes its moment about O the
        # printed moment mp e_m, e_m = (0, -n3, n2) (Eq. 64)
        h = 0.5 * L
        _add_point(out, lt, j, f, y, mu, h, h, 0.0, 0.0, fx, fl1, fl2,
                   0.0, -mp * n3 + h * fl2, mp * n2 - h * fl1)  # fmt: skip
    else:
        xcp = p[ix.XCP]
        r1 = r2 = 0.0
        r0 = xcp
        for i in range(mu):
            qi = y[q0 + i]
            r0 += _lerp(TAB, j, f, o.phicp + i) * qi
            r1 += _lerp(TAB, j, f, o.phicp + mu + i) * qi
            r2 += _lerp(TAB, j, f, o.phicp + 2 * mu + i) * qi
        # the lateral force at the deformed centre of pressure, the axial force on the axis
        # (no moment about O, as in the kernel)
        _add_point(out, lt, j, f, y, mu, xcp, r0, r1, r2, 0.0, fl1, fl2, 0.0, 0.0, 0.0)
        _add_point(out, lt, j, f, y, mu, xcp, xcp, 0.0, 0.0, fx, 0.0, 0.0, 0.0, 0.0, 0.0)
    if p[ix.O_THRUST] == 0.0:
        # Eqs. (22), (28), (62): thrust along x2 at the deformed burning centroid
        T = thrust(t, p)
        rc0 = _lerp(TAB, j, f, o.rc0)
        r0, r1, r2 = rc0, _lerp(TAB, j, f, o.rc0 + 1), _lerp(TAB, j, f, o.rc0 + 2)
        for i in range(mu):
            qi = y[q0 + i]
            r0 += _lerp(TAB, j, f, o.phic + i) * qi
            r1 += _lerp(TAB, j, f, o.phic + mu + i) * qi
            r2 += _lerp(TAB, j, f, o.phic + 2 * mu + i) * qi
        ft0, ft1, ft2 = T * C12[0, 0], T * C12[1, 0], T * C12[2, 0]
        _add_point(out, lt, j, f, y, mu, rc0, r0, r1, r2, ft0, ft1, ft2, 0.0, 0.0, 0.0)
    if p[ix.JETD] != 0.0 and lt.SX.shape[0] and lt.SX[0] == 0.0:
        w1, w2 = y[lx.OMG + 1], y[lx.OMG + 2]
        xcg = (_lerp(TAB, j, f, o.s0) - p[ix.M2] * p[ix.R2]) / (m1 + p[ix.M2])
        le = xcg + p[ix.EXIT]
        c = mass_flow(t, p) * le * le
        out[0, 1] -= c * w1
        out[0, 2] -= c * w2


@njit
def resultant(Ms: np.ndarray) -> float:
    """sqrt(M_pitch^2 + M_yaw^2) of one moment vector (M_pitch = M_z, M_yaw = -M_y)."""
    return math.sqrt(Ms[1] * Ms[1] + Ms[2] * Ms[2])


@njit
def max_load3d(M: np.ndarray, lt: LoadTables3D, best: np.ndarray) -> None:
    """Fold the moment vectors ``M`` (ns, 3) into ``best`` = (max resultant (N m), its
    station (m), max resultant / allowable): the running maxima over the substeps."""
    for s in range(M.shape[0]):
        a = resultant(M[s])
        if a > best[0]:
            best[0] = a
            best[1] = lt.SX[s]
        r = a / lt.ALLOW[s]
        if r > best[2]:
            best[2] = r


# -- the offline reference ------------------------------------------------------------------
def bending_moments3d(
    t: float,
    y: FloatArray,
    dy: FloatArray,
    p: FloatArray,
    md: FloatArray,
    wind: FloatArray,
    particles: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    x_m: FloatArray,
    station_phi: FloatArray,
) -> FloatArray:
    """Moment vectors (N m, frame 1) at the stations ``x_m`` by a direct sum over the particles
    forward of each station (NumPy, one station at a time).

    Parameters
    ----------
    t, y, dy : time (s), state and its derivative (:func:`.kernel3d.rhs3d` with ``md``).
    p, md : packed parameters and the modal-data vector the derivative was computed with.
    wind : (3,) inertial wind (m/s).
    particles : (positions (n, 3), masses (n,), mode vectors (n, 3, mu), roll inertias (n,))
        of body 1 at time t (:meth:`.modal3d.ModalSource.particles`).
    x_m : (ns,) stations (m from O).
    station_phi : (ns, 3, mu) mode vectors at the stations.

    Returns
    -------
    (ns, 3) moment vectors; M_pitch = [:, 2], M_yaw = -[:, 1].
    """
    y, dy = np.asarray(y, dtype=float), np.asarray(dy, dtype=float)
    pos, m, phi, roll = (np.asarray(a, dtype=float) for a in particles)
    mu = int(p[lx.MU3])
    o = lx.modal_offsets(mu)
    q = y[lx.NQ0 : lx.NQ0 + mu]
    qd = y[lx.NQ0 + mu : lx.NQ0 + 2 * mu]
    qdd = dy[lx.NQ0 + mu : lx.NQ0 + 2 * mu]
    C = np.empty((3, 3))
    C12 = np.empty((3, 3))
    quat_to_dcm_into(y[lx.QUAT : lx.QUAT + 4], C)
    gimbal_dcm_into(y[lx.GYAW], y[lx.GPITCH], C12)
    gvec = C.T @ np.array([0.0, -p[ix.G], 0.0])
    w = y[lx.OMG : lx.OMG + 3]
    al = dy[lx.OMG : lx.OMG + 3]
    aO = dy[lx.VEL : lx.VEL + 3] + np.cross(w, y[lx.VEL : lx.VEL + 3])
    r = pos + phi @ q  # (n, 3)
    vrel, arel = phi @ qd, phi @ qdd
    a = aO + np.cross(al, r) + np.cross(w, np.cross(w, r)) + 2.0 * np.cross(w, vrel) + arel
    grav = gvec if p[ix.O_GRAV] != 0.0 else np.zeros(3)
    fk = m[:, None] * (grav - a)
    ck = -roll[:, None] * (al[0] * np.array([1.0, 0, 0]) + np.cross(w, [w[0], 0.0, 0.0]))
    # point loads: (position, force, couple), where rhs3d applies them
    points: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    m1 = md[o.m1]
    zero = np.zeros(3)
    if p[ix.O_GRAV] == 0.0:
        points.append((np.array([md[o.xcm], 0.0, 0.0]), m1 * gvec, zero))
    if p[lx.ALPHA_CP3] == 0.0:
        qbar, alpha_t, n2, n3 = air_data3d(C, y[lx.VEL : lx.VEL + 3], y[lx.POS + 1], p, wind)
    else:  # option alpha_point: the kernel's air data at the deformed cp
        cp = cp_state(md, o.phicp, o.slopecp, y, p)
        qbar, alpha_t, n2, n3 = air_data3d_at(
            C, y[lx.VEL : lx.VEL + 3], y[lx.OMG : lx.OMG + 3], y[lx.POS + 1], p, wind, *cp
        )
    fx, fn, mp = aero3d(qbar, alpha_t, n2, n3, p)
    flat_ = np.array([0.0, fn * n2, fn * n3])
    L = p[ix.L]
    if p[ix.O_AERO] == 0.0:
        at = np.array([0.5 * L, 0.0, 0.0])
        force = flat_ + [fx, 0.0, 0.0]
        points.append((at, force, mp * np.array([0.0, -n3, n2]) - np.cross(at, force)))
    else:
        phicp = md[o.phicp : o.phicp + 3 * mu].reshape(3, mu)
        points.append((np.array([p[ix.XCP], 0.0, 0.0]) + phicp @ q, flat_, zero, p[ix.XCP]))
        points.append((np.array([p[ix.XCP], 0.0, 0.0]), np.array([fx, 0.0, 0.0]), zero))
    if p[ix.O_THRUST] == 0.0:
        phic = md[o.phic : o.phic + 3 * mu].reshape(3, mu)
        rc = md[o.rc0 : o.rc0 + 3] + phic @ q
        points.append((rc, thrust(t, p) * C12[:, 0], zero, md[o.rc0]))
    if p[ix.JETD] != 0.0:
        xcg = (md[o.s0] - p[ix.M2] * p[ix.R2]) / (m1 + p[ix.M2])
        c = mass_flow(t, p) * (xcg + p[ix.EXIT]) ** 2
        points.append((zero, zero, np.array([0.0, -c * w[1], -c * w[2]])))
    x = np.asarray(x_m, dtype=float)
    out = np.empty((x.size, 3))
    for s, xs in enumerate(x):
        cs = np.array([xs, 0.0, 0.0]) + np.asarray(station_phi[s]) @ q
        fwd = (pos[:, 0] > xs) | (xs == 0.0)
        M = np.cross(r[fwd] - cs, fk[fwd]).sum(axis=0) + ck[fwd].sum(axis=0)
        for pt in points:
            # a point's station: its undeformed x (the last entry if given, else its x)
            px = pt[3] if len(pt) > 3 else pt[0][0]
            if px > xs or (px == 0.0 and xs == 0.0):
                M = M + np.cross(pt[0] - cs, pt[1]) + pt[2]
        out[s] = M
    return out
