"""The mode-basis protocol: cantilever, FE and tabulated bases answer the same questions, the
planar kernel packed from any of them flies the same rocket to the discretisation error, and
the time variations compose with each 3-D basis family."""

from __future__ import annotations

import numpy as np
import pytest
from protocol_check import follows

from flexrocket_env.config import load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.basis import (
    ModeBasis,
    TimeVariation,
    cantilever_basis,
    check_mass_orthonormal,
    fe_plane_basis,
    planar_basis,
    tabulated_basis,
)
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.modes import cantilever_roots
from flexrocket_env.dynamics.params import PAPER, PHYSICAL
from flexrocket_env.dynamics.simulate import simulate
from flexrocket_env.records import PARAMS

L, EI = 18.288, 471108774.14260834
QUESTIONS = (
    "stiffness",
    "b_hat",
    "g_hat",
    "e_hat",
    "phi_tip",
    "phi_mid",
    "curv_root",
    "kg_tip",
    "kg_axial",
    "root_moment_per_stiffness",
)


def _rel(a: ModeBasis, b: ModeBasis, name: str) -> float:
    x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
    assert x.shape == y.shape, name
    return float(np.abs(x - y).max() / np.abs(y).max())


def _tabulated(n_stations: int, n: int = 3) -> ModeBasis:
    x = np.linspace(0.0, L, n_stations)
    return tabulated_basis(x, cantilever_basis(n, L, EI).phi(x), EI)


def test_every_implementation_satisfies_the_protocol() -> None:
    for b in (cantilever_basis(3, L, EI), fe_plane_basis(3, L, EI, n_elements=24), _tabulated(21)):
        assert isinstance(b, ModeBasis) and follows(b, ModeBasis) == []  # names and parameters
        assert b.n == 3 and b.length_m == pytest.approx(L, rel=1e-15)
        x = np.array([[0.0, 0.3 * L], [0.7 * L, L]])
        for deriv in (0, 1, 2):
            assert b.phi(x, deriv).shape == (2, 2, 3)
            assert b.phi(0.5 * L, deriv).shape == (3,)
        assert np.abs(b.phi(0.0)).max() < 1e-12  # clamped at O
        with pytest.raises(ValueError, match="x_m"):
            b.phi(1.01 * L)


def test_cantilever_basis_is_the_closed_form() -> None:
    b = cantilever_basis(3, L, EI)
    lam = cantilever_roots(3)
    assert np.allclose(b.stiffness, lam**4 * EI / L**3, rtol=1e-14)
    # EI phi''(0) = k * root_moment_per_stiffness: the root moment of the modal coordinates
    assert np.allclose(b.stiffness * b.root_moment_per_stiffness, EI * b.phi(0.0, 2), rtol=1e-13)


def test_fe_basis_converges_to_the_cantilever_basis_at_second_order() -> None:
    """Every protocol answer of the FE uniform beam converges to the closed form, O(h^2)."""
    cb = cantilever_basis(3, L, EI)
    errs = {
        n: {k: _rel(fe_plane_basis(3, L, EI, n_elements=n), cb, k) for k in QUESTIONS}
        for n in (24, 48, 96)
    }
    for k in QUESTIONS:
        if k == "e_hat":  # the FE modes are mass-orthonormal exactly
            assert errs[96][k] < 1e-13
            continue
        rate = np.log2(errs[48][k] / errs[96][k])
        assert rate == pytest.approx(2.0, abs=0.15), k
        assert errs[96][k] < 2e-3, k


def test_tabulated_basis_converges_to_the_sampled_basis_at_fourth_order() -> None:
    cb = cantilever_basis(3, L, EI)
    e41 = {k: _rel(_tabulated(41), cb, k) for k in QUESTIONS}
    e81 = {k: _rel(_tabulated(81), cb, k) for k in QUESTIONS}
    for k in ("stiffness", "b_hat", "e_hat", "curv_root", "kg_axial"):
        assert np.log2(e41[k] / e81[k]) > 3.5, k
    assert max(e81.values()) < 1e-6


def test_tabulated_basis_rejects_bad_tables_naming_the_argument() -> None:
    x = np.linspace(0.0, L, 21)
    shapes = cantilever_basis(2, L, EI).phi(x)
    with pytest.raises(ValueError, match="shapes: must vanish at O"):
        tabulated_basis(x, shapes + 1.0, EI)
    with pytest.raises(ValueError, match=r"shapes: the modes must be mass-orthonormal.*allowed"):
        tabulated_basis(x, 1.1 * shapes, EI)
    with pytest.raises(ValueError, match="stations_m"):
        tabulated_basis(x[::-1], shapes, EI)
    with pytest.raises(ValueError, match=r"shapes: need shape \(21, n_modes\)"):
        tabulated_basis(x, shapes[:-1], EI)
    with pytest.raises(ValueError, match="ei_Nm2"):
        tabulated_basis(x, shapes, 0.0)
    with pytest.raises(ValueError, match="basis: the modes must be mass-orthonormal"):
        check_mass_orthonormal(tabulated_basis(x, shapes, EI), rtol=1e-12)


def test_planar_pack_from_fe_or_tabulated_basis_agrees_with_the_cantilever_pack(high_flex) -> None:
    mu = high_flex.body.n_modes
    o = ix.offsets(mu)
    for options in (PAPER, PHYSICAL):
        pc = ix.pack(high_flex, options)
        assert np.array_equal(pc, ix.pack(high_flex, options, basis=planar_basis(high_flex.body)))
        for basis, tol in (
            (fe_plane_basis(mu, L, EI, n_elements=96), 2e-3),
            (_tabulated(81, mu), 1e-6),
        ):
            pb = ix.pack(high_flex, options, basis=basis)
            n0 = PARAMS.at.stiffness_Npm  # the scalars (before the modal blocks)
            assert np.array_equal(pb[:n0], pc[:n0])  # the scalars do not see the basis
            for name, s in o.items():
                a, b = pb[s], pc[s]
                scale = max(np.abs(b).max(), 1e-300)
                assert np.abs(a - b).max() <= tol * scale, name
    with pytest.raises(ValueError, match="basis: needs body.n_modes=2"):
        ix.pack(high_flex, PAPER, basis=cantilever_basis(3, L, EI))


def test_flight_with_fe_basis_converges_to_cantilever_flight(high_flex) -> None:
    """The planar model flown with the FE basis converges to the closed-form flight as the
    mesh is refined (the root moment, from curvatures, is the slowest)."""
    ref = simulate(high_flex, "physical", "paper", t_end=4.0)
    cols = ("theta1_rad", "q1_m", "q2_m", "tip_defl_m", "root_moment_Nm", "bending_moment_mid_Nm")
    err = {}
    for n in (96, 384):
        basis = fe_plane_basis(2, L, EI, n_elements=n)
        fe = simulate(high_flex, "physical", "paper", t_end=4.0, dt=ref.meta["dt_s"], basis=basis)
        err[n] = {c: np.abs(fe[c] - ref[c]).max() / np.abs(ref[c]).max() for c in cols}
    for c in cols:
        assert 0 < err[96][c] < 1e-2, c
        assert err[384][c] < err[96][c] / 3, c


def test_time_variation_validates_its_fields() -> None:
    with pytest.raises(ValueError, match=r"time_variation: must be one of \['frozen'"):
        TimeVariation("sometimes")
    with pytest.raises(ValueError, match=r"table_size: allowed \[2, 200\]"):
        TimeVariation("interpolate", 1)
    assert TimeVariation("resolve").burn_fractions(0.9).size == 0
    assert np.allclose(TimeVariation("interpolate", 4).burn_fractions(0.9), [0, 0.3, 0.6, 0.9])


@pytest.mark.parametrize("variation", ["frozen", "resolve", "interpolate"])
def test_time_variations_compose_with_each_basis_family(variation: str) -> None:
    """On the uniform beam (uniform loss) every time variation of either basis keeps the
    lift-off shapes: the cantilever family exactly, the FE family to round-off; and the FE
    family agrees with the closed forms to its discretisation error."""
    v = load_vehicle3d("paper_high_flex_3d", {"beam.n_elements": 48})
    cant = modal_source(v, PHYSICAL, basis="cantilever", time_variation=variation)
    fe = modal_source(v, PHYSICAL, basis="fe", time_variation=variation, table_size=3)
    fe_frozen = modal_source(v, PHYSICAL, basis="fe", time_variation="frozen")
    cant_frozen = modal_source(v, PHYSICAL, method="cantilever")
    assert cant.method == "cantilever" and fe.method == variation
    assert cant.n_solves == 0
    for t in (0.0, 17.3, v.propulsion.burn_time_s):
        assert np.array_equal(cant.flat(t), cant_frozen.flat(t))
        f, f0 = fe.flat(t), fe_frozen.flat(t)
        assert np.abs(f - f0).max() < 1e-9 * np.abs(f0).max()
        for pl in (0, 1):
            b_fe, b_c = fe.bases_at(t)[pl], cant.bases_at(t)[pl]
            assert follows(b_fe, ModeBasis) == [] and follows(b_c, ModeBasis) == []
            for k in ("b_hat", "g_hat", "phi_tip", "phi_mid"):
                assert _rel(b_fe, b_c, k) < 5e-3, (k, pl)
        s_fe, s_c = fe.station(t, 0.4 * v.beam.length_m), cant.station(t, 0.4 * v.beam.length_m)
        assert s_fe.shape == s_c.shape == (3, v.n_modes_total)
        assert np.abs(s_fe - s_c).max() < 5e-3 * np.abs(s_c).max()
    expected = {"frozen": 1, "interpolate": 3}.get(variation)
    if expected is not None:
        assert fe.n_solves == expected


def test_modal_source_rejects_unknown_choices_and_mixed_arguments() -> None:
    v = load_vehicle3d("paper_high_flex_3d")
    with pytest.raises(ValueError, match=r"basis: must be one of \['fe', 'cantilever'\]"):
        modal_source(v, PAPER, basis="spline")
    with pytest.raises(ValueError, match="time_variation: must be one of"):
        modal_source(v, PAPER, time_variation="never")
    with pytest.raises(ValueError, match="method: give either"):
        modal_source(v, PAPER, method="frozen", basis="fe")
    with pytest.raises(ValueError, match="basis: 'cantilever' needs a uniform beam"):
        modal_source(load_vehicle3d("tank_aft_heavy_3d"), PAPER, basis="cantilever")
