"""Mode bases: the assumed modes of one lateral plane of body 1 and the integrals packed from them.

A *mode basis* is ``n`` assumed modes of a beam of length ``L`` clamped at the gimbal point O
(x = 0) and free at the nose (x = L), normalised as Eq. (56) (``int phi_i phi_j dm = m1
delta_ij`` for the uniform beam, i.e. ``e_hat = I``).  Every model is packed from the answers
to the questions of :class:`ModeBasis`, and nothing outside a basis assumes where its shapes
come from (no cantilever eigenvalue outside :class:`CantileverBasis`):

================================  ============================================  ==========
``phi(x, deriv)``                 shapes, slopes, curvatures at stations         Eq. (54)
``b_hat``                         b_i / m1 = (1/L) int phi_i dx                  Eq. (57)
``g_hat``                         g_i / (m1 L) = (1/L^2) int x phi_i dx          Eq. (58)
``e_hat``                         (n, n) int phi_i phi_j dm / m1                 Eq. (56)
``phi_tip``, ``phi_mid``          phi_i(L), phi_i(L/2)                           Eq. (62)
``curv_root``                     phi_i''(0) L^2                                 root load
``kg_tip``                        (n, n) L (6/5L) phi_i(L) phi_j(L)              Eq. (65)
``kg_axial``                      (n, n) L int (1 - x/L) phi_i' phi_j' dx        Eq. (16)
``stiffness``                     k_i = int EI phi_i''^2 dx (N/m)                Eq. (31)
``root_moment_per_stiffness``     EI(0) phi_i''(0) / k_i (m)                     root load
================================  ============================================  ==========

The integrals are per unit mass (or length) so that they stay constant under the uniform
mass loss of the paper.  ``root_moment_per_stiffness`` turns a modal stiffness into the root
bending moment per unit modal coordinate, ``M_root,i = k_i * root_moment_per_stiffness_i``:
it stays right when an EI factor scales the stiffness (the env's stiffness dispersion scales
``k_i`` and the root moment by the same factor, whatever the basis) and when ``k_i`` is
calibrated to stated frequencies (the EI "seen" by each mode).

Implementations: :class:`CantileverBasis` (closed forms of Eqs. 54-58, :mod:`.modes`),
:class:`FEBasis` (the lumped-mass FE beam of :mod:`.fe_beam`, any EI and mass distribution) and
:class:`TabulatedBasis` (shapes sampled at stations, e.g. from an external FE code,
interpolated by quintic splines).

How the basis follows the burn is a separate choice, :class:`TimeVariation` (``frozen``:
the lift-off basis throughout; ``resolve``: re-solved at the current masses; ``interpolate``:
interpolated in the burned mass between bases solved at ``table_size`` burn fractions); the
3-D modal source (:mod:`.modal3d`) composes any basis family with any time variation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, wraps
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import make_interp_spline

from . import fe_beam as fb
from .modes import CantileverModes, cantilever_modes
from .params import Body

__all__ = [
    "ModeBasis",
    "CantileverBasis",
    "cantilever_basis",
    "FEBasis",
    "fe_basis",
    "fe_plane_basis",
    "TabulatedBasis",
    "tabulated_basis",
    "TimeVariation",
    "TIME_VARIATIONS",
    "check_mass_orthonormal",
    "planar_basis",
    "default_shapes",
]

FloatArray = NDArray[np.float64]


@runtime_checkable
class ModeBasis(Protocol):
    """The questions a kernel's modal data is packed from (see the module table)."""

    @property
    def length_m(self) -> float:
        """Beam length L (m)."""

    @property
    def n(self) -> int:
        """Number of modes."""

    def phi(self, x_m: NDArray[np.float64] | float, deriv: int = 0) -> FloatArray:
        """Shapes (deriv 0), slopes (1) or curvatures (2) at stations ``x_m`` in [0, L]:
        shape ``x_m.shape + (n,)``, in 1/m^deriv."""

    @property
    def b_hat(self) -> FloatArray: ...

    @property
    def g_hat(self) -> FloatArray: ...

    @property
    def e_hat(self) -> FloatArray: ...

    @property
    def phi_tip(self) -> FloatArray: ...

    @property
    def phi_mid(self) -> FloatArray: ...

    @property
    def curv_root(self) -> FloatArray: ...

    @property
    def kg_tip(self) -> FloatArray: ...

    @property
    def kg_axial(self) -> FloatArray: ...

    @property
    def stiffness(self) -> FloatArray: ...

    @property
    def root_moment_per_stiffness(self) -> FloatArray: ...


def _answer(f):  # noqa: ANN001, ANN202 - a decorator
    """A protocol answer: computed once per basis (cached), returned read-only."""

    @wraps(f)
    def get(self):  # noqa: ANN001, ANN202
        a = np.array(f(self), dtype=float)
        a.setflags(write=False)
        return a

    return cached_property(get)


def _frozen(*arrays: FloatArray) -> None:
    for a in arrays:
        a.setflags(write=False)


def _check_stations(x: NDArray[np.float64], length_m: float) -> None:
    if np.any((x < 0) | (x > length_m * (1 + 1e-12))):
        raise ValueError(f"x_m: stations must lie in [0, {length_m}] m")


# -- closed-form cantilever ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CantileverBasis:
    """Closed-form cantilever modes of a uniform beam (Eqs. 54-58) of bending stiffness EI.

    The shape data are :class:`.modes.CantileverModes` (cached per ``n, L``); the stiffness is
    ``k_i = lambda_i^4 EI / L^3`` and ``EI(0) phi_i''(0) / k_i = L^3 / lambda_i^4 phi_i''(0)``.
    """

    modes: CantileverModes
    ei_Nm2: float

    @property
    def length_m(self) -> float:
        """Beam length L (m)."""
        return self.modes.length_m

    @property
    def n(self) -> int:
        """Number of modes."""
        return self.modes.n

    def phi(self, x_m: NDArray[np.float64] | float, deriv: int = 0) -> FloatArray:
        """Eq. (54) and its x-derivatives at stations ``x_m`` (shape ``x_m.shape + (n,)``)."""
        return self.modes.phi(x_m, deriv)

    b_hat = property(lambda self: self.modes.b_hat, doc="Eq. (57) / m1")
    g_hat = property(lambda self: self.modes.g_hat, doc="Eq. (58) / (m1 L)")
    e_hat = property(lambda self: self.modes.e_hat, doc="Eq. (56) / m1 (identity)")
    phi_tip = property(lambda self: self.modes.phi_tip, doc="phi_i(L)")
    phi_mid = property(lambda self: self.modes.phi_mid, doc="phi_i(L/2)")
    curv_root = property(lambda self: self.modes.curv_root, doc="phi_i''(0) L^2")
    kg_tip = property(lambda self: self.modes.kg_tip, doc="Eq. (65) tip load, times L")
    kg_axial = property(lambda self: self.modes.kg_axial, doc="axial load T(1 - x/L), times L")

    @_answer
    def stiffness(self) -> FloatArray:
        """k_i = lambda_i^4 EI / L^3 (N/m)."""
        return self.modes.stiffness_from_ei(self.ei_Nm2)

    @_answer
    def root_moment_per_stiffness(self) -> FloatArray:
        """EI phi_i''(0) / k_i = (L^3 / lambda_i^4) phi_i''(0) (m)."""
        L = self.modes.length_m
        return L**3 / self.modes.lam**4 * (self.modes.curv_root / L**2)


def cantilever_basis(n: int, length_m: float, ei_Nm2: float) -> CantileverBasis:
    """The first ``n`` closed-form cantilever modes of a uniform beam of stiffness ``ei_Nm2``."""
    if not ei_Nm2 > 0:
        raise ValueError(f"ei_Nm2: must be > 0 N m^2, got {ei_Nm2}")
    return CantileverBasis(cantilever_modes(n, length_m), float(ei_Nm2))


# -- lumped-mass FE beam --------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FEBasis:
    """Clamped modes of one lateral plane of the lumped-mass FE beam (:mod:`.fe_beam`).

    Shapes between the nodes by Hermite interpolation of the nodal displacements and slopes;
    integrals by summation over the nodal masses (Eqs. 56-58); ``kg_axial`` from the
    consistent element geometric stiffness under the inertia-relieved axial load of the
    lumped masses (``T (1 - x/L)`` for the uniform beam); ``stiffness`` the Rayleigh quotient
    ``diag(Phi^t K* Phi)``.

    Attributes
    ----------
    mesh : the beam mesh.
    masses : (n_el + 1,) nodal masses the modes were solved (and are normalised) for (kg).
    modes : the plane modes (nodal displacements and slopes).
    plane : 0 (pitch, bending toward y1) or 1 (yaw, toward z1).
    condensed_stiffness : (n_el, n_el) the clamped stiffness condensed to the displacements.
    """

    mesh: fb.BeamMesh
    masses: FloatArray
    modes: fb.PlaneModes
    plane: int
    condensed_stiffness: FloatArray

    @property
    def length_m(self) -> float:
        """Beam length L (m)."""
        return self.mesh.length_m

    @property
    def n(self) -> int:
        """Number of modes."""
        return int(self.modes.w.shape[1])

    def phi(self, x_m: NDArray[np.float64] | float, deriv: int = 0) -> FloatArray:
        """Hermite-interpolated shapes (deriv <= 2) at stations ``x_m``."""
        x = np.asarray(x_m, dtype=float)
        _check_stations(x, self.length_m)
        rows = [fb.hermite_at(self.mesh, self.modes, float(s), deriv) for s in x.ravel()]
        out = np.stack(rows) if rows else np.zeros((0, self.n))
        return out.reshape(x.shape + (self.n,))

    @property
    def _m1(self) -> float:
        return float(self.masses.sum())

    @_answer
    def b_hat(self) -> FloatArray:
        """Eq. (57) by summation, / m1."""
        return self.masses @ self.modes.w / self._m1

    @_answer
    def g_hat(self) -> FloatArray:
        """Eq. (58) by summation, / (m1 L)."""
        return (self.masses * self.mesh.x) @ self.modes.w / (self._m1 * self.length_m)

    @_answer
    def e_hat(self) -> FloatArray:
        """Eq. (56) by summation, / m1 (identity: the modes are mass-orthonormal)."""
        w = self.modes.w
        return w.T @ (self.masses[:, None] * w) / self._m1

    @_answer
    def phi_tip(self) -> FloatArray:
        """phi_i(L): the nose node."""
        return self.modes.w[-1].copy()

    @_answer
    def phi_mid(self) -> FloatArray:
        """phi_i(L/2)."""
        return self.phi(0.5 * self.length_m)

    @_answer
    def curv_root(self) -> FloatArray:
        """phi_i''(0) L^2 (first element's Hermite curvature)."""
        return self.phi(0.0, deriv=2) * self.length_m**2

    @_answer
    def kg_tip(self) -> FloatArray:
        """Eq. (65)'s tip form L (6/5L) phi_i(L) phi_j(L)."""
        return 1.2 * np.outer(self.phi_tip, self.phi_tip)

    @_answer
    def kg_axial(self) -> FloatArray:
        """L Phi^t Kg(N) Phi for the lumped masses' inertia-relieved load per unit thrust."""
        nt, _ = fb.axial_load_per_unit_force(self.masses, self._m1)
        return fb.modal_geometric_stiffness(self.mesh, nt, self.modes) * self.length_m

    @_answer
    def stiffness(self) -> FloatArray:
        """Rayleigh quotient diag(Phi^t K* Phi) (N/m)."""
        w = self.modes.w[1:]
        return np.einsum("ki,kl,li->i", w, self.condensed_stiffness, w)

    @_answer
    def root_moment_per_stiffness(self) -> FloatArray:
        """EI(0) phi_i''(0) / k_i (m), with the first element's EI."""
        return self.mesh.ei(self.plane)[0] * self.phi(0.0, deriv=2) / self.stiffness


def fe_basis(
    mesh: fb.BeamMesh,
    masses: FloatArray,
    n_modes: int,
    plane: int = 0,
    *,
    condensed: tuple[FloatArray, FloatArray] | None = None,
) -> FEBasis:
    """Solve the first ``n_modes`` clamped modes of ``plane`` for nodal ``masses`` (kg)."""
    cond = fb.condensed_stiffness(mesh, plane) if condensed is None else condensed
    modes = fb.plane_modes(mesh, plane, masses, n_modes, condensed=cond)
    return FEBasis(mesh, np.asarray(masses, dtype=float), modes, int(plane), cond[0])


def fe_plane_basis(n: int, length_m: float, ei_Nm2: float, *, n_elements: int = 96) -> FEBasis:
    """FE basis of the uniform beam of the planar model (uniform EI and mass per length)."""
    if not ei_Nm2 > 0:
        raise ValueError(f"ei_Nm2: must be > 0 N m^2, got {ei_Nm2}")
    mesh = fb.uniform_mesh(length_m, n_elements, ei_Nm2)
    # the per-unit-mass integrals do not depend on the density: use 1 kg/m
    masses = fb.lump_distributed(mesh.x, np.ones_like)
    return fe_basis(mesh, masses, n)


# -- tabulated shapes ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TabulatedBasis:
    """Mode shapes sampled at stations and interpolated by cubic splines.

    For shapes from elsewhere (an external FE model, a test).  The splines carry the beam's
    boundary conditions, clamped at O (``phi'(0) = 0``) and free at the nose (no moment:
    ``phi''(L) = 0``); the integrals are those of the splines (Gauss-Legendre between the stations,
    exact) over a uniform mass distribution, the stiffness as ``int EI phi''^2 dx`` with the
    given EI.  The samples must vanish at O and be normalised as Eq. (56);
    :func:`tabulated_basis` checks.
    """

    length_m: float
    stations_m: FloatArray
    shapes: FloatArray
    ei_Nm2: float

    def __post_init__(self) -> None:
        bc = ([(1, np.zeros(self.n))], [(2, np.zeros(self.n))])  # clamped at O, free at L
        spline = make_interp_spline(self.stations_m, self.shapes, k=3, bc_type=bc)
        object.__setattr__(self, "_spline", spline)
        # 4-point Gauss-Legendre between the stations: exact for the piecewise-cubic splines'
        # products (degree <= 7)
        xg, wg = np.polynomial.legendre.leggauss(4)
        a, h = self.stations_m[:-1, None], np.diff(self.stations_m)[:, None]
        object.__setattr__(self, "_xq", (a + 0.5 * h * (xg[None, :] + 1.0)).ravel())
        object.__setattr__(self, "_wq", (0.5 * h * wg[None, :]).ravel())

    @property
    def n(self) -> int:
        """Number of modes."""
        return int(self.shapes.shape[1])

    def phi(self, x_m: NDArray[np.float64] | float, deriv: int = 0) -> FloatArray:
        """Spline shapes (deriv <= 2) at stations ``x_m``."""
        x = np.asarray(x_m, dtype=float)
        _check_stations(x, self.length_m)
        return np.asarray(self._spline(x, nu=deriv)).reshape(x.shape + (self.n,))

    def _integral(self, f: FloatArray) -> FloatArray:
        return np.tensordot(self._wq, f, axes=(0, 0))

    @_answer
    def b_hat(self) -> FloatArray:
        """Eq. (57) / m1 by quadrature."""
        return self._integral(self.phi(self._xq)) / self.length_m

    @_answer
    def g_hat(self) -> FloatArray:
        """Eq. (58) / (m1 L) by quadrature."""
        return self._integral(self._xq[:, None] * self.phi(self._xq)) / self.length_m**2

    @_answer
    def e_hat(self) -> FloatArray:
        """Eq. (56) / m1 by quadrature."""
        p = self.phi(self._xq)
        return self._integral(p[:, :, None] * p[:, None, :]) / self.length_m

    @_answer
    def phi_tip(self) -> FloatArray:
        """phi_i(L)."""
        return self.phi(self.length_m)

    @_answer
    def phi_mid(self) -> FloatArray:
        """phi_i(L/2)."""
        return self.phi(0.5 * self.length_m)

    @_answer
    def curv_root(self) -> FloatArray:
        """phi_i''(0) L^2."""
        return self.phi(0.0, deriv=2) * self.length_m**2

    @_answer
    def kg_tip(self) -> FloatArray:
        """Eq. (65)'s tip form L (6/5L) phi_i(L) phi_j(L)."""
        return 1.2 * np.outer(self.phi_tip, self.phi_tip)

    @_answer
    def kg_axial(self) -> FloatArray:
        """L int (1 - x/L) phi_i' phi_j' dx by quadrature."""
        d = self.phi(self._xq, deriv=1)
        n_x = 1.0 - self._xq / self.length_m
        return self._integral(n_x[:, None, None] * d[:, :, None] * d[:, None, :]) * self.length_m

    @_answer
    def stiffness(self) -> FloatArray:
        """k_i = int EI phi_i''^2 dx by quadrature (N/m)."""
        return self.ei_Nm2 * self._integral(self.phi(self._xq, deriv=2) ** 2)

    @_answer
    def root_moment_per_stiffness(self) -> FloatArray:
        """EI phi_i''(0) / k_i (m)."""
        return self.ei_Nm2 * self.phi(0.0, deriv=2) / self.stiffness


def tabulated_basis(
    stations_m: NDArray[np.float64],
    shapes: NDArray[np.float64],
    ei_Nm2: float,
    *,
    rtol: float = 1e-3,
) -> TabulatedBasis:
    """A :class:`TabulatedBasis` from shapes (k, n) sampled at stations (k,) from 0 to L.

    Raises ``ValueError`` (naming the argument) for unsorted stations, fewer than 6 samples,
    shapes that do not vanish at O, or shapes not mass-orthonormal to ``rtol``.
    """
    x = np.array(stations_m, dtype=float)
    s = np.array(shapes, dtype=float)
    if x.ndim != 1 or x.size < 6 or x[0] != 0.0 or np.any(np.diff(x) <= 0):
        raise ValueError("stations_m: need >= 6 strictly increasing stations starting at 0")
    if s.ndim != 2 or s.shape[0] != x.size:
        raise ValueError(f"shapes: need shape ({x.size}, n_modes), got {s.shape}")
    if not ei_Nm2 > 0:
        raise ValueError(f"ei_Nm2: must be > 0 N m^2, got {ei_Nm2}")
    _frozen(x, s)
    basis = TabulatedBasis(float(x[-1]), x, s, float(ei_Nm2))
    scale = max(float(np.abs(s).max(initial=0.0)), 1.0)
    if np.any(np.abs(s[0]) > rtol * scale):
        raise ValueError(f"shapes: must vanish at O (clamped), got phi(0) = {s[0]}")
    check_mass_orthonormal(basis, rtol=rtol, name="shapes")
    return basis


def check_mass_orthonormal(basis: ModeBasis, *, rtol: float = 1e-6, name: str = "basis") -> None:
    """Raise ``ValueError`` unless ``e_hat`` is the identity to ``rtol`` (the planar kernel's
    Eq. 60, E1 = m1 I, needs it)."""
    err = float(np.abs(basis.e_hat - np.eye(basis.n)).max(initial=0.0))
    if err > rtol:
        raise ValueError(
            f"{name}: the modes must be mass-orthonormal (Eq. 56: e_hat = I), "
            f"max |e_hat - I| = {err:.3g}, allowed [0, {rtol:g}]"
        )


# -- time variation ---------------------------------------------------------------------------
TIME_VARIATIONS = ("frozen", "resolve", "interpolate")


@dataclass(frozen=True)
class TimeVariation:
    """How the basis follows the burn (quasi-static: q and qdot carry over unchanged).

    ``kind``: ``frozen`` (the lift-off basis throughout; integrals at the current masses),
    ``resolve`` (re-solved at the current masses at every evaluation) or ``interpolate``
    (shapes and slopes interpolated linearly in the burned mass between bases solved at
    ``table_size`` burn fractions from lift-off to burnout).
    """

    kind: str = "frozen"
    table_size: int = 5

    def __post_init__(self) -> None:
        if self.kind not in TIME_VARIATIONS:
            raise ValueError(
                f"time_variation: must be one of {list(TIME_VARIATIONS)}, got {self.kind!r}"
            )
        if isinstance(self.table_size, bool) or not 2 <= int(self.table_size) <= 200:
            raise ValueError(f"table_size: allowed [2, 200], got {self.table_size!r}")

    def burn_fractions(self, beta_max: float) -> FloatArray:
        """The burn fractions at which the basis is solved up front (none for ``resolve``)."""
        if self.kind == "resolve":
            return np.zeros(0)
        return np.linspace(0.0, beta_max, self.table_size if self.kind == "interpolate" else 1)


def planar_basis(body: Body) -> ModeBasis:
    """The mode basis of a planar vehicle's body: ``body.n_modes`` closed-form cantilever modes
    of its uniform beam (the paper's Eqs. 54-58)."""
    return cantilever_basis(body.n_modes, body.length_m, body.bending_stiffness_Nm2)


def default_shapes(n: int, length_m: float) -> CantileverModes:
    """The shapes :func:`planar_basis` gives a body of ``n`` modes and length ``length_m``:
    for code that holds only a packed parameter vector (which does not record its basis)
    and is not given the basis it was packed from."""
    return cantilever_modes(n, length_m)
