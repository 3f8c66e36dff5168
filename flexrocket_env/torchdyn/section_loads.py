"""Bending moments at the stations by force summation, batched and differentiable in torch.

The torch twin of the JIT pair :func:`flexrocket_env.dynamics.section_loads.station_moments`
/ :func:`~flexrocket_env.dynamics.section_loads.max_load` that FlexRocket-v1's step kernel
calls at every RK4 substep.  At station x the moment is the sum, over the loads on the part
of the beam forward of x, of ``[(r - r(x)) x (f_ext - a dm)]_z``: the distributed d'Alembert
and gravity loads (the particle acceleration of Eq. 10 expanded in the modes, so the sum is
a short one over the per-station shape integrals of
:func:`~flexrocket_env.dynamics.section_loads.station_table`), and the point loads where the
kernel applies them (weight at L/2, aerodynamic force at x_cp or at L/2 with the printed
couple, thrust at the centroid, the jet-damping couple at O).  The sign is that of EI w'';
at O the moment is the gimbal torque (an identity of the equations of motion).

The station table is a constant of the basis (one (K, 5 + 4 mu + mu^2) array shared by the
batch, the numba one as it is); every switch is chosen per row with ``torch.where``.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from ..dynamics.section_loads import station_columns
from ._batch import P, S, as_batch, dot, param_block, state_block
from .kernel import rhs
from .loads import aero_air_data, aero_force, body_mass, mass_flow, thrust

__all__ = ["station_moments", "station_loads", "max_load"]


def _table(tab: Tensor | NDArray[np.float64], mu: int, like: Tensor) -> Tensor:
    """The station table as a tensor on ``like``'s device and dtype, its shape checked."""
    tab = torch.as_tensor(tab, dtype=like.dtype, device=like.device)
    ncol = station_columns(mu)
    if tab.ndim != 2 or tab.shape[1] != ncol:
        raise ValueError(
            f"tab: must be (K, {ncol}) for mu = {mu} (section_loads.station_table), "
            f"got {tuple(tab.shape)}"
        )
    return tab


def station_moments(
    t: Tensor | float,
    y: Tensor,
    dy: Tensor,
    p: Tensor,
    wind: Tensor | float,
    tab: Tensor | NDArray[np.float64],
    alpha: Tensor | float | None = None,
) -> Tensor:
    """Bending moment (N m) at every station of ``tab`` for a batch, shape (N, K).

    Parameters
    ----------
    t, y, p, wind : as :func:`.kernel.rhs` (time s, states (N, 8 + 2 mu), parameters, wind
        m/s).
    dy : (N, 8 + 2 mu) the state derivative at (t, y) (:func:`.kernel.rhs` with the step's
        input): the accelerations are the order-n solution's.
    tab : (K, 5 + 4 mu + mu^2) per-station integrals,
        :func:`flexrocket_env.dynamics.section_loads.station_table` (row layout there).
    alpha : the angle of attack of the aerodynamic force (rad, a number or (N,)); None: the
        kernel's own (:func:`.loads.aero_air_data`, at O or at the centre of pressure as the
        option says), as the env passes NaN to the numba kernel.
    """
    y, p, mu, sc = as_batch(y, p, t=t, wind=wind)
    t, wind = sc["t"], sc["wind"]
    if dy.shape != y.shape:
        raise ValueError(f"dy: must have the shape of y {tuple(y.shape)}, got {tuple(dy.shape)}")
    tab = _table(tab, mu, y)
    L = p[:, P.length_m][:, None]  # (N, 1): every per-row scalar broadcasts over the K stations
    w = y[:, S.theta1_rate_radps][:, None]
    aO1 = (dy[:, S.u1_mps] - y[:, S.theta1_rate_radps] * y[:, S.u2_mps])[:, None]  # Eq. (35)
    aO2 = (dy[:, S.u2_mps] + y[:, S.theta1_rate_radps] * y[:, S.u1_mps])[:, None]
    al = dy[:, S.theta1_rate_radps][:, None]
    m1 = body_mass(t, p)
    rho = (m1 / p[:, P.length_m])[:, None]
    g, th1 = p[:, P.gravity_mps2], y[:, S.theta1_rad]
    gx, gy = (-g * torch.sin(th1))[:, None], (-g * torch.cos(th1))[:, None]
    og = (p[:, P.distributed_gravity] != 0.0)[:, None]
    qbar, alpha_k = aero_air_data(y, p, wind)
    if alpha is not None:
        alpha_k = torch.as_tensor(alpha, dtype=y.dtype, device=y.device).expand_as(qbar)
    fax, fay, maz = aero_force(qbar, alpha_k, p)
    centroid = p[:, P.thrust_at_gimbal] == 0.0
    T = torch.where(centroid, thrust(t, p), torch.zeros_like(m1))
    th2 = y[:, S.theta2_rad]
    Tx, Ty = (T * torch.cos(th2))[:, None], (T * torch.sin(th2))[:, None]
    q, qd = state_block(y, "q", mu), state_block(y, "q_rate", mu)
    qdd = state_block(dy, "q_rate", mu)
    wmid = dot(param_block(p, "phi_mid", mu), q)[:, None]
    s1 = 0.5 * m1 * p[:, P.length_m]
    le = (s1 - p[:, P.nozzle_mass_kg] * p[:, P.nozzle_cg_m]) / (m1 + p[:, P.nozzle_mass_kg]) + p[
        :, P.exit_m
    ]
    cjet = torch.where(
        p[:, P.jet_damping] != 0.0,
        -mass_flow(t, p) * le * le * y[:, S.theta1_rate_radps],
        torch.zeros_like(m1),
    )[:, None]
    normal = p[:, P.normal_force_aero] != 0.0
    xcp = torch.where(normal, p[:, P.xcp_m], 0.5 * p[:, P.length_m])[:, None]
    caero = torch.where(normal, torch.zeros_like(maz), maz - 0.5 * p[:, P.length_m] * fay)
    fax, fay, caero = fax[:, None], fay[:, None], caero[:, None]

    # per-station shape integrals (section_loads.station_table): x, I0, I1, W0, W1, phi_i(x),
    # P_i, S_i, R_i, Q_ij
    x = tab[:, 0]
    I0, I1, W0, W1 = tab[:, 1], tab[:, 2], tab[:, 3], tab[:, 4]
    oP, oS, oR, oQ = 5 + mu, 5 + 2 * mu, 5 + 3 * mu, 5 + 4 * mu
    # the modal sums one mode after the other, in the numba kernel's order of operations
    # (the root moment is a small difference of large distributed loads: a different order
    # of summation would show there)
    zero = torch.zeros(y.shape[0], tab.shape[0], dtype=y.dtype, device=y.device)
    ds = sq = sqd = pq = rq = qq = qqd = zero
    for i in range(mu):
        qi, qdi = q[:, i : i + 1], qd[:, i : i + 1]
        ds = ds + tab[:, 5 + i] * qi  # deflection at the stations
        sq = sq + tab[:, oS + i] * qi  # sum q_i S_i
        sqd = sqd + tab[:, oS + i] * qdi  # sum qdot_i S_i
        pq = pq + tab[:, oP + i] * (w * w * qi - qdd[:, i : i + 1])  # sum (w^2 q_i - qddot_i) P_i
        rq = rq + tab[:, oR + i] * qi  # sum q_i R_i
        for j in range(mu):
            qij = tab[:, oQ + i * mu + j]
            qq = qq + qi * qij * q[:, j : j + 1]  # sum q_i Q_ij q_j
            qqd = qqd + qi * qij * qd[:, j : j + 1]  # sum q_i Q_ij qdot_j
    ogf = og.to(y.dtype)  # 1.0 where the gravity is distributed
    # distributed d'Alembert and gravity loads, Eq. (10) expanded in the modes:
    # sum (xi - x) f_y - (d - d(x)) f_x over the particles forward of x
    m = rho * ((ogf * gy - aO2) * I0 - al * I1 + pq)
    m = m - rho * (
        (ogf * gx - aO1) * (sq - ds * W0)
        + al * (qq - ds * sq)
        + w * w * (rq - ds * W1)
        + 2.0 * w * (qqd - ds * sqd)
    )
    # point loads where the kernel applies them (a load at the station itself counts only at
    # the root, as in section_loads.bending_moments)
    half = 0.5 * L
    m1c = m1[:, None]
    m = torch.where(~og & (half > x), m + ((half - x) * m1c * gy - (0.0 - ds) * m1c * gx), m)
    at_cp = (xcp > x) | ((xcp == 0.0) & (x == 0.0))
    m = torch.where(at_cp, m + ((xcp - x) * fay - (0.0 - ds) * fax + caero), m)
    m = torch.where((T != 0.0)[:, None] & (half > x), m + ((half - x) * Ty - (wmid - ds) * Tx), m)
    return torch.where((cjet != 0.0) & (x == 0.0), m + cjet, m)


def station_loads(
    t: Tensor | float,
    y: Tensor,
    p: Tensor,
    mode: int,
    u: Tensor | float,
    wind: Tensor | float,
    tab: Tensor | NDArray[np.float64],
) -> tuple[Tensor, Tensor]:
    """Bending moments (N, K) at the stations of ``tab`` and the gimbal torque (N,) (N m)
    of a batch at (t, y) under the input ``u`` of ``mode`` (:func:`.kernel.rhs`, then
    :func:`station_moments`); column 0 (O) equals the torque."""
    y, p, _mu, sc = as_batch(y, p, t=t, u=u, wind=wind)
    dy, tau = rhs(sc["t"], y, p, mode, sc["u"], sc["wind"])
    return station_moments(sc["t"], y, dy, p, sc["wind"], tab), tau


def max_load(
    M: Tensor,
    allow: Tensor | NDArray[np.float64],
    tab: Tensor | NDArray[np.float64],
    best: Tensor | None = None,
) -> Tensor:
    """Maxima over the stations of the moments ``M`` (N, K): (N, 3) rows (max |M| (N m), its
    station (m), max |M| / M_allow (-)), the layout of the env's step-load maxima.

    ``allow`` (K,) the allowable moments (N m, ``Structure.allowable``); ``tab`` the station
    table (its column 0 the stations) or the (K,) stations.  ``best`` (N, 3): fold into these
    running maxima instead (a substep's loads into the step's, as the env does: a station
    replaces the running one only on a strictly larger |M|; the first of equal maxima).
    Without ``best`` the maxima start at 0, as the env's at every step.  Differentiable in
    the moments (the gradient of a maximum flows to its entry); the station is not.
    """
    A = M.abs()
    allow = torch.as_tensor(allow, dtype=M.dtype, device=M.device)
    tab = torch.as_tensor(tab, dtype=M.dtype, device=M.device)
    x = tab[:, 0] if tab.ndim == 2 else tab
    if M.ndim != 2 or allow.shape != (M.shape[1],) or x.shape != (M.shape[1],):
        raise ValueError(
            f"max_load: M must be (N, K) with allow and the stations (K,), got {tuple(M.shape)}, "
            f"{tuple(allow.shape)}, {tuple(x.shape)}"
        )
    amax, k = A.max(dim=1)  # the first of equal maxima, as the numba loop's strict >
    ratio = (A / allow).amax(dim=1)
    if best is None:
        best = torch.zeros(M.shape[0], 3, dtype=M.dtype, device=M.device)
    new = amax > best[:, 0]
    return torch.stack(
        (
            torch.where(new, amax, best[:, 0]),
            torch.where(new, x[k], best[:, 1]),
            torch.where(ratio > best[:, 2], ratio, best[:, 2]),
        ),
        dim=1,
    )
