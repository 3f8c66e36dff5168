"""Packed layouts of the 3-D kernel: state, scalar parameters and the modal-data vector.

Declared once in :mod:`flexrocket_env.records` (:data:`~flexrocket_env.records.STATE_3D`,
:data:`~flexrocket_env.records.PARAMS_3D`, :data:`~flexrocket_env.records.MODAL_3D`); the
integer constants here are generated from them.  The 3-D parameters start with the planar
scalar block of :func:`.layout.pack` (same indices, so :mod:`.loads` works on it unchanged),
followed by the 3-D scalars.  Modal data ``md`` (time-varying, from :mod:`.modal3d`): the
blocks of :func:`modal_offsets`, each C-ordered.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numpy.typing import NDArray

from ..records import MODAL_3D, PARAMS_3D, STATE_3D
from ..records.params import PLANAR_SCALARS
from ..records.state import pitch_yaw_names
from . import layout as ix
from ._jit import njit

__all__ = [
    "state_size",
    "state_names",
    "initial_state",
    "modal_offsets",
    "modal_size",
    "param_size3d",
]

_s = STATE_3D.at
POS, QUAT, VEL, OMG = _s.position_m, _s.quat, _s.velocity_mps, _s.omega_radps
GYAW, GPITCH = _s.yaw_gimbal_rad, _s.theta2_rad
GYAWD, GPITCHD = _s.yaw_gimbal_rate_radps, _s.theta2_rate_radps
NQ0 = _s.q

# 3-D scalars after the planar block (records.PARAMS_3D)
J2X = PARAMS_3D.at.nozzle_roll_inertia_kgm2  # nozzle inertia about its axis x2 (kg m^2)
O_AXALPHA = PARAMS_3D.at.total_alpha_axial  # 0: Cx with the pitch-plane alpha, 1: total
MU3 = PARAMS_3D.at.n_modes_total  # number of modes mu (both planes)
# option alpha_point = center_of_pressure, option axial_load_drag (FlexRocket3D-v2); the
# planar flags ix.ALPHA_CP, ix.DRAG_KG lie outside the shared scalar block
ALPHA_CP3 = PARAMS_3D.at.air_data_at_cp
DRAG_KG3 = PARAMS_3D.at.drag_in_axial_load
NP3 = len(PARAMS_3D)

#: kernel modes (same values as the planar kernel)
MODE_TORQUE = ix.MODE_TORQUE
MODE_ACCEL = ix.MODE_ACCEL

#: starts of the modal-data blocks by name (records.MODAL_3D), then the total length
ModalOffsets = namedtuple("ModalOffsets", MODAL_3D.names + ("end",))  # noqa: PYI024
_MB = MODAL_3D.blocks
_END = MODAL_3D.size_poly


def param_size3d() -> int:
    """Length of the 3-D parameter vector."""
    return NP3


def state_size(mu: int) -> int:
    """Length of the state vector for ``mu`` modes."""
    return NQ0 + 2 * mu


def state_names(mu: int, n_pitch: int | None = None) -> tuple[str, ...]:
    """Names of the state entries; ``n_pitch`` pitch-plane modes (default mu/2)."""
    rigid = STATE_3D.item_names(0)
    return rigid + pitch_yaw_names(mu, "_m", n_pitch) + pitch_yaw_names(mu, "_rate_mps", n_pitch)


def initial_state(
    mu: int,
    *,
    pitch: float = math.pi / 2,
    yaw: float = 0.0,
    roll: float = 0.0,
    gimbal: tuple[float, float] = (0.0, 0.0),
) -> NDArray[np.float64]:
    """At rest at the origin, vertical by default (physics notes, erratum 7).

    Attitude from the Euler sequence of :func:`.kinematics3d.quat_from_euler`.
    """
    from .kinematics3d import quat_from_euler

    y = np.zeros(state_size(mu))
    y[QUAT : QUAT + 4] = quat_from_euler(pitch, yaw, roll)
    y[GYAW], y[GPITCH] = gimbal
    return y


@njit
def modal_offsets(mu: int) -> ModalOffsets:
    """Start of each block of the modal-data vector by name (and its total length, ``end``):
    M1, S0 (3), I0 (3x3), B (3, mu) Eq. 23, G (3, mu) Eq. 24, N (mu, 3, 3) Eq. 26,
    E (mu, mu) Eq. 30, P (mu, mu, 3, 3), D (mu, mu, 3) Eq. 34, K, C, KGT, KGD (mu, mu),
    RC0 (3), PHIC (3, mu), XCM, PHICM, PHIMID, PHICP, SLOPECP (3, mu); see ``MODAL_3D.table()``.
    """
    bs, b = ix.block_start, _MB
    return ModalOffsets(
        bs(b.m1, mu), bs(b.s0, mu), bs(b.i0, mu), bs(b.b, mu), bs(b.g, mu), bs(b.n, mu),
        bs(b.e, mu), bs(b.p, mu), bs(b.d, mu), bs(b.k, mu), bs(b.c, mu), bs(b.kgt, mu),
        bs(b.kgd, mu), bs(b.rc0, mu), bs(b.phic, mu), bs(b.xcm, mu), bs(b.phicm, mu),
        bs(b.phimid, mu), bs(b.phicp, mu), bs(b.slopecp, mu), bs(_END, mu),
    )  # fmt: skip


def modal_size(mu: int) -> int:
    """Length of the modal-data vector for ``mu`` modes."""
    return MODAL_3D.size(mu)


def pack3d(vehicle, options) -> NDArray[np.float64]:
    """Pack a :class:`.params3d.Vehicle3D` and :class:`.params.ModelOptions`.

    The planar scalar block is :func:`.layout.pack` of the vehicle's planar equivalent (no
    modes), so thrust, mass flow, atmosphere, aerodynamic coefficients and the option flags
    have one packing routine for both models.
    """
    base = ix.pack(vehicle.planar_equivalent(n_modes=0), options)
    p = np.zeros(NP3)
    n = len(PLANAR_SCALARS)
    p[:n] = base[:n]
    p[J2X] = vehicle.nozzle.roll_inertia_kgm2
    p[O_AXALPHA] = 0.0 if vehicle.aero.axial_alpha == "signed_pitch" else 1.0
    p[MU3] = vehicle.n_modes_total
    p[ALPHA_CP3] = base[ix.ALPHA_CP]
    p[DRAG_KG3] = base[ix.DRAG_KG]
    return p
