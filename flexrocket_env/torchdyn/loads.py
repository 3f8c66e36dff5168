"""External loads in body-1 axes, batched in torch: atmosphere (Eq. 73), aerodynamics
(Eq. 64), mass and thrust.

The torch twin of :mod:`flexrocket_env.dynamics.loads`: the same formulas, term by term, over
a batch of N rockets.  ``t``, ``wind`` are (N,), ``y`` (N, n), ``p`` (N, np) (records layouts,
:mod:`._batch`); every model switch packed in ``p`` (aero form, ...) is chosen per row.
"""

from __future__ import annotations

import torch
from torch import Tensor

from ._batch import P, S

__all__ = ["body_mass", "thrust", "mass_flow", "density", "air_data", "aero_force"]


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
    moving = v2 > 0.0
    one, zero = torch.ones_like(ua1), torch.zeros_like(ua2)
    alpha = torch.where(
        moving, torch.atan2(torch.where(moving, ua2, zero), torch.where(moving, ua1, one)), zero
    )
    qbar = 0.5 * density(y[:, S.y_m], p) * v2
    return qbar, alpha, ua1, ua2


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
