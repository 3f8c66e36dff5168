"""Order-n (Eqs. 35-53, A1-A6) against the dense particle formulation; invariants; round trip."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexrocket_env.config import load_vehicle3d
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.dense3d import (
    angular_momentum3d,
    dense_rhs3d,
    kinetic_energy3d,
    linear_momentum3d,
    mass_matrix3d,
    strain_energy3d,
)
from flexrocket_env.dynamics.kernel3d import rhs3d
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.params import PAPER, PHYSICAL, model_options

JET = model_options("physical", jet_damping=True, aero="printed", gravity="midpoint")
CASES = [
    ("tank_aft_heavy_3d", {}, "resolve"),
    ("tank_aft_heavy_3d", {}, "interpolate"),
    ("paper_high_flex_3d", {"modes.source": "cantilever"}, None),
    ("paper_high_flex_3d", {"modes.n_modes": 3}, "frozen"),
]


def _random_state(rng: np.random.Generator, mu: int) -> np.ndarray:
    y = np.zeros(lx.state_size(mu))
    y[0:3] = rng.normal(size=3) * 100 + [0, 3000, 0]
    qt = rng.normal(size=4)
    y[lx.QUAT : lx.QUAT + 4] = qt / np.linalg.norm(qt)
    y[lx.VEL : lx.VEL + 3] = rng.normal(size=3) * [50, 20, 20] + [250, 0, 0]
    y[lx.OMG : lx.OMG + 3] = rng.normal(size=3) * 0.3
    y[lx.GYAW : lx.GYAW + 4] = rng.normal(size=4) * 0.1
    y[lx.NQ0 : lx.NQ0 + mu] = rng.normal(size=mu) * 0.05
    y[lx.NQ0 + mu :] = rng.normal(size=mu) * 0.3
    return y


@pytest.mark.parametrize("name,ov,method", CASES, ids=[f"{c[0]}-{c[2]}" for c in CASES])
def test_order_n_matches_dense_on_random_states(name, ov, method) -> None:
    v = load_vehicle3d(name, ov)
    rng = np.random.default_rng(11)
    worst = {lx.MODE_ACCEL: 0.0, lx.MODE_TORQUE: 0.0}
    worst_tau = 0.0
    for opts in (PAPER, PHYSICAL, JET):
        src = modal_source(v, opts, method=method)
        p = lx.pack3d(v, opts)
        mu = v.n_modes_total
        for _ in range(3):
            y = _random_state(rng, mu)
            t = float(rng.uniform(0, v.propulsion.burn_time_s))
            wind = rng.normal(size=3) * 10
            for mode, scale in ((lx.MODE_ACCEL, 2.0), (lx.MODE_TORQUE, 300.0)):
                u = rng.normal(size=2) * scale
                d, tau = np.empty_like(y), np.empty(2)
                rhs3d(t, y, p, src.flat(t), mode, u, wind, d, tau)
                dd, taud = dense_rhs3d(t, y, v, opts, src, mode, u, wind)
                worst[mode] = max(worst[mode], np.abs(d - dd).max() / np.abs(dd).max())
                if mode == lx.MODE_ACCEL:
                    worst_tau = max(worst_tau, np.abs(tau - taud).max() / np.abs(taud).max())
    print(
        f"\norder-n vs dense {name}/{method}: accel {worst[1]:.1e}, torque-driven "
        f"{worst[0]:.1e}, gimbal torques {worst_tau:.1e} (max rel)"
    )
    assert max(worst.values()) < 1e-10 and worst_tau < 1e-10


def test_dense_mass_matrix_is_symmetric_positive_definite() -> None:
    v = load_vehicle3d("tank_aft_heavy_3d")
    src = modal_source(v, PHYSICAL, method="frozen")
    y = _random_state(np.random.default_rng(2), v.n_modes_total)
    M = mass_matrix3d(10.0, y, v, src)
    assert np.allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0


FREE = model_options(
    "physical",
    thrust=False,
    mass_loss=False,
    gravity="off",
    aero="off",
    modal_damping=False,
    geometric_stiffness="off",
)


def test_energy_and_momenta_conserved_torque_free_20s() -> None:
    """Constant mass, no loads, zero gimbal torque: the order-n kernel (A1-A6) conserves
    energy and linear and angular momentum (evaluated by the dense particle sums)."""
    v = load_vehicle3d("tank_aft_heavy_3d")
    src = modal_source(v, FREE, method="frozen")
    p = lx.pack3d(v, FREE)
    mu = v.n_modes_total
    rng = np.random.default_rng(5)
    y0 = _random_state(rng, mu)
    y0[lx.OMG : lx.OMG + 3] = [0.4, -0.2, 0.3]
    d, tau, zero, wind = np.empty_like(y0), np.empty(2), np.zeros(2), np.zeros(3)

    def f(t, y):
        rhs3d(t, y, p, src.flat(0.0), lx.MODE_TORQUE, zero, wind, d, tau)
        return d.copy()

    t_out = np.linspace(0.0, 20.0, 6)
    sol = solve_ivp(f, (0, 20.0), y0, method="DOP853", t_eval=t_out, rtol=1e-12, atol=1e-12)
    assert sol.success

    def inv(y):
        e = kinetic_energy3d(0.0, y, v, src) + strain_energy3d(0.0, y, src)
        return e, linear_momentum3d(0.0, y, v, src), angular_momentum3d(0.0, y, v, src)

    e0, p0, h0 = inv(y0)
    de = dp = dh = 0.0
    for y in sol.y.T:
        e, pl, h = inv(y)
        de = max(de, abs(e - e0) / abs(e0))
        dp = max(dp, np.abs(pl - p0).max() / np.linalg.norm(p0))
        dh = max(dh, np.abs(h - h0).max() / np.linalg.norm(h0))
    print(
        f"\nconservation over 20 s (DOP853 1e-12): energy {de:.1e}, linear {dp:.1e}, "
        f"angular {dh:.1e} (relative); rhs calls {sol.nfev}"
    )
    assert de < 1e-8 and dp < 1e-8 and dh < 1e-8


def test_torque_angle_round_trip_both_axes() -> None:
    """Prescribed two-axis gimbal motion -> required torques -> torque-driven run reproduces
    the angles (time-varying re-solved modes, thrust, gravity, aero, 2 s)."""
    v = load_vehicle3d("tank_aft_heavy_3d")
    opts = PAPER
    src = modal_source(v, opts, method="resolve")
    p = lx.pack3d(v, opts)
    mu = v.n_modes_total
    w1, w2 = 3.0, 2.0

    def ang(t):
        return np.array([0.01 * np.sin(w1 * t), 0.02 * (1 - np.cos(w2 * t))])

    def rate(t):
        return np.array([0.01 * w1 * np.cos(w1 * t), 0.02 * w2 * np.sin(w2 * t)])

    def acc(t):
        return np.array([-0.01 * w1**2 * np.sin(w1 * t), 0.02 * w2**2 * np.cos(w2 * t)])

    y0 = lx.initial_state(mu)
    y0[lx.GYAWD : lx.GYAWD + 2] = rate(0.0)
    wind = np.array([5.0, 0.0, -4.0])
    d, tau = np.empty_like(y0), np.empty(2)
    flat = functools.cache(src.flat)  # the re-solved modes of a time, once (f_tq asks twice)

    def f_acc(t, y):
        rhs3d(t, y, p, flat(t), lx.MODE_ACCEL, acc(t), wind, d, tau)
        return d.copy()

    s1 = solve_ivp(f_acc, (0, 2.0), y0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)

    def torque(t):
        rhs3d(t, s1.sol(t), p, flat(t), lx.MODE_ACCEL, acc(t), wind, d, tau)
        return tau.copy()

    def f_tq(t, y):
        rhs3d(t, y, p, flat(t), lx.MODE_TORQUE, torque(t), wind, d, tau)
        return d.copy()

    s2 = solve_ivp(f_tq, (0, 2.0), y0, method="DOP853", rtol=1e-11, atol=1e-12)
    y1, y2 = s1.y[:, -1], s2.y[:, -1]
    e_ang = np.abs(y2[lx.GYAW : lx.GYAW + 2] - ang(2.0)).max() / np.abs(ang(2.0)).max()
    e_state = np.abs(y2 - y1).max() / np.abs(y1).max()
    tq = np.array([torque(t) for t in np.linspace(0, 2, 5)])
    print(
        f"\nround trip: torques up to {np.abs(tq).max(axis=0)} N m; angle error {e_ang:.1e}, "
        f"state error {e_state:.1e} (relative)"
    )
    assert np.abs(y1[lx.GYAW : lx.GYAW + 2] - ang(2.0)).max() < 1e-9
    assert e_ang < 1e-6 and e_state < 1e-6
