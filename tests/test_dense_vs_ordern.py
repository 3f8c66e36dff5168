"""Two independent formulations agree: order-n kernel vs dense particle-based Kane's equations.

``dense.dense_accelerations`` assembles the full mass matrix from Gauss-Legendre particles of
the beam plus the rigid nozzle (Eqs. 3-15); ``kernel.rhs`` is the order-n algorithm (Eqs.
35-53, A1-A6).  They share only the state layout and the mode-shape function.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.dense import dense_accelerations, mass_matrix
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.params import PAPER, PHYSICAL, model_options

# Both sides are exact to round-off; the order-n side condenses the modal equations (Eq. 50)
# and the dense side sums 192 particles, so cancellation in the elastic forces (k q ~ 1e5 N
# against accelerations ~ 10 m/s^2) costs a few digits: measured worst case 6e-12 over the
# blocks below.  1e-10 keeps a 15x margin while any modelling error (a dropped Coriolis term,
# a wrong sign) shows at 1e-6 or more.
RTOL = 1e-10

OPTION_SETS = {
    "paper": PAPER,
    "physical": PHYSICAL,
    "paper+jet+damp": model_options("paper", jet_damping=True),
    "physical+jet+damp": model_options("physical", jet_damping=True),
    "physical+rad+tipKg": model_options("physical", geometric_stiffness="tip_load"),
    "paper+midpoint_off": model_options("paper", gravity="distributed", aero="normal_force"),
}


def _random_state(rng: np.random.Generator, mu: int) -> np.ndarray:
    y = np.zeros(ix.state_size(mu))
    y[ix.X], y[ix.Y] = rng.normal(0, 300), rng.uniform(0, 8000)
    y[ix.TH1] = rng.uniform(0.2, np.pi - 0.2)
    y[ix.U1], y[ix.U2] = rng.uniform(20, 400), rng.normal(0, 20)
    y[ix.W] = rng.normal(0, 0.3)
    y[ix.TH2], y[ix.TH2D] = rng.normal(0, 0.1), rng.normal(0, 0.2)
    y[ix.NQ0 : ix.NQ0 + mu] = rng.normal(0, 0.05, mu)
    y[ix.NQ0 + mu :] = rng.normal(0, 0.2, mu)
    return y


def _blocks(mu: int) -> list[list[int]]:
    b = [[ix.X, ix.Y, ix.TH1], [ix.U1, ix.U2, ix.W], [ix.TH2, ix.TH2D]]
    if mu:
        b += [list(range(ix.NQ0, ix.NQ0 + mu)), list(range(ix.NQ0 + mu, ix.NQ0 + 2 * mu))]
    return b


@pytest.mark.parametrize("opt_name", list(OPTION_SETS))
@pytest.mark.parametrize("mu", [0, 2, 4])
@pytest.mark.parametrize("mode", [ix.MODE_ACCEL, ix.MODE_TORQUE], ids=["accel", "torque"])
def test_derivatives_and_torque_agree(opt_name: str, mu: int, mode: int) -> None:
    opts = OPTION_SETS[opt_name]
    over = {"body.n_modes": mu, "body.modal_damping": [0.03]}
    if "rad" in opt_name:
        over["aero.alpha_unit"] = "rad"
    veh = load_vehicle("paper_high_flex", over)
    p = ix.pack(veh, opts)
    rng = np.random.default_rng(1000 * mu + mode + len(opt_name))
    worst = 0.0
    for _ in range(6):
        y = _random_state(rng, mu)
        t = rng.uniform(0.0, veh.propulsion.burn_time_s)
        u = rng.normal(0, 0.5) if mode == ix.MODE_ACCEL else rng.normal(0, 2e4)
        wind = rng.normal(0, 15)
        y_copy = y.copy()
        d_on = np.empty_like(y)
        tau_on = rhs(t, y, p, mode, u, wind, d_on)
        d_dense, tau_dense = dense_accelerations(t, y, p, veh, opts, mode, u, wind)
        assert np.array_equal(y, y_copy)  # neither side mutates the caller's state
        # block-relative error: each physical block against its own magnitude
        for blk in _blocks(mu):
            scale = np.max(np.abs(d_dense[blk]))
            if scale == 0.0:
                assert np.max(np.abs(d_on[blk])) == 0.0
                continue
            worst = max(worst, np.max(np.abs(d_on[blk] - d_dense[blk])) / scale)
        worst = max(worst, abs(tau_on - tau_dense) / max(abs(tau_dense), 1e-3))
    assert worst < RTOL, worst


def test_burnout_and_nozzle_stop_agree() -> None:
    """After burnout (thrust and mass flow off) and with the nozzle held on its angle stop."""
    veh = load_vehicle("paper_high_flex", {"body.n_modes": 3})
    opts = model_options("physical", jet_damping=True)
    lim = 0.05
    p = ix.pack(veh, opts, theta2_limit_rad=lim)
    rng = np.random.default_rng(7)
    # (t, theta2, rate, torque): on a stop the nozzle is held only while its free motion (the
    # same state with no stop) would push it further out; the stop pushes, it never pulls
    cases = [
        (75.0, 0.01, 0.1, 500.0),
        (30.0, lim, 0.2, 2.0e5),
        (30.0, -lim, -0.1, -2.0e5),
        (30.0, lim, 0.0, -2.0e5),
        (30.0, -lim, 0.0, 2.0e5),
        (30.0, lim, 0.0, 2.0e5),
    ]
    p_free = p.copy()
    p_free[ix.TH2LIM] = np.inf
    outcomes = set()
    for t, th2, th2d, u in cases:
        y = _random_state(rng, 3)
        y[ix.TH2], y[ix.TH2D] = th2, th2d
        y[ix.W] *= 1e-3  # modest body rate: the torque, not the hinge inertia, decides
        d_on = np.empty_like(y)
        tau_on = rhs(t, y, p, ix.MODE_TORQUE, u, 0.0, d_on)
        d_dense, tau_dense = dense_accelerations(t, y, p, veh, opts, ix.MODE_TORQUE, u)
        assert np.allclose(d_on, d_dense, rtol=RTOL, atol=RTOL * np.max(np.abs(d_dense)))
        assert tau_on == tau_dense == u
        d_free = np.empty_like(y)
        rhs(t, y, p_free, ix.MODE_TORQUE, u, 0.0, d_free)
        held = (th2 >= lim and th2d >= 0 and d_free[ix.TH2D] > 0) or (
            th2 <= -lim and th2d <= 0 and d_free[ix.TH2D] < 0
        )
        if held:
            assert d_dense[ix.TH2] == 0.0 and d_dense[ix.TH2D] == 0.0
        else:
            assert np.allclose(d_on, d_free, rtol=0, atol=0)  # the stop plays no part
        if abs(th2) == lim:
            outcomes.add(held)
    assert outcomes == {True, False}  # both the held and the released branch were exercised


def test_mass_matrix_is_spd_and_matches_closed_forms(high_flex) -> None:
    """The particle mass matrix reproduces Eqs. 56-58, 61, 66 at q = 0, theta2 = 0."""
    mu = 2
    y = ix.initial_state(mu)
    M = mass_matrix(0.0, y, high_flex, PAPER)
    assert np.allclose(M, M.T, rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    b, nz = high_flex.body, high_flex.nozzle
    m1, L, m2, r2, J2 = (
        b.mass_kg,
        b.length_m,
        nz.mass_kg,
        nz.cg_aft_of_gimbal_m,
        (nz.inertia_about_gimbal_kgm2),
    )
    lam = np.array([1.8751040687, 4.6940911330])  # cantilever roots to 11 digits
    sig = (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))
    # speeds (u1, u2, w, qd1, qd2, th2d); 1e-8 relative: lambda typed to 10 digits
    assert M[0, 0] == pytest.approx(m1 + m2, rel=1e-14)
    assert M[1, 2] == pytest.approx(m1 * L / 2 - m2 * r2, rel=1e-12)  # s1 - m2 r2
    assert M[2, 2] == pytest.approx(m1 * L**2 / 3 + J2, rel=1e-12)
    assert M[5, 5] == pytest.approx(J2, rel=1e-14)
    assert M[1, 3:5] == pytest.approx(2 * m1 * sig / lam, rel=1e-8)  # b_i, Eq. (57)
    assert M[2, 3:5] == pytest.approx(2 * m1 * L / lam**2, rel=1e-8)  # g_i, Eq. (58)
    assert M[3:5, 3:5] == pytest.approx(m1 * np.eye(2), abs=1e-9 * m1)  # Eq. (56)
    # prescribed mode drops the nozzle speed
    assert mass_matrix(0.0, y, high_flex, PAPER, mode=ix.MODE_ACCEL).shape == (5, 5)


def test_dense_checks_inputs(high_flex) -> None:
    p_other = ix.pack(load_vehicle("paper_rigid"), PAPER)
    y = ix.initial_state(2)
    with pytest.raises(ValueError, match="params"):
        dense_accelerations(0.0, y, p_other, high_flex, PAPER, ix.MODE_ACCEL, 0.0)
    with pytest.raises(ValueError, match="y: must have shape"):
        dense_accelerations(0.0, y[:-1], None, high_flex, PAPER, ix.MODE_ACCEL, 0.0)
    with pytest.raises(ValueError, match="mode"):
        dense_accelerations(0.0, y, None, high_flex, PAPER, 7, 0.0)
