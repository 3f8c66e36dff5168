"""Lumped-mass Euler-Bernoulli finite-element beam, clamped at the gimbal point O.

The rocket body is a straight beam along x1 from O (x = 0) to the nose (x = L), cut into
``n`` two-node cubic (Hermite) elements with piecewise-constant bending stiffness EI.  Each
node carries a lumped mass (dry structure plus propellant); the nodal rotations carry no
mass, so they are condensed out exactly (Guyan reduction is exact for massless DOFs):

    K* = K_ww - K_wt K_tt^-1 K_tw,   theta = T w,   T = -K_tt^-1 K_tw.

Lateral bending in one plane is a scalar problem (displacement w, slope theta); the two
lateral planes of the 3-D model (x1-y1 "pitch", x1-z1 "yaw") are uncoupled for a straight beam
without torsion, so each plane is solved on its own (which also avoids the arbitrary mixing
of degenerate pairs that one coupled eigensolve would return for an axisymmetric beam).
Torsion and axial deformation are not modelled: the axial stiffness is taken as infinite
and the cross sections do not twist (docs/3d-formulation.md).

Modes are the clamped-at-O eigenvectors of ``K* v = w^2 M v`` (``scipy.linalg.eigh``),
normalised like the paper's Eq. (56): ``sum_k m_k phi_k^2 = m1`` (the total body mass,
including the node at O), with the sign fixed so the root curvature ``phi''(0)`` is positive
(the sign of the closed-form cantilever modes of Eq. 54).

Geometric stiffness (Eq. 16) is assembled from the consistent element matrices
``N/(30 l) [[36, 3l, -36, 3l], [3l, 4l^2, -3l, -l^2], ...]`` (``N`` compressive, positive
softens) and projected on the modes including their recovered slopes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import cho_factor, cho_solve, eigh

__all__ = [
    "element_stiffness",
    "element_geometric_stiffness",
    "BeamMesh",
    "uniform_mesh",
    "lump_distributed",
    "condensed_stiffness",
    "PlaneModes",
    "plane_modes",
    "modal_geometric_stiffness",
    "axial_load_per_unit_force",
    "hermite_at",
]

FloatArray = NDArray[np.float64]


def element_stiffness(ei: float, l: float) -> FloatArray:
    """Bending stiffness of a cubic Euler-Bernoulli element, DOFs (w_a, th_a, w_b, th_b)."""
    c = ei / l**3
    return c * np.array(
        [
            [12.0, 6 * l, -12.0, 6 * l],
            [6 * l, 4 * l * l, -6 * l, 2 * l * l],
            [-12.0, -6 * l, 12.0, -6 * l],
            [6 * l, 2 * l * l, -6 * l, 4 * l * l],
        ]
    )


def element_geometric_stiffness(n_axial: float, l: float) -> FloatArray:
    """Consistent geometric stiffness of a cubic element under compressive force ``n_axial``.

    ``1/2 u^T Kg u = 1/2 int N w'^2 dx`` for the Hermite interpolation; it is *subtracted*
    from the elastic stiffness (compression softens, physics notes erratum 2).
    """
    c = n_axial / (30.0 * l)
    return c * np.array(
        [
            [36.0, 3 * l, -36.0, 3 * l],
            [3 * l, 4 * l * l, -3 * l, -l * l],
            [-36.0, -3 * l, 36.0, -3 * l],
            [3 * l, -l * l, -3 * l, 4 * l * l],
        ]
    )


@dataclass(frozen=True)
class BeamMesh:
    """Nodes and element properties of one beam (SI).

    Attributes
    ----------
    x : (n + 1,) node stations from O (m), x[0] = 0, x[-1] = L.
    ei_pitch, ei_yaw : (n,) element bending stiffness in the x1-y1 and x1-z1 planes (N m^2).
    """

    x: FloatArray
    ei_pitch: FloatArray
    ei_yaw: FloatArray

    @property
    def n_elements(self) -> int:
        """Number of elements n."""
        return int(self.x.size - 1)

    @property
    def length_m(self) -> float:
        """Beam length L (m)."""
        return float(self.x[-1])

    def ei(self, plane: int) -> FloatArray:
        """Element EI of plane 0 (pitch, bending toward y1) or 1 (yaw, toward z1)."""
        return self.ei_pitch if plane == 0 else self.ei_yaw


def uniform_mesh(length_m: float, n_elements: int, ei_pitch, ei_yaw=None) -> BeamMesh:
    """Equal elements; ``ei_*`` a scalar or a callable of the element mid-station (N m^2)."""
    if n_elements < 1:
        raise ValueError(f"n_elements: must be >= 1, got {n_elements}")
    x = np.linspace(0.0, float(length_m), n_elements + 1)
    xm = 0.5 * (x[1:] + x[:-1])

    def ev(f):
        return np.asarray(f(xm), float) if callable(f) else np.full(n_elements, float(f))

    eip = ev(ei_pitch)
    eiy = eip.copy() if ei_yaw is None else ev(ei_yaw)
    for a in (x, eip, eiy):
        a.setflags(write=False)
    return BeamMesh(x, eip, eiy)


def lump_distributed(x: FloatArray, per_length, lo: float = 0.0, hi: float = np.inf) -> FloatArray:
    """Lump a distributed mass ``per_length(x)`` (kg/m) on ``[lo, hi]`` to the nodes ``x``.

    Each element's share (5-point Gauss over its part inside ``[lo, hi]``) goes half to each of
    its two nodes (the lumped-mass model); exact for piecewise-polynomial densities of degree
    <= 9 whose breakpoints are nodes.
    """
    xg, wg = np.polynomial.legendre.leggauss(5)
    out = np.zeros(x.size)
    for e in range(x.size - 1):
        a, b = max(x[e], lo), min(x[e + 1], hi)
        if b <= a:
            continue
        xs = 0.5 * (a + b) + 0.5 * (b - a) * xg
        me = 0.5 * (b - a) * float(np.dot(wg, np.asarray(per_length(xs), float)))
        out[e] += 0.5 * me
        out[e + 1] += 0.5 * me
    return out


def _assemble(mesh: BeamMesh, plane: int, elem) -> FloatArray:
    """Assemble element matrices ``elem(e, l)`` into the full (2(n+1))^2 matrix."""
    n = mesh.n_elements
    K = np.zeros((2 * (n + 1), 2 * (n + 1)))
    for e in range(n):
        l = mesh.x[e + 1] - mesh.x[e]
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += elem(e, l)
    return K


def condensed_stiffness(mesh: BeamMesh, plane: int) -> tuple[FloatArray, FloatArray]:
    """Clamped (w0 = th0 = 0) stiffness condensed to the free nodal displacements.

    Returns
    -------
    Kc : (n, n) condensed stiffness on w_1..w_n (N/m).
    T : (n, n) slope recovery, theta_1..n = T w_1..n (1/m).
    """
    ei = mesh.ei(plane)
    K = _assemble(mesh, plane, lambda e, l: element_stiffness(ei[e], l))
    free = np.arange(2, K.shape[0])
    K = K[np.ix_(free, free)]
    iw = np.arange(0, K.shape[0], 2)
    it = iw + 1
    Kww, Kwt, Ktt = K[np.ix_(iw, iw)], K[np.ix_(iw, it)], K[np.ix_(it, it)]
    c = cho_factor(Ktt)
    T = -cho_solve(c, Kwt.T)
    Kc = Kww + Kwt @ T
    return 0.5 * (Kc + Kc.T), T


@dataclass(frozen=True)
class PlaneModes:
    """Clamped modes of one lateral plane.

    Attributes
    ----------
    omega2 : (mu,) eigenvalues w_i^2 (rad^2/s^2), ascending.
    w : (n + 1, mu) nodal displacements, row 0 (at O) zero; ``sum m w_i^2 = m1``.
    theta : (n + 1, mu) nodal slopes (1/m... per unit q), row 0 zero.
    """

    omega2: FloatArray
    w: FloatArray
    theta: FloatArray


def plane_modes(
    mesh: BeamMesh,
    plane: int,
    masses: FloatArray,
    n_modes: int,
    *,
    condensed: tuple[FloatArray, FloatArray] | None = None,
    norm_mass: float | None = None,
) -> PlaneModes:
    """First ``n_modes`` clamped modes of plane ``plane`` for nodal masses ``masses`` (kg).

    ``scipy.linalg.eigh`` on the condensed stiffness and the diagonal lumped mass of the free
    nodes.  Normalised to ``sum_k m_k w_k^2 = norm_mass`` (default: the total of ``masses``,
    the body mass m1 of Eq. 56); sign: positive root curvature.
    """
    n = mesh.n_elements
    if not 0 <= n_modes <= n:
        raise ValueError(f"n_modes: must be in [0, {n}] for {n} elements, got {n_modes}")
    masses = np.asarray(masses, float)
    if masses.shape != (n + 1,) or np.any(masses[1:] <= 0):
        raise ValueError(f"masses: need {n + 1} values, positive at the free nodes")
    Kc, T = condensed if condensed is not None else condensed_stiffness(mesh, plane)
    if n_modes == 0:
        z = np.zeros((n + 1, 0))
        return PlaneModes(np.zeros(0), z, z.copy())
    lam, v = eigh(Kc, np.diag(masses[1:]), subset_by_index=[0, n_modes - 1])
    m1 = float(masses.sum()) if norm_mass is None else float(norm_mass)
    v = v * np.sqrt(m1 / np.einsum("k,ki,ki->i", masses[1:], v, v))
    th = T @ v
    # root curvature of the first element (Hermite): w''(0) = 6 w_1/l^2 - 2 th_1/l
    l1 = mesh.x[1] - mesh.x[0]
    curv = 6.0 * v[0] / l1**2 - 2.0 * th[0] / l1
    sgn = np.where(curv < 0, -1.0, 1.0)
    v, th = v * sgn, th * sgn
    zero = np.zeros((1, n_modes))
    return PlaneModes(lam, np.vstack([zero, v]), np.vstack([zero, th]))


def axial_load_per_unit_force(
    masses: FloatArray, total_mass: float
) -> tuple[FloatArray, FloatArray]:
    """Element compressive force per unit thrust and per unit nose axial force.

    Thrust ``T`` at the root accelerates the whole vehicle (mass ``total_mass``: body and
    nozzle); an axial aerodynamic force ``fx`` (negative = drag) acts at the nose.  Between the
    lumped masses the compressive force is piecewise constant:

        N_e = (m_fwd(e) / m_tot) (T + fx) - fx,   m_fwd(e) = sum of nodal masses ahead of e.

    Returns ``(n_T, n_D)``, each (n,): ``N_e = n_T[e] T + n_D[e] fx``.
    """
    masses = np.asarray(masses, float)
    fwd = np.cumsum(masses[::-1])[::-1][1:]  # mass of nodes e+1 .. n for element e
    nt = fwd / total_mass
    return nt, nt - 1.0


def modal_geometric_stiffness(mesh: BeamMesh, n_axial: FloatArray, modes: PlaneModes) -> FloatArray:
    """Modal geometric stiffness ``Phi^T Kg(N) Phi`` (N/m per unit of the load scale).

    ``n_axial`` (n,) compressive force of each element; the result is subtracted from the modal
    stiffness: ``K_eff = K - Kg`` (equals ``int N phi_i' phi_j' dx`` for the Hermite shapes).
    """
    K = _assemble(mesh, 0, lambda e, l: element_geometric_stiffness(n_axial[e], l))
    u = np.empty((2 * (mesh.n_elements + 1), modes.w.shape[1]))
    u[0::2], u[1::2] = modes.w, modes.theta
    out = u.T @ K @ u
    return 0.5 * (out + out.T)


def hermite_at(mesh: BeamMesh, modes: PlaneModes, x_m: float, deriv: int = 0) -> FloatArray:
    """Mode shapes (or x-derivative ``deriv`` <= 2) at station ``x_m`` by Hermite interpolation."""
    x = mesh.x
    L = x[-1]
    if not -1e-12 * L <= x_m <= L * (1 + 1e-12):
        raise ValueError(f"x_m: must lie in [0, {L}] m, got {x_m}")
    e = int(np.clip(np.searchsorted(x, x_m, side="right") - 1, 0, mesh.n_elements - 1))
    l = x[e + 1] - x[e]
    s = (x_m - x[e]) / l
    if deriv == 0:
        N = np.array(
            [
                1 - 3 * s**2 + 2 * s**3,
                l * (s - 2 * s**2 + s**3),
                3 * s**2 - 2 * s**3,
                l * (s**3 - s**2),
            ]
        )
    elif deriv == 1:
        N = (
            np.array(
                [
                    -6 * s + 6 * s**2,
                    l * (1 - 4 * s + 3 * s**2),
                    6 * s - 6 * s**2,
                    l * (3 * s**2 - 2 * s),
                ]
            )
            / l
        )
    elif deriv == 2:
        N = np.array([-6 + 12 * s, l * (-4 + 6 * s), 6 - 12 * s, l * (6 * s - 2)]) / l**2
    else:
        raise ValueError(f"deriv: must be 0, 1 or 2, got {deriv}")
    return (
        N[0] * modes.w[e]
        + N[1] * modes.theta[e]
        + N[2] * modes.w[e + 1]
        + N[3] * modes.theta[e + 1]
    )
