"""Packed parameter vectors of the planar and the spatial kernel.

Flags are 0.0 / 1.0.  The 3-D vector starts with the planar scalars (same indices, so
:mod:`flexrocket_env.dynamics.loads` works on both), then its own.
"""

from __future__ import annotations

from .fields import Field, Record

__all__ = ["PARAMS", "PARAMS_3D", "PLANAR_SCALARS", "MODAL_3D"]


def _mu(mu: int) -> int:
    return mu


def _mu2(mu: int) -> int:
    return mu * mu


#: scalars shared by both kernels
PLANAR_SCALARS = (
    Field("n_modes", doc="number of modes mu"),
    Field("length_m", unit="m", doc="body length L"),
    Field("body_mass_kg", unit="kg", doc="body mass m1 at lift-off"),
    Field("mass_flow_kgps", unit="kg/s", doc="mass flow (0: mass loss off)"),
    Field("burn_time_s", unit="s", doc="burn time"),
    Field("thrust_N", unit="N", doc="thrust (0: thrust off)"),
    Field("nozzle_mass_kg", unit="kg", doc="nozzle mass M2"),
    Field("nozzle_cg_m", unit="m", doc="nozzle mass centre aft of the gimbal r2"),
    Field("nozzle_inertia_kgm2", unit="kg m^2", doc="nozzle inertia about the gimbal J2"),
    Field("gravity_mps2", unit="m/s^2", doc="gravity (0: off)"),
    Field("rho0_kgpm3", unit="kg/m^3", doc="sea-level air density"),
    Field("decay_per_m", unit="1/m", doc="exponential atmosphere decay rate"),
    Field("ref_area_m2", unit="m^2", doc="aerodynamic reference area (0: aero off)"),
    Field("moment_length_m", unit="m", doc="aerodynamic moment reference length"),
    Field("alpha_scale", doc="180/pi if the coefficients are per degree, else 1"),
    Field("cx0", doc="axial-force coefficient at zero alpha"),
    Field("cx_alpha", doc="axial-force slope"),
    Field("cy_alpha", doc="normal-force slope"),
    Field("cm_alpha", doc="pitching-moment slope"),
    Field("cm_printed", doc="printed moment-alpha coefficient"),
    Field("xcp_m", unit="m", doc="centre of pressure from the gimbal point"),
    Field("thrust_at_gimbal", doc="flag: thrust on the nozzle through the gimbal point"),
    Field("distributed_gravity", doc="flag: gravity distributed over the modes"),
    Field("normal_force_aero", doc="flag: normal force at the centre of pressure"),
    Field("jet_damping", doc="flag: jet damping"),
    Field("exit_m", unit="m", doc="nozzle exit aft of the gimbal"),
    Field("theta2_limit_rad", unit="rad", doc="nozzle angle stops (inf: none)"),
)

#: planar kernel parameters (length 29 + 9 mu + 2 mu^2), :func:`.dynamics.layout.pack`;
#: the two v1 fidelity flags sit after the shared scalars (the 3-D vector does not have them)
PARAMS = Record(
    "params",
    PLANAR_SCALARS
    + (
        Field("alpha_at_cp", doc="flag: air data at the deformed centre of pressure (v1)"),
        Field("drag_axial_load", doc="flag: drag in the geometric stiffness' axial load (v1)"),
        Field("stiffness_Npm", _mu, "N/m", doc="modal stiffness k_i"),
        Field("zeta", _mu, doc="modal damping ratios"),
        Field("b_hat", _mu, doc="modal integral b_hat_i (Eq. 56)"),
        Field("g_hat", _mu, doc="modal integral g_hat_i (Eq. 57)"),
        Field("phi_tip", _mu, doc="mode shapes at the nose"),
        Field("phi_mid", _mu, doc="mode shapes at L/2"),
        Field("phi_cp", _mu, doc="mode shapes at the centre of pressure"),
        Field("kg", _mu2, "1/m", doc="geometric stiffness per unit axial load (mu x mu)"),
        Field("curv_root", _mu, "1/m^2", doc="root curvatures phi_i''(0)"),
        Field("slope_cp", _mu, "1/m", doc="mode slopes phi_i'(x_cp) at the centre of pressure"),
        Field("kg_drag", _mu2, "1/m", doc="geometric stiffness per unit drag (mu x mu)"),
    ),
)

#: 3-D kernel scalar parameters, :func:`.dynamics.layout3d.pack3d`
PARAMS_3D = Record(
    "params_3d",
    PLANAR_SCALARS
    + (
        Field("nozzle_roll_inertia_kgm2", unit="kg m^2", doc="nozzle inertia about x2"),
        Field("total_alpha_axial", doc="flag: Cx with the total alpha (else pitch alpha)"),
        Field("n_modes_total", doc="number of modes mu (both planes)"),
        # the planar v1 flags alpha_at_cp, drag_axial_load (not in the shared scalar block)
        Field("air_data_at_cp", doc="flag: aero air data at the deformed cp (3-D v2)"),
        Field("drag_in_axial_load", doc="flag: f_x at x_cp in the geometric stiffness (3-D v2)"),
    ),
)


def _3mu(mu: int) -> int:
    return 3 * mu


def _9mu(mu: int) -> int:
    return 9 * mu


def _3mu2(mu: int) -> int:
    return 3 * mu * mu


def _9mu2(mu: int) -> int:
    return 9 * mu * mu


#: 3-D modal-data vector ``md`` (time-varying, :mod:`flexrocket_env.dynamics.modal3d`),
#: every block C-ordered
MODAL_3D = Record(
    "modal_3d",
    (
        Field("m1", unit="kg", doc="body mass M1"),
        Field("s0", 3, "kg m", doc="first moment S0"),
        Field("i0", 9, "kg m^2", doc="inertia I0 (3x3)"),
        Field("b", _3mu, doc="B (3, mu), Eq. 23"),
        Field("g", _3mu, doc="G (3, mu), Eq. 24"),
        Field("n", _9mu, doc="N (mu, 3, 3), Eq. 26"),
        Field("e", _mu2, doc="E (mu, mu), Eq. 30"),
        Field("p", _9mu2, doc="P (mu, mu, 3, 3) second-order inertia"),
        Field("d", _3mu2, doc="D (mu, mu, 3), Eq. 34"),
        Field("k", _mu2, doc="stiffness K (mu, mu)"),
        Field("c", _mu2, doc="damping C (mu, mu)"),
        Field("kgt", _mu2, doc="geometric stiffness per unit thrust (mu, mu)"),
        Field(
            "kgd",
            _mu2,
            doc="geometric stiffness per unit axial aero force f_x (mu, mu): at the nose (FE), "
            "at x_cp (option axial_load_drag)",
        ),
        Field("rc0", 3, "m", doc="thrust centroid"),
        Field("phic", _3mu, doc="mode shapes at the thrust centroid (3, mu)"),
        Field("xcm", unit="m", doc="mass-centre station"),
        Field("phicm", _3mu, doc="mode shapes at the mass-centre station (3, mu)"),
        Field("phimid", _3mu, doc="mode shapes at L/2 (3, mu)"),
        Field("phicp", _3mu, doc="mode shapes at x_cp (3, mu)"),
        Field("slopecp", _3mu, "1/m", doc="mode slopes d phi / dx at x_cp (3, mu)"),
    ),
)
