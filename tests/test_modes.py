"""Closed forms: cantilever modes and modal integrals (Eqs. 54-58), frequencies, units, thrust."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexrocket_env import units
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.frequencies import natural_hz
from flexrocket_env.dynamics.modes import cantilever_modes, cantilever_roots, mode_shape, sigma
from flexrocket_env.dynamics.params import PAPER

# Tabulated to 6 decimals (physics notes, "useful closed forms"), so compare at 5e-7.
TABLE_TOL = 5e-7


def test_cantilever_roots_match_table_and_equation() -> None:
    lam = cantilever_roots(5)
    assert lam[:2] == pytest.approx([1.875104, 4.694091], abs=TABLE_TOL)
    # the characteristic equation cos l cosh l = -1 itself, to round-off (relative to cosh l)
    assert np.all(np.abs(np.cos(lam) * np.cosh(lam) + 1) / np.cosh(lam) < 1e-14)
    # asymptote (2i - 1) pi / 2 for the higher roots: already within 1e-4 at i = 5
    assert lam[4] == pytest.approx(9 * math.pi / 2, abs=1e-4)


def test_sigma_values() -> None:
    assert sigma(cantilever_roots(2)) == pytest.approx([0.734096, 1.018467], abs=TABLE_TOL)


@pytest.mark.parametrize("mu", [2, 6])
def test_modal_integrals_closed_forms(mu: int) -> None:
    L = 18.288
    m = cantilever_modes(mu, L)
    lam = m.lam
    s = sigma(lam)
    # Eq. (56) normalisation int phi^2 dm = m1 and orthogonality: quadrature vs identity,
    # the composite Gauss rule is exact to round-off (1e-12 leaves 1000x margin)
    assert np.allclose(m.e_hat, np.eye(mu), atol=1e-12)
    # Eq. (57) b_i / m1 = 2 sigma_i / lambda_i, Eq. (58) g_i / (m1 L) = 2 / lambda_i^2
    assert np.allclose(m.b_hat, 2 * s / lam, rtol=1e-12, atol=1e-14)
    assert np.allclose(m.g_hat, 2 / lam**2, rtol=1e-12, atol=1e-14)
    # phi(L) = +-2 alternating (exact: the free-end value of the normalised shape)
    assert np.allclose(m.phi_tip, 2.0 * (-1.0) ** np.arange(mu), atol=1e-12)
    # clamped root: phi(0) = phi'(0) = 0, and the free end is moment and shear free
    one, zero = np.ones(1), np.zeros(1)
    for lv in lam:
        assert abs(mode_shape(lv, zero, 0)[0]) < 1e-14
        assert abs(mode_shape(lv, zero, 1)[0]) < 1e-14
        assert abs(mode_shape(lv, one, 2)[0]) < 1e-9  # cancellation of O(e^lambda) terms
        assert abs(mode_shape(lv, one, 3)[0]) < 1e-9


def test_phi_matches_mode_shape_and_derivative_by_differences() -> None:
    L = 18.288
    m = cantilever_modes(2, L)
    x = np.linspace(0.5, L - 0.5, 7)
    h = 1e-4
    fd = (m.phi(x + h) - m.phi(x - h)) / (2 * h)
    # central difference error ~ h^2 phi''' / 6 ~ 1e-10 per m; 1e-7 leaves margin for round-off
    assert np.allclose(fd, m.phi(x, 1), atol=1e-7)
    with pytest.raises(ValueError, match="x_m"):
        m.phi(np.array([L * 1.01]))


def test_axial_geometric_stiffness_by_parts() -> None:
    """int (1 - x/L) phi_i' phi_j' dx is symmetric positive definite; mode-1 value check."""
    L = 18.288
    m = cantilever_modes(3, L)
    kg = m.kg_axial
    assert np.allclose(kg, kg.T, atol=1e-13)
    assert np.all(np.linalg.eigvalsh(kg) > 0)
    # the 6/5 tip-load form overstates first-mode softening about threefold (physics notes)
    assert 2.0 < m.kg_tip[0, 0] / kg[0, 0] < 4.0


def test_cantilever_frequencies_paper_high_flex(high_flex) -> None:
    # f_i = lambda_i^2 / (2 pi) sqrt(EI / (m1 L^3)) = 0.6129, 3.8408 Hz (erratum 8); the table
    # gives 4 decimals, so 5e-5 Hz
    p = ix.pack(high_flex, PAPER)
    f = natural_hz(p, 0.0)
    assert f == pytest.approx([0.6129, 3.8408], abs=5e-5)
    b = high_flex.body
    lam = cantilever_roots(2)
    closed = lam**2 / (2 * np.pi) * np.sqrt(b.bending_stiffness_Nm2 / (b.mass_kg * b.length_m**3))
    assert np.allclose(f, closed, rtol=1e-13)  # same formula, round-off only
    # ratio 6.27 (the stated 1.05 and 6.6 Hz have the same ratio)
    assert f[1] / f[0] == pytest.approx(6.6 / 1.05, rel=3e-3)


def test_unit_factors() -> None:
    # exact definitions; derived factors to the 8-9 digits quoted in the physics notes
    assert units.LBF == pytest.approx(4.4482216152605, rel=1e-15)
    assert units.SLUG == pytest.approx(14.5939029, abs=5e-8)
    assert units.SLUG_FT2 == pytest.approx(1.3558179, abs=5e-8)
    # 1 lbf ft^2 = 4.4482216152605 N x 0.09290304 m^2 = 0.41325331 N m^2.  The physics notes
    # print 0.4132546, a typo (it would make EI 3 ppm too large); the YAML uses the exact value.
    assert units.LBF_FT2 == pytest.approx(0.41325331, abs=5e-9)
    assert units.LBF_FT2 == pytest.approx(units.LBF * 0.3048**2, rel=1e-15)
    assert units.G0_FPS2 == pytest.approx(32.174, abs=5e-4)


def test_paper_data_in_si(high_flex) -> None:
    v = high_flex
    # the YAML holds the paper's imperial data converted exactly: 1e-12 relative
    assert v.body.mass_kg == pytest.approx(4400 * units.SLUG, rel=1e-12)
    assert v.body.length_m == pytest.approx(60 * units.FT, rel=1e-12)
    assert v.body.bending_stiffness_Nm2 == pytest.approx(1.14e9 * units.LBF_FT2, rel=1e-12)
    assert v.nozzle.mass_kg == pytest.approx(90 * units.SLUG, rel=1e-12)
    assert v.nozzle.inertia_about_gimbal_kgm2 == pytest.approx(200 * units.SLUG_FT2, rel=1e-12)
    assert v.propulsion.mass_flow_kgps == pytest.approx(39 * units.SLUG, rel=1e-12)


def test_thrust_weight_and_mass(high_flex) -> None:
    v = high_flex
    # T = |mdot| Isp g0 = 39 slug/s x 267 s x g0: 1.4903 MN = 335,028 lbf (table: 5e-5 MN, 1 lbf)
    assert v.thrust_N == pytest.approx(1.4903e6, abs=50.0)
    assert v.thrust_N / units.LBF == pytest.approx(335028, abs=1.0)
    # T/W at lift-off with m1 + m2 = 4490 slug: 39 * 267 / 4490 = 2.3192 (g0 = g)
    assert v.thrust_to_weight == pytest.approx(39 * 267 / 4490, rel=1e-12)
    assert v.exhaust_velocity_mps == pytest.approx(-267 * 9.80665, rel=1e-15)
    assert v.liftoff_mass_kg == pytest.approx(4490 * units.SLUG, rel=1e-12)
    # m1(t) = m1(0) - |mdot| t, clamped to [0, t_burn]
    assert v.body_mass_kg(10.0) == pytest.approx((4400 - 390) * units.SLUG, rel=1e-12)
    assert v.body_mass_kg(-1.0) == v.body.mass_kg
    assert v.body_mass_kg(100.0) == pytest.approx((4400 - 2730) * units.SLUG, rel=1e-12)
