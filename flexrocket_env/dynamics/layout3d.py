"""Packed layouts of the 3-D kernel: state, scalar parameters and the modal-data vector.

State ``y`` (length ``17 + 2 mu``), SI:

====  =========  ==================================================================
0-2   POS        inertial position of O: X downrange, Y up, Z = X x Y (m)
3-6   QUAT       unit quaternion (scalar first) of frame 1: r_inertial = C(q) r_1
7-9   VEL        velocity of O in frame 1, v^O (m/s): generalized speeds u1-u3
10-12 OMG        angular velocity of frame 1 in frame 1, w^1 (rad/s): u4-u6
13    GYAW       first gimbal rotation delta_1 about y1 (yaw gimbal, rad)
14    GPITCH     second gimbal rotation delta_2 about z2 (pitch gimbal = planar theta2)
15,16 GYAWD..    gimbal rates
17..  q, qdot    mu modal coordinates (m) then their rates: pitch-plane modes first
====  =========  ==================================================================

Parameters ``p``: entries ``0 .. layout.P0 - 1`` are *the planar scalar block* of
:func:`.layout.pack` (same indices, so :mod:`.loads` works on it unchanged), followed by the
3-D scalars below.  Modal data ``md`` (time-varying, from :mod:`.modal3d`): the blocks of
:func:`modal_offsets`, each C-ordered.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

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

POS, QUAT, VEL, OMG = 0, 3, 7, 10
GYAW, GPITCH, GYAWD, GPITCHD = 13, 14, 15, 16
NQ0 = 17

# 3-D scalars after the planar block
J2X = ix.P0  # nozzle inertia about its axis x2 (kg m^2)
O_AXALPHA = ix.P0 + 1  # 0: Cx with the pitch-plane signed alpha, 1: with the total alpha
MU3 = ix.P0 + 2  # number of modes mu (both planes)
NP3 = ix.P0 + 4

#: kernel modes (same values as the planar kernel)
MODE_TORQUE = ix.MODE_TORQUE
MODE_ACCEL = ix.MODE_ACCEL


def param_size3d() -> int:
    """Length of the 3-D parameter vector."""
    return NP3


def state_size(mu: int) -> int:
    """Length of the state vector for ``mu`` modes."""
    return NQ0 + 2 * mu


def state_names(mu: int, n_pitch: int | None = None) -> tuple[str, ...]:
    """Names of the state entries; ``n_pitch`` pitch-plane modes (default mu/2)."""
    npch = mu // 2 if n_pitch is None else n_pitch
    qn = [f"q{i + 1}_m" for i in range(npch)] + [f"q{i + 1}_yaw_m" for i in range(mu - npch)]
    return (
        ("x_m", "y_m", "z_m", "quat0", "quat1", "quat2", "quat3")
        + ("u1_mps", "u2_mps", "u3_mps", "omega1_radps", "omega2_radps", "omega3_radps")
        + ("yaw_gimbal_rad", "theta2_rad", "yaw_gimbal_rate_radps", "theta2_rate_radps")
        + tuple(qn)
        + tuple(n[:-2] + "_rate_mps" for n in qn)
    )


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
def modal_offsets(mu: int) -> tuple:
    """Start of each block of the modal-data vector (and its total length, last).

    Order: M1, S0 (3), I0 (3x3), B (3, mu) Eq. 23, G (3, mu) Eq. 24, N (mu, 3, 3) Eq. 26,
    E (mu, mu) Eq. 30, P (mu, mu, 3, 3) second-order inertia, D (mu, mu, 3) Eq. 34,
    K (mu, mu), C (mu, mu) damping, KGT (mu, mu) geometric stiffness per unit thrust,
    KGD (mu, mu) per unit nose axial force, RC0 (3), PHIC (3, mu) thrust centroid,
    XCM (1), PHICM (3, mu) mass-centre station, PHIMID (3, mu) at L/2, PHICP (3, mu) at x_cp.
    """
    sizes = (
        1,
        3,
        9,
        3 * mu,
        3 * mu,
        9 * mu,
        mu * mu,
        9 * mu * mu,
        3 * mu * mu,
        mu * mu,
        mu * mu,
        mu * mu,
        mu * mu,
        3,
        3 * mu,
        1,
        3 * mu,
        3 * mu,
        3 * mu,
    )
    out = np.empty(len(sizes) + 1, dtype=np.int64)
    o = 0
    for k in range(len(sizes)):
        out[k] = o
        o += sizes[k]
    out[len(sizes)] = o
    return (
        out[0],
        out[1],
        out[2],
        out[3],
        out[4],
        out[5],
        out[6],
        out[7],
        out[8],
        out[9],
        out[10],
        out[11],
        out[12],
        out[13],
        out[14],
        out[15],
        out[16],
        out[17],
        out[18],
        out[19],
    )


def modal_size(mu: int) -> int:
    """Length of the modal-data vector for ``mu`` modes."""
    return int(modal_offsets(mu)[-1])


def pack3d(vehicle, options) -> NDArray[np.float64]:
    """Pack a :class:`.params3d.Vehicle3D` and :class:`.params.ModelOptions`.

    The planar scalar block is :func:`.layout.pack` of the vehicle's planar equivalent (no
    modes), so thrust, mass flow, atmosphere, aerodynamic coefficients and the option flags
    have one packing routine for both models.
    """
    base = ix.pack(vehicle.planar_equivalent(n_modes=0), options)
    p = np.zeros(NP3)
    p[: ix.P0] = base[: ix.P0]
    p[J2X] = vehicle.nozzle.roll_inertia_kgm2
    p[O_AXALPHA] = 0.0 if vehicle.aero.axial_alpha == "signed_pitch" else 1.0
    p[MU3] = vehicle.n_modes_total
    return p
