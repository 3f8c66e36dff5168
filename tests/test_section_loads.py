"""Force-summation bending moments: an identity, a closed form and convergence in the modes."""

from __future__ import annotations

import numpy as np
import pytest

from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.params import PAPER, PHYSICAL, model_options
from flexrocket_env.dynamics.section_loads import bending_moments
from flexrocket_env.dynamics.simulate import angle_gimbal, simulate

OPTION_SETS = {
    "paper": PAPER,
    "physical": PHYSICAL,
    "physical+jet": model_options("physical", jet_damping=True),
}


@pytest.mark.parametrize("mu", [0, 2, 4])
@pytest.mark.parametrize("opt", sorted(OPTION_SETS))
@pytest.mark.parametrize("mode", [ix.MODE_ACCEL, ix.MODE_TORQUE])
def test_root_moment_equals_the_hinge_torque(mu, opt, mode) -> None:
    """M(0+) balances the hinge: the only loads on the beam at O are the hinge force (through
    O) and the gimbal torque, so the summed moment of everything forward of O equals tau."""
    veh = load_vehicle("paper_high_flex", {"body.n_modes": mu, "body.modal_damping": [0.02]})
    p = ix.pack(veh, OPTION_SETS[opt])
    rng = np.random.default_rng(10 * mu + mode)
    L = veh.body.length_m
    d = np.empty(ix.state_size(mu))
    for _ in range(5):
        y = ix.initial_state(mu)
        y[ix.TH1] = rng.uniform(0.5, 1.6)
        y[ix.Y] = rng.uniform(0, 2e4)
        y[ix.U1], y[ix.U2], y[ix.W] = rng.uniform(50, 600), rng.normal(0, 10), rng.normal(0, 0.1)
        y[ix.TH2], y[ix.TH2D] = rng.normal(0, 0.03), rng.normal(0, 0.1)
        y[ix.NQ0 :] = rng.normal(0, 0.02, 2 * mu)
        t, u, wind = rng.uniform(0, 69), rng.normal(0, 1e3 if mode else 0.5), rng.normal(0, 10)
        tau = rhs(t, y, p, mode, u, wind, d)
        M = bending_moments(t, y, p, mode, u, wind, np.array([0.0, 0.5 * L, L]))
        # 1e-9: round-off of summing loads of order 1e6 N m to a torque of order 1e2-1e5 N m
        assert M[0] == pytest.approx(tau, rel=1e-9, abs=1e-9 * np.abs(M).max())
        assert M[2] == 0.0  # nothing is forward of the nose


def test_rigid_beam_closed_form() -> None:
    """Rigid beam, no rotation rate, no gravity or aero: M(x) = -rho [a (L-x)^2/2 + alpha
    ((L^3 - x^3)/3 - x (L^2 - x^2)/2)] from the distributed d'Alembert load alone."""
    veh = load_vehicle("paper_rigid")
    p = ix.pack(veh, model_options("physical", aero="off", gravity="off"))
    y = ix.initial_state(0)
    y[ix.TH2] = 0.05
    d = np.empty_like(y)
    rhs(10.0, y, p, ix.MODE_ACCEL, 0.0, 0.0, d)
    a, al = d[ix.U2], d[ix.W]  # w = 0, u = 0: a_O2 = u2_dot
    L = veh.body.length_m
    rho = veh.body_mass_kg(10.0) / L
    x = np.linspace(0, L, 7)
    exact = -rho * (a * (L - x) ** 2 / 2 + al * ((L**3 - x**3) / 3 - x * (L**2 - x**2) / 2))
    M = bending_moments(10.0, y, p, ix.MODE_ACCEL, 0.0, 0.0, x)
    assert np.allclose(M, exact, rtol=1e-12, atol=1e-9 * np.abs(exact).max())
    assert abs(exact).max() > 1e4  # a real load, not a trivial zero


def test_force_summation_converges_in_the_modes_and_the_modal_root_moment_does_not() -> None:
    """Nozzle held at 0.01 rad, thrust through the gimbal, no aero, 2 s: the largest summed
    moment is the same to 0.3 % with 2, 4 or 8 modes; EI w''(0) changes by a factor 14."""
    z = lambda t: np.zeros_like(np.asarray(t, dtype=float))  # noqa: E731
    g = angle_gimbal(lambda t: 0.01 + z(t), z, z)
    fs, modal = [], []
    for mu in (2, 4, 8):
        veh = load_vehicle("paper_high_flex", {"body.n_modes": mu, "body.modal_damping": [0.05]})
        tr = simulate(veh, model_options("physical", aero="off"), g, t_end=2.0, output_dt=0.05)
        fs.append(tr["bending_moment_max_Nm"][-1])
        modal.append(tr["root_moment_Nm"][-1])
    fs, modal = np.array(fs), np.array(modal)
    assert np.ptp(fs) / abs(fs[-1]) < 3e-3
    assert modal[0] / modal[-1] > 10
