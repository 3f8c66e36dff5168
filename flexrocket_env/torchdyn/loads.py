"""External loads in body-1 axes, batched in torch: atmosphere (Eq. 73), aerodynamics
(Eq. 64), mass and thrust.

The torch twin of :mod:`flexrocket_env.dynamics.loads`: the same formulas, term by term, over
a batch of N rockets.  ``t``, ``wind`` are (N,), ``y`` (N, n), ``p`` (N, np) (records layouts,
:mod:`._batch`); every model switch packed in ``p`` (aero form, ...) is chosen per row.
"""

from __future__ import annotations

import torch
from torch import Tensor

from ._batch import P, S, dot, n_modes, param_block, state_block

__all__ = [
    "body_mass",
    "thrust",
    "mass_flow",
    "density",
    "air_data",
    "air_data_at",
    "aero_air_data",
    "aero_force",
]


def body_mass(t: Tensor, p: Tensor) -> Tensor:
    """m1(t) = m1(0) - |mdot| min(t, t_burn) (kg): uniform mass loss, Eq. (2)."""
    tb = torch.minimum(torch.clamp_min(t, 0.0), p[:, P.burn_time_s])
    return p[:, P.body_mass_kg] - p[:, P.mass_flow_kgps] * tb


def thrust(t: Tensor, p: Tensor) -> Tensor:
    """T = mdot Ve = |mdot| Isp g0 before burnout, 0 after (N)."""
    T = p[:, P.thrust_N]
    return torch.where(t < p[:, P.burn_time_s], T, torch.zeros_like(T))


def mass_flow(t: Tensor, p: Tensor) -> Tensor:
    """|mdot| before burnout, 0 after (kg/s)."""
    m = p[:, P.mass_flow_kgps]
    return torch.where(t < p[:, P.burn_time_s], m, torch.zeros_like(m))


def density(height: Tensor, p: Tensor) -> Tensor:
    """Eq. (73) in SI: rho = rho0 exp(-decay * Y) (kg/m^3)."""
    return p[:, P.rho0_kgpm3] * torch.exp(-p[:, P.decay_per_m] * height)


def air_data(y: Tensor, p: Tensor, wind: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """(qbar Pa, alpha rad, air-relative u1, u2 m/s) at O for a horizontal wind (m/s, +X).

    At zero airspeed alpha is 0 (as in the numba kernel) with a zero gradient: the atan2 is
    evaluated at a safe point there, so no NaN leaks into the backward pass (qbar and with it
    every aerodynamic load vanishes to second order at rest, so the true derivative is 0).
    """
    th1 = y[:, S.theta1_rad]
    c, s = torch.cos(th1), torch.sin(th1)
    u1, u2 = y[:, S.u1_mps], y[:, S.u2_mps]
    # Eq. (71): inertial velocity of O, then the air-relative velocity in frame 1
    vx = u1 * c - u2 * s - wind
    vy = u1 * s + u2 * c
    ua1 = vx * c + vy * s
    ua2 = -vx * s + vy * c
    v2 = ua1 * ua1 + ua2 * ua2
    alpha = _safe_atan2(ua2, ua1, v2 > 0.0)
    qbar = 0.5 * density(y[:, S.y_m], p) * v2
    return qbar, alpha, ua1, ua2


def _safe_atan2(num: Tensor, den: Tensor, moving: Tensor) -> Tensor:
    """atan2(num, den) where ``moving``, else 0, with a zero (not NaN) gradient there."""
    one, zero = torch.ones_like(den), torch.zeros_like(num)
    return torch.where(
        moving, torch.atan2(torch.where(moving, num, zero), torch.where(moving, den, one)), zero
    )


def air_data_at(
    y: Tensor,
    p: Tensor,
    wind: Tensor,
    x: Tensor,
    d: Tensor,
    d_rate: Tensor,
    slope: Tensor,
    ua: tuple[Tensor, Tensor] | None = None,
) -> tuple[Tensor, Tensor]:
    """(qbar Pa, alpha rad) of the body point at station ``x`` (m) with deflection ``d`` (m),
    deflection rate ``d_rate`` (m/s) and elastic slope ``slope`` (rad), all (N,).

    Eq. (9) for the point of body 1 at r = (x, d): relative to the air, in frame 1,
    (ua1 - w d, ua2 + w x + d_rate) with (ua1, ua2) of O (:func:`air_data`, or ``ua`` if
    given); alpha = atan2(ua2 + w x + d_rate, ua1 - w d) - slope, 0 (zero gradient) at zero
    airspeed; qbar is the local one.  The twin of :func:`flexrocket_env.dynamics.loads.air_data_at`.
    """
    if ua is None:
        _q, _a, ua1, ua2 = air_data(y, p, wind)
    else:
        ua1, ua2 = ua
    w = y[:, S.theta1_rate_radps]
    v1 = ua1 - w * d
    v2 = ua2 + w * x + d_rate
    vv = v1 * v1 + v2 * v2
    moving = vv > 0.0
    alpha = torch.where(moving, _safe_atan2(v2, v1, moving) - slope, torch.zeros_like(slope))
    return 0.5 * density(y[:, S.y_m], p) * vv, alpha


def aero_air_data(
    y: Tensor, p: Tensor, wind: Tensor, at_o: tuple[Tensor, Tensor, Tensor, Tensor] | None = None
) -> tuple[Tensor, Tensor]:
    """(qbar Pa, alpha rad) that the aerodynamic force (:func:`aero_force`) uses, per row.

    Flag ``alpha_at_cp`` (option ``alpha_point``) 0: the air data of O (:func:`air_data`,
    v0); 1: those of the deformed body at x_cp (:func:`air_data_at` with d = sum phi_i(x_cp)
    q_i, its rate and the slope sum phi_i'(x_cp) q_i, records.PARAMS blocks ``phi_cp``,
    ``slope_cp``).  ``at_o``: the result of :func:`air_data` if already computed.  The twin of
    :func:`flexrocket_env.dynamics.loads.aero_air_data`.
    """
    qbar, alpha, ua1, ua2 = air_data(y, p, wind) if at_o is None else at_o
    mu = n_modes(y.shape[1])
    phicp, slcp = param_block(p, "phi_cp", mu), param_block(p, "slope_cp", mu)
    q, qd = state_block(y, "q", mu), state_block(y, "q_rate", mu)
    d, dr, sl = dot(phicp, q), dot(phicp, qd), dot(slcp, q)
    qcp, acp = air_data_at(y, p, wind, p[:, P.xcp_m], d, dr, sl, (ua1, ua2))
    cp = p[:, P.alpha_at_cp] != 0.0
    return torch.where(cp, qcp, qbar), torch.where(cp, acp, alpha)


def aero_force(qbar: Tensor, alpha: Tensor, p: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Eq. (64) aerodynamic force (x1, y1 components, N) and moment about O (N m).

    ``printed`` form (flag ``normal_force_aero`` = 0): moment qbar As (Lm Cm + 0.0212 L
    alpha) as printed.  ``normal_force`` form: the lateral force acts at ``xcp_m``, moment =
    x_cp F_y (r x F).
    """
    a = alpha * p[:, P.alpha_scale]
    qs = qbar * p[:, P.ref_area_m2]
    fx = qs * (p[:, P.cx0] + p[:, P.cx_alpha] * a)
    fy = qs * p[:, P.cy_alpha] * a
    printed = qs * (
        p[:, P.moment_length_m] * p[:, P.cm_alpha] * a + p[:, P.cm_printed] * p[:, P.length_m] * a
    )
    mz = torch.where(p[:, P.normal_force_aero] == 0.0, printed, p[:, P.xcp_m] * fy)
    return fx, fy, mz
