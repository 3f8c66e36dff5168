"""Packed layouts of the kernel's state vector and parameter vector.

The order-n kernel works on flat float64 arrays so that it can be JIT-compiled and batched
over many rockets.  The layouts are declared once in :mod:`flexrocket_env.records`
(:data:`~flexrocket_env.records.STATE`, :data:`~flexrocket_env.records.PARAMS`); the integer
constants below are generated from those declarations (numba freezes them at compile time).

Field tables: ``STATE.table()``, ``PARAMS.table()``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ..records import PARAMS, STATE
from ..records import fields as _fields
from ._jit import njit
from .axial_load import drag_geometric_stiffness
from .basis import ModeBasis, check_mass_orthonormal, planar_basis
from .params import ModelOptions, Vehicle

# -- state (generated from records.STATE) ------------------------------------------------------
_s = STATE.at
X, Y, TH1, U1, U2, W = _s.x_m, _s.y_m, _s.theta1_rad, _s.u1_mps, _s.u2_mps, _s.theta1_rate_radps
TH2, TH2D = _s.theta2_rad, _s.theta2_rate_radps
NQ0 = _s.q  # first modal coordinate; the modal rates follow the mu coordinates
STATE_NAMES_RIGID = STATE.item_names(0)

#: start (a, b, c) = a + b mu + c mu^2 of every parameter block (records.PARAMS)
PB = PARAMS.blocks
#: block start for ``mu`` modes, callable from a JIT kernel: ``p[block_start(PB.zeta, mu) + i]``
block_start = njit(_fields.block_start)


def state_size(mu: int) -> int:
    """Length of the state vector for ``mu`` modes."""
    return STATE.size(mu)


def state_names(mu: int) -> tuple[str, ...]:
    """Names of the state entries (SI units in the suffix)."""
    return STATE.item_names(mu)


def initial_state(
    mu: int, *, theta1: float = np.pi / 2, theta2: float = 0.0, theta2_rate: float = 0.0
) -> NDArray[np.float64]:
    """At rest on the ground, vertical by default (physics notes, erratum 7)."""
    return STATE.pack(mu, theta1_rad=theta1, theta2_rad=theta2, theta2_rate_radps=theta2_rate)


# -- parameters (generated from records.PARAMS) --------------------------------------------
_p = PARAMS.at
MU, L, M10, MFLOW, TBURN = (
    _p.n_modes,
    _p.length_m,
    _p.body_mass_kg,
    _p.mass_flow_kgps,
    _p.burn_time_s,
)
THRUST, M2, R2, J2, G = (
    _p.thrust_N,
    _p.nozzle_mass_kg,
    _p.nozzle_cg_m,
    _p.nozzle_inertia_kgm2,
    _p.gravity_mps2,
)
RHO0, DECAY, AS, LM, ASCALE = (
    _p.rho0_kgpm3,
    _p.decay_per_m,
    _p.ref_area_m2,
    _p.moment_length_m,
    _p.alpha_scale,
)
CX0, CXA, CYA, CMA, CMX, XCP = (
    _p.cx0,
    _p.cx_alpha,
    _p.cy_alpha,
    _p.cm_alpha,
    _p.cm_printed,
    _p.xcp_m,
)
O_THRUST, O_GRAV, O_AERO, JETD = (
    _p.thrust_at_gimbal,
    _p.distributed_gravity,
    _p.normal_force_aero,
    _p.jet_damping,
)
EXIT, TH2LIM = _p.exit_m, _p.theta2_limit_rad
#: v1 fidelity flags (planar only): air data at the centre of pressure, drag in the axial load
ALPHA_CP, DRAG_KG = _p.alpha_at_cp, _p.drag_axial_load

#: kernel modes
MODE_TORQUE = 0
MODE_ACCEL = 1

_BLOCKS = {
    "K": "stiffness_Npm",
    "ZETA": "zeta",
    "BH": "b_hat",
    "GH": "g_hat",
    "PHI_TIP": "phi_tip",
    "PHI_MID": "phi_mid",
    "PHI_CP": "phi_cp",
    "KG": "kg",
    "CURV": "curv_root",
    "SLOPE_CP": "slope_cp",
    "KG_DRAG": "kg_drag",
}


def offsets(mu: int) -> dict[str, slice]:
    """Slices of the modal blocks in the parameter vector."""
    return dict(_offsets(mu))


@lru_cache(maxsize=64)
def _offsets(mu: int) -> tuple[tuple[str, slice], ...]:
    return tuple((k, PARAMS.slice(n, mu)) for k, n in _BLOCKS.items())


def param_size(mu: int) -> int:
    """Length of the parameter vector for ``mu`` modes."""
    return PARAMS.size(mu)


def modal_stiffness(vehicle: Vehicle, basis: ModeBasis | None = None) -> NDArray[np.float64]:
    """Modal stiffness k_i (N/m), constant under uniform mass loss (physics notes, item 9).

    ``from_ei``: the basis' k_i = int EI phi_i''^2 dx (lambda_i^4 EI / L^3 for the cantilever).
    ``stated``: k_i = m1(0) (2 pi f_i)^2, so that the initial clamped frequencies equal the
    stated ones.  ``basis`` defaults to :func:`.basis.planar_basis` of the vehicle.
    """
    b = vehicle.body
    if b.frequency_source == "stated":
        f = np.asarray(b.stated_frequencies_hz[: b.n_modes])
        return b.mass_kg * (2 * np.pi * f) ** 2
    return (planar_basis(b) if basis is None else basis).stiffness


def pack(
    vehicle: Vehicle,
    options: ModelOptions,
    *,
    theta2_limit_rad: float = np.inf,
    basis: ModeBasis | None = None,
) -> NDArray[np.float64]:
    """Pack a vehicle and model options into the kernel's parameter vector.

    ``basis``: the mode basis of body 1 (default :func:`.basis.planar_basis`); it must have
    ``body.n_modes`` modes on ``body.length_m``, mass-orthonormal to 1e-4 (the kernel's E1 = m1 I).
    """
    b, nz, pr, ae, at = (
        vehicle.body,
        vehicle.nozzle,
        vehicle.propulsion,
        vehicle.aero,
        vehicle.atmosphere,
    )
    mu = b.n_modes
    modes = planar_basis(b) if basis is None else basis
    if basis is not None:
        if basis.n != mu or basis.length_m != b.length_m:
            raise ValueError(
                f"basis: needs body.n_modes={mu} modes on body.length_m={b.length_m} m, "
                f"got {basis.n} on {basis.length_m} m"
            )
        check_mass_orthonormal(basis, rtol=1e-4)
    p = np.zeros(param_size(mu))
    p[MU] = mu
    p[L] = b.length_m
    p[M10] = b.mass_kg
    p[MFLOW] = pr.mass_flow_kgps if options.mass_loss else 0.0
    p[TBURN] = pr.burn_time_s
    p[THRUST] = vehicle.thrust_N if options.thrust else 0.0
    p[M2] = nz.mass_kg
    p[R2] = nz.cg_aft_of_gimbal_m
    p[J2] = nz.inertia_about_gimbal_kgm2
    p[G] = vehicle.gravity_mps2 if options.gravity != "off" else 0.0
    p[RHO0] = at.rho0_kgpm3
    p[DECAY] = at.decay_per_m
    p[AS] = ae.reference_area_m2 if options.aero != "off" else 0.0
    p[LM] = ae.moment_length_m
    p[ASCALE] = 180.0 / np.pi if ae.alpha_unit == "deg" else 1.0
    p[CX0], p[CXA], p[CYA], p[CMA], p[CMX] = (
        ae.cx0,
        ae.cx_alpha,
        ae.cy_alpha,
        ae.cm_alpha,
        ae.printed_moment_alpha,
    )
    p[XCP] = ae.center_of_pressure_m
    p[O_THRUST] = 1.0 if options.thrust_path == "gimbal" else 0.0
    p[O_GRAV] = 1.0 if options.gravity == "distributed" else 0.0
    p[O_AERO] = 1.0 if options.aero == "normal_force" else 0.0
    p[JETD] = 1.0 if options.jet_damping else 0.0
    p[EXIT] = nz.exit_aft_of_gimbal_m
    p[ALPHA_CP] = 1.0 if options.alpha_point == "center_of_pressure" else 0.0
    p[DRAG_KG] = 1.0 if options.axial_load_drag else 0.0
    p[TH2LIM] = theta2_limit_rad
    if mu:
        o = offsets(mu)
        p[o["K"]] = modal_stiffness(vehicle, modes)
        p[o["ZETA"]] = b.zeta() if options.modal_damping else 0.0
        p[o["BH"]] = modes.b_hat
        p[o["GH"]] = modes.g_hat
        p[o["PHI_TIP"]] = modes.phi_tip
        p[o["PHI_MID"]] = modes.phi_mid
        xcp = min(max(ae.center_of_pressure_m, 0.0), b.length_m)
        p[o["PHI_CP"]] = modes.phi(xcp)
        if options.geometric_stiffness == "tip_load":
            kg = modes.kg_tip / b.length_m
        elif options.geometric_stiffness == "axial_load":
            kg = modes.kg_axial / b.length_m
        else:
            kg = np.zeros((mu, mu))
        p[o["KG"]] = kg.ravel()
        p[o["CURV"]] = modes.curv_root / b.length_m**2
        p[o["SLOPE_CP"]] = modes.phi(xcp, deriv=1)
        if options.axial_load_drag:
            p[o["KG_DRAG"]] = drag_geometric_stiffness(modes, xcp).ravel()
    return p
