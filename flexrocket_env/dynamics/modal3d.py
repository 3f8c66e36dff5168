"""Modal integrals of the 3-D body (Eqs. 23-34) and time-varying modes.

The body is a set of particles ``k`` (the lumped masses of :mod:`.fe_beam`) at undeformed
positions ``p_k`` with masses ``m_k(t)`` and mode vectors ``phi_i^k`` (frame 1).  The modal
integrals are sums over the particles at the *current* mass distribution:

====  ==========================================================  =========
B     b = sum m phi                                                Eq. (23)
G     g = sum m p~ phi                                             Eq. (24)
S0    sum m p   (s = S0 + b q)                                     Eq. (25)
N     N_i = sum m [(p . phi_i) U - p phi_i^t]                      Eq. (26)
I0    I1^0 = sum m (p.p U - p p^t) + roll inertia of the sections  Eq. (27)
E     E1 = sum m phi_i . phi_j                                     Eq. (30)
P     P_ij = sum m [(phi_i . phi_j) U - phi_i phi_j^t]              Eqs. (27), (33)
D     d_ij = sum m phi_i~ phi_j                                    Eq. (34)
====  ==========================================================  =========

``P`` carries the second-order terms that the printed Eq. (27) drops and Eq. (33) keeps:
``I1(q) = I0 + sum (N_i + N_i^t) q_i + sum_ij P_ij q_i q_j`` is the exact inertia of the
deformed particles, and ``D_r = N_r + sum_i q_i P_ir`` of Eq. (33).  Keeping them makes the
equations exactly Kane's equations of the particle kinematics (Eqs. 8-10), which conserve
energy and momentum and reduce to the planar kernel (its ``J1 = m1 L^2/3 + m1 |q|^2``).

Time-varying modes (the paper's two ways, after Eq. 18), all *quasi-static*: at each time the
current shapes are used in Eq. (7) and the modal coordinates q, qdot are carried over
unchanged; the term ``(d phi / dt) q`` of the elastic velocity is neglected (the paper's
assumption; it vanishes for uniform loss, where the shapes do not change):

* ``resolve`` -- the eigenproblem is re-solved (scipy ``eigh``) at the current masses;
* ``interpolate`` -- shapes (and slopes) are interpolated linearly in the burn fraction from
  a table of frozen configurations, then the integrals are summed at the current masses and
  the modal stiffness is the Rayleigh-Ritz ``Phi^t K Phi`` of the interpolated shapes;
* ``frozen`` -- the lift-off shapes throughout, integrals at the current masses (exact for
  uniform loss: the paper's beam).

The basis and its time variation are separate choices that compose (:class:`ModalSource`):
a *basis family* gives both planes' :class:`.basis.ModeBasis` at any burn fraction --
:class:`FEFamily` (the lumped-mass beam, :class:`.basis.FEBasis`) or :class:`CantileverFamily`
(the closed forms of Eqs. 54-58 for the uniform beam, :class:`.basis.CantileverBasis`, so that
the 3-D model can be run with the planar kernel's exact modal data) -- and a
:class:`.basis.TimeVariation` picks which bases are in use at time t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from . import fe_beam as fb
from .axial_load import drag_geometric_stiffness
from .basis import TIME_VARIATIONS, FEBasis, ModeBasis, TimeVariation, cantilever_basis
from .layout import modal_stiffness
from .layout3d import modal_offsets
from .params import ModelOptions
from .params3d import Vehicle3D

__all__ = [
    "ModalData",
    "modal_integrals",
    "pack_modal",
    "FEBody",
    "fe_body",
    "ModalSource",
    "CantileverFamily",
    "FEFamily",
    "modal_source",
    "cantilever_modal_data",
    "drag_axial_load_fe",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ModalData:
    """Modal data of body 1 at one time (frame-1 components, SI).

    Shapes: ``mu`` modes, pitch-plane first.  See the module table for B..D; further:
    K, C (mu, mu) modal stiffness and damping; kg_thrust, kg_drag (mu, mu) geometric stiffness
    per unit thrust and per unit axial aerodynamic force f_x (subtracted: Z1 gains
    -(T kg_thrust + f_x kg_drag) q); f_x acts at the nose in the FE beam's axial load (v0), at
    the centre of pressure with the option ``axial_load_drag`` (:func:`drag_axial_load_fe`; the
    closed-form source has no drag part without it); rc0 (3,), phi_c (3, mu) the
    thrust centroid (Eq. 28/62); x_cm and phi_cm the undeformed mass-centre station;
    phi_mid, phi_cp, phi_tip (3, mu) at L/2, the centre of pressure and the nose;
    slope_cp (3, mu) the slopes d phi / dx at the centre of pressure (option ``alpha_point``);
    root_moment (mu,) EI phi''(0) (N m per m of q) in each mode's own plane; plane (mu,) 0/1.
    """

    m1: float
    s0: FloatArray
    I0: FloatArray
    B: FloatArray
    G: FloatArray
    N: FloatArray
    E: FloatArray
    P: FloatArray
    D: FloatArray
    K: FloatArray
    C: FloatArray
    kg_thrust: FloatArray
    kg_drag: FloatArray
    rc0: FloatArray
    phi_c: FloatArray
    x_cm: float
    phi_cm: FloatArray
    phi_mid: FloatArray
    phi_cp: FloatArray
    phi_tip: FloatArray
    root_moment: FloatArray
    plane: NDArray[np.int64]
    slope_cp: FloatArray

    @property
    def mu(self) -> int:
        """Number of modes."""
        return int(self.B.shape[1])


def modal_integrals(
    p: FloatArray, m: FloatArray, phi: FloatArray, roll_inertia: FloatArray | None = None
) -> dict[str, FloatArray]:
    """Eqs. (23)-(27), (30), (33)-(34) by summation over particles.

    Parameters
    ----------
    p : (n, 3) undeformed positions from O (m).
    m : (n,) current masses (kg).
    phi : (n, 3, mu) mode vectors at the particles.
    roll_inertia : (n,) inertia of each section about its own x1 axis (kg m^2), or None.

    Returns
    -------
    dict with m1, s0 (3,), I0 (3, 3), B (3, mu), G (3, mu), N (mu, 3, 3), E (mu, mu),
    P (mu, mu, 3, 3), D (mu, mu, 3).
    """
    U = np.eye(3)
    m1 = float(m.sum())
    s0 = m @ p
    I0 = np.einsum("k,kc,kc->", m, p, p) * U - np.einsum("k,ka,kc->ac", m, p, p)
    if roll_inertia is not None:
        I0[0, 0] += float(np.sum(roll_inertia))
    B = np.einsum("k,kai->ai", m, phi)  # Eq. (23)
    G = np.einsum("k,kai->ai", m, np.cross(p[:, :, None], phi, axis=1))  # Eq. (24)
    pphi = np.einsum("k,kc,kci->i", m, p, phi)
    N = pphi[:, None, None] * U - np.einsum("k,ka,kci->iac", m, p, phi)  # Eq. (26)
    E = np.einsum("k,kai,kaj->ij", m, phi, phi)  # Eq. (30)
    P = E[:, :, None, None] * U - np.einsum("k,kai,kcj->ijac", m, phi, phi)
    cr = np.cross(phi[:, :, :, None], phi[:, :, None, :], axis=1)  # (n, 3, mu, mu)
    D = np.einsum("k,kaij->ija", m, cr)  # Eq. (34)
    return {"m1": m1, "s0": s0, "I0": I0, "B": B, "G": G, "N": N, "E": E, "P": P, "D": D}


def pack_modal(d: ModalData) -> FloatArray:
    """Flat modal-data vector for the kernel (layout :func:`.layout3d.modal_offsets`)."""
    parts = (
        [d.m1],
        d.s0,
        d.I0,
        d.B,
        d.G,
        d.N,
        d.E,
        d.P,
        d.D,
        d.K,
        d.C,
        d.kg_thrust,
        d.kg_drag,
        d.rc0,
        d.phi_c,
        [d.x_cm],
        d.phi_cm,
        d.phi_mid,
        d.phi_cp,
        d.slope_cp,
    )
    out = np.concatenate([np.ravel(np.asarray(a, dtype=float)) for a in parts])
    assert out.size == modal_offsets(d.mu)[-1]
    return out


def _damping(K: FloatArray, E: FloatArray, zeta: FloatArray) -> FloatArray:
    """Modal damping 2 zeta_i sqrt(K_ii E_ii) (Eq. 31: 2 m zeta Omega)."""
    return np.diag(2.0 * zeta * np.sqrt(np.maximum(np.diag(K) * np.diag(E), 0.0)))


def _lateral(w: FloatArray, plane: int) -> FloatArray:
    """Embed scalar shapes (..., n_modes) of one plane as 3-vectors (..., 3, n_modes)."""
    out = np.zeros(w.shape[:-1] + (3, w.shape[-1]))
    out[..., 1 + plane, :] = w
    return out


# -- the analytic cantilever (uniform beam, uniform loss) ----------------------------------
def cantilever_modal_data(
    vehicle: Vehicle3D, options: ModelOptions, m1: float | None = None
) -> ModalData:
    """Closed-form modal data of the uniform beam (Eqs. 54-58 via :mod:`.modes`) at mass m1.

    The same per-unit-mass integrals as the planar kernel (:func:`.layout.pack`), embedded in
    3-D: ``n`` modes bending toward y1, then the same ``n`` toward z1.
    """
    b = vehicle.beam
    n, L = vehicle.modes.n_modes, b.length_m
    m10 = vehicle.body_mass_kg
    m1 = m10 if m1 is None else float(m1)
    cm = cantilever_basis(n, L, b.bending_stiffness_Nm2[0])
    mu = 2 * n
    plane = np.repeat([0, 1], n)
    ax = 1 + plane  # axis index of each mode's deflection
    U = np.eye(3)
    B = np.zeros((3, mu))
    G = np.zeros((3, mu))
    N = np.zeros((mu, 3, 3))
    ehat = np.zeros((mu, mu))
    ehat[:n, :n] = ehat[n:, n:] = ehat[:n, n:] = ehat[n:, :n] = cm.e_hat
    for i in range(mu):
        k, a = i % n, ax[i]
        e = np.zeros(3)
        e[a] = 1.0
        B[a, i] = m1 * cm.b_hat[k]  # Eq. (57)
        G[:, i] = m1 * L * cm.g_hat[k] * np.cross([1.0, 0, 0], e)  # Eq. (58): sum m x e1 x phi
        N[i] = -m1 * L * cm.g_hat[k] * np.outer([1.0, 0, 0], e)  # Eq. (26), p . phi = 0
    E = m1 * ehat * (plane[:, None] == plane[None, :])  # Eq. (56) (identity per plane)
    P = np.zeros((mu, mu, 3, 3))
    D = np.zeros((mu, mu, 3))
    for i in range(mu):
        for j in range(mu):
            ei, ej = U[ax[i]], U[ax[j]]
            P[i, j] = m1 * ehat[i, j] * ((ei @ ej) * U - np.outer(ei, ej))
            D[i, j] = m1 * ehat[i, j] * np.cross(ei, ej)
    s0 = np.array([0.5 * m1 * L, 0.0, 0.0])
    I0 = np.diag([m1 * b.roll_radius_of_gyration_m**2, m1 * L * L / 3, m1 * L * L / 3])
    k_plane = modal_stiffness(vehicle.planar_equivalent())  # from EI or stated (erratum 8)
    K = np.diag(np.tile(k_plane, 2))
    zeta = np.tile(vehicle.modes.zeta(), 2) if options.modal_damping else np.zeros(mu)
    gs = options.geometric_stiffness
    kg1 = (
        cm.kg_tip / L
        if gs == "tip_load"
        else cm.kg_axial / L
        if gs == "axial_load"
        else 0 * cm.e_hat
    )
    kg = np.zeros((mu, mu))
    kg[:n, :n] = kg[n:, n:] = kg1

    def at(vals: FloatArray) -> FloatArray:
        out = np.zeros((3, mu))
        out[ax, np.arange(mu)] = np.tile(vals, 2)
        return out

    xcp = min(max(vehicle.aero.center_of_pressure_m, 0.0), L)
    ei = b.bending_stiffness_Nm2[0]
    kgd = np.zeros((mu, mu))
    if options.axial_load_drag:
        # the planar drag block per plane (dynamics/axial_load.py, per unit drag D = -f_x)
        kgd[:n, :n] = kgd[n:, n:] = -drag_geometric_stiffness(cm, xcp)
    return ModalData(
        m1=m1,
        s0=s0,
        I0=I0,
        B=B,
        G=G,
        N=N,
        E=E,
        P=P,
        D=D,
        K=K,
        C=_damping(K, E, zeta),
        kg_thrust=kg,
        kg_drag=kgd,
        rc0=np.array([0.5 * L, 0.0, 0.0]),
        phi_c=at(cm.phi_mid),
        x_cm=0.5 * L,
        phi_cm=at(cm.phi_mid),
        phi_mid=at(cm.phi_mid),
        phi_cp=at(cm.phi(xcp)),
        phi_tip=at(cm.phi_tip),
        root_moment=np.tile(ei * cm.curv_root / L**2, 2),
        plane=plane,
        slope_cp=at(cm.phi(xcp, deriv=1)),
    )


def drag_axial_load_fe(x_nodes: FloatArray, n_thrust: FloatArray, x_a: float) -> FloatArray:
    """Element compressive force per unit axial aerodynamic force f_x acting at ``x_a`` (m):
    the FE beam's axial balance (:func:`.fe_beam.axial_load_per_unit_force`) with f_x at x_a
    instead of at the nose (option ``axial_load_drag``, docs/paper-notes.md "FlexRocket-v1
    fidelity terms" in 3-D).

    The vehicle accelerates by (T + f_x) / m_tot, so the part forward of element e carries
    its share m_fwd / m_tot of T + f_x and, if f_x acts forward of it, reacts f_x itself:
    N_e = (m_fwd / m_tot)(T + f_x) - f_x H_e, with H_e the fraction of the element aft of x_a
    (the element mean of H(x_a - x); 1 for every element with x_a = L, the nose form).
    ``n_thrust`` (n,) = m_fwd / m_tot; returns (n,) the f_x column ``n_thrust - H_e``.
    """
    x = np.asarray(x_nodes, dtype=float)
    h = np.clip((x_a - x[:-1]) / (x[1:] - x[:-1]), 0.0, 1.0)
    return np.asarray(n_thrust, dtype=float) - h


# -- the lumped-mass FE body ----------------------------------------------------------------
@dataclass(frozen=True)
class FEBody:
    """The FE beam of one vehicle: mesh, lumped masses, condensed stiffness per plane.

    Attributes
    ----------
    mesh : :class:`.fe_beam.BeamMesh`.
    dry, prop : (n + 1,) nodal dry mass and lift-off propellant mass (kg).
    positions : (n + 1, 3) node positions (x_k, 0, 0) (m).
    condensed : per plane (Kc, T) of :func:`.fe_beam.condensed_stiffness`.
    n_modes : modes per plane.
    k_roll2 : squared roll radius of gyration (m^2).
    """

    vehicle: Vehicle3D
    mesh: fb.BeamMesh
    dry: FloatArray
    prop: FloatArray
    positions: FloatArray
    condensed: tuple
    n_modes: int
    k_roll2: float

    def burn_fraction(self, t: float, options: ModelOptions) -> float:
        """Fraction of the propellant burned at time t (0 .. 1)."""
        pr = self.vehicle.propulsion
        if not options.mass_loss or pr.propellant_mass_kg == 0.0:
            return 0.0
        return pr.mass_flow_kgps * min(max(t, 0.0), pr.burn_time_s) / pr.propellant_mass_kg

    def masses(self, beta: float) -> FloatArray:
        """Nodal masses with a fraction ``beta`` of the propellant burned (kg)."""
        return self.dry + (1.0 - beta) * self.prop

    def solve(self, masses: FloatArray) -> tuple[fb.PlaneModes, fb.PlaneModes]:
        """Re-solve both planes' clamped modes for ``masses``."""
        return tuple(
            fb.plane_modes(self.mesh, pl, masses, self.n_modes, condensed=self.condensed[pl])
            for pl in (0, 1)
        )


def fe_body(vehicle: Vehicle3D, n_elements: int | None = None) -> FEBody:
    """Build the lumped-mass FE body of ``vehicle`` (``n_elements`` overrides the config)."""
    b = vehicle.beam
    n = b.n_elements if n_elements is None else int(n_elements)
    st = np.asarray(b.stations_m)
    eiy = b.bending_stiffness_yaw_Nm2 or b.bending_stiffness_Nm2
    mesh = fb.uniform_mesh(
        b.length_m,
        n,
        lambda x: np.interp(x, st, b.bending_stiffness_Nm2),
        lambda x: np.interp(x, st, eiy),
    )
    x = mesh.x
    dry = fb.lump_distributed(x, b.dry_per_length)
    for xs, ms in zip(b.point_mass_stations_m, b.point_masses_kg):
        # a point mass between nodes is split to keep its mass and first moment
        e = int(np.clip(np.searchsorted(x, xs, side="right") - 1, 0, n - 1))
        f = (xs - x[e]) / (x[e + 1] - x[e])
        dry[e] += (1 - f) * ms
        dry[e + 1] += f * ms
    tank_len = b.tank_end_m - b.tank_start_m
    mp = vehicle.propulsion.propellant_mass_kg
    prop = fb.lump_distributed(
        x, lambda s: np.full_like(s, mp / tank_len), b.tank_start_m, b.tank_end_m
    )
    pos = np.zeros((n + 1, 3))
    pos[:, 0] = x
    cond = (fb.condensed_stiffness(mesh, 0), fb.condensed_stiffness(mesh, 1))
    for a in (dry, prop, pos):
        a.setflags(write=False)
    return FEBody(
        vehicle, mesh, dry, prop, pos, cond, vehicle.modes.n_modes, b.roll_radius_of_gyration_m**2
    )


def fe_modal_data(
    body: FEBody,
    options: ModelOptions,
    masses: FloatArray,
    modes: tuple[fb.PlaneModes, fb.PlaneModes],
) -> ModalData:
    """Modal data of the FE body for nodal ``masses`` and per-plane ``modes``.

    Integrals by summation (Eqs. 23-34); modal stiffness ``Phi^t K Phi`` per plane; geometric
    stiffness from the axial load of :func:`.fe_beam.axial_load_per_unit_force` (``axial_load``)
    or Eq. (65)'s tip form ``6/(5L) phi(L).phi(L)`` (``tip_load``).
    """
    v, mesh, n = body.vehicle, body.mesh, body.n_modes
    L = mesh.length_m
    mu = 2 * n
    phi = np.concatenate([_lateral(modes[0].w, 0), _lateral(modes[1].w, 1)], axis=2)
    ints = modal_integrals(body.positions, masses, phi, masses * body.k_roll2)
    K = np.zeros((mu, mu))
    for pl in (0, 1):
        s = slice(pl * n, (pl + 1) * n)
        Kc = body.condensed[pl][0]
        K[s, s] = modes[pl].w[1:].T @ Kc @ modes[pl].w[1:]
    K = 0.5 * (K + K.T)

    def station(x: float, deriv: int = 0) -> FloatArray:
        return np.concatenate(
            [_lateral(fb.hermite_at(mesh, modes[pl], x, deriv)[None, :], pl)[0] for pl in (0, 1)],
            axis=1,
        )

    phi_tip = station(L)
    xcp = min(max(v.aero.center_of_pressure_m, 0.0), L)
    kgt, kgd = np.zeros((mu, mu)), np.zeros((mu, mu))
    if options.geometric_stiffness == "tip_load":
        kgt = 6.0 / (5.0 * L) * phi_tip.T @ phi_tip  # Eq. (65), erratum 2
    elif options.geometric_stiffness == "axial_load":
        nt, nd = fb.axial_load_per_unit_force(masses, float(masses.sum()) + v.nozzle.mass_kg)
        if options.axial_load_drag:
            nd = drag_axial_load_fe(mesh.x, nt, xcp)
        for pl in (0, 1):
            s = slice(pl * n, (pl + 1) * n)
            kgt[s, s] = fb.modal_geometric_stiffness(mesh, nt, modes[pl])
            kgd[s, s] = fb.modal_geometric_stiffness(mesh, nd, modes[pl])
    zeta = np.tile(v.modes.zeta(), 2) if options.modal_damping else np.zeros(mu)
    m1 = ints["m1"]
    x_cm = float(ints["s0"][0] / m1)
    prop = body.prop
    x_c = float(prop @ mesh.x / prop.sum()) if prop.sum() > 0 else 0.5 * L
    ei0 = np.array([mesh.ei_pitch[0], mesh.ei_yaw[0]])
    root = np.concatenate([ei0[pl] * fb.hermite_at(mesh, modes[pl], 0.0, deriv=2) for pl in (0, 1)])
    return ModalData(
        m1=m1,
        s0=ints["s0"],
        I0=ints["I0"],
        B=ints["B"],
        G=ints["G"],
        N=ints["N"],
        E=ints["E"],
        P=ints["P"],
        D=ints["D"],
        K=K,
        C=_damping(K, ints["E"], zeta),
        kg_thrust=kgt,
        kg_drag=kgd,
        rc0=np.array([x_c, 0.0, 0.0]),
        phi_c=station(x_c),
        x_cm=x_cm,
        phi_cm=station(x_cm),
        phi_mid=station(0.5 * L),
        phi_cp=station(xcp),
        phi_tip=phi_tip,
        root_moment=root,
        plane=np.repeat([0, 1], n),
        slope_cp=station(xcp, deriv=1),
    )


# -- basis families: the bases of both planes as a function of the burn ---------------------
Bases = tuple[ModeBasis, ModeBasis]


class CantileverFamily:
    """Closed-form cantilever bases of the uniform beam (Eqs. 54-58), the same in both planes.

    The shapes do not depend on the masses (uniform loss), so every time variation gives the
    same bases and no eigen-solve is made; the modal data scale with m1 (mass terms) and
    sqrt(m1) (damping), entry-wise on the packed vector (the fast path of :meth:`flat`).
    """

    body = None
    n_solves = 0

    def __init__(self, vehicle: Vehicle3D, options: ModelOptions) -> None:
        if not vehicle.beam.is_uniform:
            raise ValueError("basis: 'cantilever' needs a uniform beam")
        b = vehicle.beam
        basis = cantilever_basis(vehicle.modes.n_modes, b.length_m, b.bending_stiffness_Nm2[0])
        self.vehicle, self.options, self._bases = vehicle, options, (basis, basis)
        self._d0 = cantilever_modal_data(vehicle, options)
        self._f0 = pack_modal(self._d0)
        o = modal_offsets(self._d0.mu)
        self._fmass = np.zeros(self._f0.size)
        self._fmass[o.m1 : o.k] = 1.0
        self._fdamp = np.zeros(self._f0.size)
        self._fdamp[o.c : o.kgt] = 1.0

    def solve(self, beta: float) -> Bases:
        """The bases at burn fraction ``beta`` (the same at every beta)."""
        return self._bases

    def align(self, table: list[Bases]) -> None:
        """Nothing to align: every entry is the same closed form."""

    def interpolate(self, betas: FloatArray, table: list[Bases], beta: float) -> Bases:
        """Every entry is the same: the interpolation is that entry."""
        return table[0]

    def _ratio(self, t: float) -> float:
        pr = self.vehicle.propulsion
        flow = pr.mass_flow_kgps if self.options.mass_loss else 0.0
        m1 = self.vehicle.body_mass_kg - flow * min(max(t, 0.0), pr.burn_time_s)
        return m1 / self._d0.m1

    def data(self, t: float, bases: Bases) -> ModalData:
        """Modal data at time t: the lift-off data scaled to m1(t)."""
        return _scale_uniform(self._d0, self._ratio(t))

    def flat(self, t: float, bases: Bases) -> FloatArray:
        """Packed modal data at time t: entry-wise scaling of the lift-off vector."""
        r = self._ratio(float(t))
        return self._f0 * (1.0 + (r - 1.0) * self._fmass + (math.sqrt(r) - 1.0) * self._fdamp)

    def particles(
        self, t: float, bases: Bases
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Composite Gauss-Legendre particles (12 panels of 16 points) with the closed-form
        shapes, mass m1(t) w_k / L."""
        L = self.vehicle.beam.length_m
        xg, wg = np.polynomial.legendre.leggauss(16)
        h = L / 12
        x = (h * (np.arange(12)[:, None] + 0.5 * (xg[None, :] + 1.0))).ravel()
        m = self.data(t, bases).m1 * np.tile(0.5 * h * wg, 12) / L
        phi = np.concatenate([_lateral(bases[pl].phi(x), pl) for pl in (0, 1)], axis=2)
        pos = np.zeros((x.size, 3))
        pos[:, 0] = x
        return pos, m, phi, m * self.vehicle.beam.roll_radius_of_gyration_m**2


class FEFamily:
    """Bases of the lumped-mass FE body (:class:`FEBody`), solved at any burn fraction.

    ``n_solves`` counts the eigen-solves (for the cost comparison).
    """

    def __init__(self, body: FEBody, options: ModelOptions) -> None:
        self.body, self.options, self.vehicle = body, options, body.vehicle
        self.n_solves = 0

    def _wrap(self, masses: FloatArray, modes: tuple[fb.PlaneModes, fb.PlaneModes]) -> Bases:
        b = self.body
        return tuple(FEBasis(b.mesh, masses, modes[pl], pl, b.condensed[pl][0]) for pl in (0, 1))  # type: ignore[return-value]

    def solve(self, beta: float) -> Bases:
        """Re-solve both planes' clamped modes with a fraction ``beta`` of the propellant burned."""
        masses = self.body.masses(beta)
        self.n_solves += 1
        return self._wrap(masses, self.body.solve(masses))

    def align(self, table: list[Bases]) -> None:
        """Make each entry's shapes agree in sign with the previous entry (in place)."""
        _align_signs([tuple(b.modes for b in entry) for entry in table])

    def interpolate(self, betas: FloatArray, table: list[Bases], beta: float) -> Bases:
        """Shapes and slopes linearly interpolated in the burn fraction."""
        modes = _interpolate(betas, [tuple(b.modes for b in entry) for entry in table], beta)
        return self._wrap(self.body.masses(beta), modes)

    def _beta(self, t: float) -> float:
        return self.body.burn_fraction(t, self.options)

    def data(self, t: float, bases: Bases) -> ModalData:
        """Modal data at time t by summation over the current masses (Eqs. 23-34)."""
        body = self.body
        modes = tuple(b.modes for b in bases)
        return fe_modal_data(body, self.options, body.masses(self._beta(t)), modes)

    def flat(self, t: float, bases: Bases) -> FloatArray:
        """Packed modal data at time t."""
        return pack_modal(self.data(t, bases))

    def particles(
        self, t: float, bases: Bases
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The lumped masses with the nodal mode vectors."""
        body = self.body
        masses = body.masses(self._beta(t))
        phi = np.concatenate([_lateral(b.modes.w, pl) for pl, b in enumerate(bases)], axis=2)
        return body.positions.copy(), masses, phi, masses * body.k_roll2


BasisFamily = CantileverFamily | FEFamily


# -- time variation -------------------------------------------------------------------------
class ModalSource:
    """Modal data as a function of time: a basis family composed with a time variation.

    :meth:`bases_at` (the two planes' :class:`.basis.ModeBasis`), :meth:`data` (a
    :class:`ModalData`), :meth:`flat` (packed), :meth:`particles` (for :mod:`.dense3d`).
    Built by :func:`modal_source`.  Results are cached per time value; ``n_solves`` counts
    the eigen-solves.
    """

    def __init__(
        self,
        vehicle: Vehicle3D,
        options: ModelOptions,
        family: BasisFamily,
        variation: TimeVariation,
    ) -> None:
        self.vehicle, self.options, self.family, self.variation = (
            vehicle,
            options,
            family,
            variation,
        )
        self._cache: dict[float, tuple[ModalData, FloatArray]] = {}
        self._last: tuple[float, Bases] | None = None  # the bases re-solved or interpolated last
        self._betas = variation.burn_fractions(self._beta(vehicle.propulsion.burn_time_s))
        self._table = [family.solve(float(bt)) for bt in self._betas]
        if variation.kind == "interpolate":
            family.align(self._table)

    @property
    def method(self) -> str:
        """``cantilever`` for the closed-form family, else the time variation (metadata)."""
        return "cantilever" if isinstance(self.family, CantileverFamily) else self.variation.kind

    @property
    def body(self) -> FEBody | None:
        """The FE body (None for the closed-form family)."""
        return self.family.body

    @property
    def n_solves(self) -> int:
        """Eigen-solves made so far."""
        return self.family.n_solves

    def _beta(self, t: float) -> float:
        pr = self.vehicle.propulsion
        if not self.options.mass_loss or pr.propellant_mass_kg == 0.0:
            return 0.0
        return pr.mass_flow_kgps * min(max(t, 0.0), pr.burn_time_s) / pr.propellant_mass_kg

    def bases_at(self, t: float) -> Bases:
        """The bases of both planes in use at time t (s)."""
        kind = self.variation.kind
        if kind == "frozen":
            return self._table[0]
        if self._last is not None and self._last[0] == t:
            return self._last[1]
        beta = self._beta(t)
        if kind == "resolve":
            bases = self.family.solve(beta)
        else:
            bases = self.family.interpolate(self._betas, self._table, beta)
        self._last = (t, bases)
        return bases

    def modes_at(self, t: float) -> tuple[fb.PlaneModes, fb.PlaneModes]:
        """The FE plane modes in use at time t (FE family only)."""
        if self.body is None:
            raise ValueError("modes_at: the cantilever basis has no FE modes")
        return tuple(b.modes for b in self.bases_at(t))  # type: ignore[return-value]

    def station(self, t: float, x_m: float, deriv: int = 0) -> FloatArray:
        """Mode vectors (deriv 0) or their x-derivatives (1, 2) at station ``x_m``: (3, mu)."""
        bases = self.bases_at(t)
        return np.concatenate([_lateral(bases[pl].phi(x_m, deriv), pl) for pl in (0, 1)], axis=1)

    def particles(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Particles of body 1 at time t: positions (n, 3), masses (n,), mode vectors
        (n, 3, mu) and section roll inertias (n,), for the dense reference (:mod:`.dense3d`)."""
        return self.family.particles(t, self.bases_at(t))

    def data(self, t: float) -> ModalData:
        """Modal data at time t (s)."""
        return self._get(t)[0]

    def flat(self, t: float) -> FloatArray:
        """Packed modal-data vector at time t (s) (cached: do not modify)."""
        return self._get(t)[1]

    def _get(self, t: float) -> tuple[ModalData, FloatArray]:
        key = float(t)
        hit = self._cache.get(key)
        if hit is None:
            bases = self.bases_at(key)
            d = self.family.data(key, bases)
            f = self.family.flat(key, bases)
            if len(self._cache) > 64:
                self._cache.clear()
            hit = self._cache[key] = (d, f)
        return hit


def _scale_uniform(d: ModalData, r: float) -> ModalData:
    """Uniform mass loss: every mass integral scales with m1, C with sqrt(m1) (K fixed)."""
    mass_terms = ("s0", "I0", "B", "G", "N", "E", "P", "D")
    kw = {k: getattr(d, k) * r for k in mass_terms}
    return replace(d, m1=d.m1 * r, C=d.C * math.sqrt(r), **kw)


def _align_signs(table: list) -> None:
    """Make each table entry's shapes agree in sign with the previous entry (in place)."""
    for a, b in zip(table[:-1], table[1:]):
        for pl in (0, 1):
            s = np.sign(np.einsum("ki,ki->i", a[pl].w, b[pl].w))
            s[s == 0] = 1.0
            b[pl].w[...] *= s
            b[pl].theta[...] *= s


def _interpolate(betas: FloatArray, table: list, beta: float) -> tuple:
    """Shapes and slopes linearly interpolated in the burn fraction (frequencies follow from
    the Rayleigh-Ritz stiffness of the interpolated shapes)."""
    j = int(np.clip(np.searchsorted(betas, beta, side="right") - 1, 0, len(betas) - 2))
    f = (beta - betas[j]) / (betas[j + 1] - betas[j])
    out = []
    for pl in (0, 1):
        a, b = table[j][pl], table[j + 1][pl]
        out.append(
            fb.PlaneModes(
                (1 - f) * a.omega2 + f * b.omega2,
                (1 - f) * a.w + f * b.w,
                (1 - f) * a.theta + f * b.theta,
            )
        )
    return tuple(out)


BASES = ("fe", "cantilever")


def modal_source(
    vehicle: Vehicle3D,
    options: ModelOptions,
    *,
    basis: str | None = None,
    time_variation: str | None = None,
    method: str | None = None,
    n_elements: int | None = None,
    table_size: int | None = None,
) -> ModalSource:
    """Modal data over time for ``vehicle`` under ``options``.

    ``basis`` (``fe`` or ``cantilever``) and ``time_variation`` (``frozen``, ``resolve``,
    ``interpolate``) default to the vehicle's ``modes.source`` and ``modes.time_variation``.
    ``method`` is the one-word form of both: ``cantilever`` (the closed-form basis), or a time
    variation of the FE basis.  ``n_elements`` and ``table_size`` override the config.
    """
    m = vehicle.modes
    if method is not None:
        if method not in ("cantilever",) + TIME_VARIATIONS:
            raise ValueError(
                f"method: must be cantilever, frozen, resolve or interpolate, got {method!r}"
            )
        if basis is not None or time_variation is not None:
            raise ValueError("method: give either method or basis/time_variation, not both")
        basis, time_variation = (
            ("cantilever", "frozen") if method == "cantilever" else ("fe", method)
        )
    basis = basis or m.source
    if basis not in BASES:
        raise ValueError(f"basis: must be one of {list(BASES)}, got {basis!r}")
    variation = TimeVariation(time_variation or m.time_variation, table_size or m.table_size)
    if basis == "cantilever":
        family: BasisFamily = CantileverFamily(vehicle, options)
    else:
        family = FEFamily(fe_body(vehicle, n_elements), options)
    return ModalSource(vehicle, options, family, variation)
