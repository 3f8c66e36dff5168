"""3-D body model: FE beam convergence to the closed forms (Eqs. 54-58), modal integrals,
time-varying modes and the 3-D config validation."""

from __future__ import annotations

import numpy as np
import pytest

from flexrocket_env.config import load_vehicle3d
from flexrocket_env.dynamics import fe_beam as fb
from flexrocket_env.dynamics.modal3d import (
    cantilever_modal_data,
    fe_body,
    fe_modal_data,
    modal_integrals,
    modal_source,
)
from flexrocket_env.dynamics.modes import cantilever_modes, cantilever_roots, sigma
from flexrocket_env.dynamics.params import PAPER, PHYSICAL, ConfigError, model_options

L, M1, EI = 18.288, 64213.17292370799, 471108774.14260834


def _fe_uniform(n: int, n_modes: int = 3):
    mesh = fb.uniform_mesh(L, n, EI)
    ms = fb.lump_distributed(mesh.x, lambda x: np.full_like(x, M1 / L))
    return mesh, ms, fb.plane_modes(mesh, 0, ms, n_modes)


def _errors(n: int) -> dict[str, np.ndarray]:
    """Relative errors of the FE uniform cantilever against Eqs. (54)-(58)."""
    lam = cantilever_roots(3)
    mesh, ms, pm = _fe_uniform(n)
    f_exact = lam**2 / (2 * np.pi) * np.sqrt(EI / (M1 * L**3))
    cm = cantilever_modes(3, L)
    nt, _ = fb.axial_load_per_unit_force(ms, M1)  # N = T (1 - x/L) when m_tot = m1
    kg = fb.modal_geometric_stiffness(mesh, nt, pm) * L
    return {
        "frequency": np.sqrt(pm.omega2) / (2 * np.pi) / f_exact - 1,
        "b (Eq. 57)": (ms @ pm.w) / (2 * M1 * sigma(lam) / lam) - 1,
        "g (Eq. 58)": ((ms * mesh.x) @ pm.w) / (2 * M1 * L / lam**2) - 1,
        "phi(L) = +-2": pm.w[-1] / np.array([2.0, -2.0, 2.0]) - 1,
        "Kg axial": np.diag(kg) / np.diag(cm.kg_axial) - 1,
    }


def test_fe_uniform_beam_converges_to_closed_forms_at_second_order() -> None:
    meshes = (6, 12, 24, 48, 96)
    errs = [_errors(n) for n in meshes]
    print("\nFE uniform cantilever vs Eqs. 54-58: max relative error over modes 1-3")
    print("  n_el " + " ".join(f"{k:>14s}" for k in errs[0]))
    for n, e in zip(meshes, errs):
        print(f"  {n:4d} " + " ".join(f"{np.abs(v).max():14.3e}" for v in e.values()))
    for k in errs[0]:
        rates = [np.log2(np.abs(a[k]).max() / np.abs(b[k]).max()) for a, b in zip(errs, errs[1:])]
        print(f"  observed order {k}: " + ", ".join(f"{r:.2f}" for r in rates))
        assert rates[-1] == pytest.approx(2.0, abs=0.1), k  # lumped mass: O(h^2)
    e = errs[-1]
    assert np.abs(e["frequency"]).max() < 4e-4
    assert np.abs(e["b (Eq. 57)"]).max() < 1e-4
    assert np.abs(e["g (Eq. 58)"]).max() < 2e-4


def test_modes_are_mass_normalised_clamped_and_signed_like_eq54() -> None:
    mesh, ms, pm = _fe_uniform(24)
    assert np.allclose(np.einsum("k,ki,kj->ij", ms, pm.w, pm.w), M1 * np.eye(3), rtol=1e-12)
    assert np.all(pm.w[0] == 0) and np.all(pm.theta[0] == 0)
    assert np.all(fb.hermite_at(mesh, pm, 0.0, deriv=2) > 0)  # root curvature of Eq. 54 > 0


def test_summed_modal_integrals_match_closed_forms_for_fine_mesh() -> None:
    v = load_vehicle3d("paper_high_flex_3d", {"beam.n_elements": 96})
    fe = fe_modal_data(
        fe_body(v), PHYSICAL, fe_body(v).masses(0.0), fe_body(v).solve(fe_body(v).masses(0.0))
    )
    cf = cantilever_modal_data(v, PHYSICAL)
    for name in ("B", "G", "N", "E", "P", "D", "s0", "phi_tip", "phi_mid", "phi_cp"):
        a, b = getattr(fe, name), getattr(cf, name)
        scale = np.abs(b).max()
        assert np.abs(a - b).max() < 2e-3 * scale, name
    assert np.allclose(np.diag(fe.K), np.diag(cf.K), rtol=2e-3)
    assert fe.I0[1, 1] == pytest.approx(cf.I0[1, 1], rel=2e-4)


def test_modal_integrals_by_summation_on_a_random_particle_set() -> None:
    rng = np.random.default_rng(3)
    p, m, phi = rng.normal(size=(7, 3)), rng.uniform(1, 2, 7), rng.normal(size=(7, 3, 3))
    d = modal_integrals(p, m, phi)
    q = rng.normal(size=3) * 0.1
    r = p + phi @ q
    I_exact = sum(mk * (rk @ rk * np.eye(3) - np.outer(rk, rk)) for mk, rk in zip(m, r))
    I_series = d["I0"] + sum(qi * (d["N"][i] + d["N"][i].T) for i, qi in enumerate(q))
    I_series = I_series + np.einsum("i,j,ijac->ac", q, q, d["P"])
    assert np.allclose(I_series, I_exact, rtol=1e-13, atol=1e-13)  # Eq. 27 completed
    G_exact = sum(mk * np.cross(rk[:, None], phik, axis=0) for mk, rk, phik in zip(m, r, phi))
    G_series = d["G"] + np.einsum("j,jia->ai", q, d["D"])
    assert np.allclose(G_series, G_exact, rtol=1e-13, atol=1e-13)


def test_uniform_loss_keeps_shapes_resolve_equals_frozen_equals_scaled() -> None:
    v = load_vehicle3d("paper_high_flex_3d")
    fr = modal_source(v, PAPER, method="frozen")
    rs = modal_source(v, PAPER, method="resolve")
    for t in (0.0, 35.0, 70.0):
        a, b = fr.flat(t), rs.flat(t)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    d0, d1 = fr.data(0.0), fr.data(70.0)
    r = d1.m1 / d0.m1
    assert np.allclose(d1.E, r * d0.E) and np.allclose(d1.K, d0.K)  # k_i fixed (note 9)


def test_tank_burn_moves_mass_centre_and_raises_frequencies() -> None:
    v = load_vehicle3d("tank_aft_heavy_3d")
    src = modal_source(v, PAPER, method="resolve")
    d0, d1 = src.data(0.0), src.data(v.propulsion.burn_time_s)
    assert d1.m1 == pytest.approx(d0.m1 - v.propulsion.propellant_mass_kg)
    assert d1.x_cm != pytest.approx(d0.x_cm, rel=1e-3)
    f0 = np.sqrt(np.diag(d0.K) / np.diag(d0.E))
    f1 = np.sqrt(np.diag(d1.K) / np.diag(d1.E))
    assert np.all(f1 > f0)
    assert np.allclose(d1.E, d1.m1 * np.eye(4), rtol=1e-12)  # re-solved: Eq. 56 holds


def test_interpolated_modes_error_against_resolved() -> None:
    v = load_vehicle3d("tank_aft_heavy_3d")
    rs = modal_source(v, PAPER, method="resolve")
    print("\ninterpolated vs re-solved modes (tank_aft_heavy_3d), worst over 41 times:")
    prev = np.inf
    for n_tab in (3, 5, 9):
        it = modal_source(v, PAPER, method="interpolate", table_size=n_tab)
        ef, eb = 0.0, 0.0
        for t in np.linspace(0, v.propulsion.burn_time_s, 41):
            a, b = it.data(t), rs.data(t)
            fa = np.sqrt(np.linalg.eigvals(np.linalg.solve(a.E, a.K)).real)
            fb_ = np.sqrt(np.diag(b.K) / np.diag(b.E))
            ef = max(ef, np.abs(np.sort(fa) / np.sort(fb_) - 1).max())
            eb = max(eb, np.abs(a.B - b.B).max() / np.abs(b.B).max())
        print(f"  table {n_tab}: frequency {ef:.2e}, b (Eq. 23) {eb:.2e}")
        assert ef < prev
        prev = ef
    assert prev < 1e-4


def test_config_validation_names_field_and_range() -> None:
    with pytest.raises(
        ConfigError, match=r"beam.n_elements: 1 is out of range, allowed \[2, 400\]"
    ):
        load_vehicle3d("paper_high_flex_3d", {"beam.n_elements": 1})
    with pytest.raises(ConfigError, match="nozzle.roll_inertia_kgm2"):
        load_vehicle3d("paper_high_flex_3d", {"nozzle.roll_inertia_kgm2": 0.0})
    with pytest.raises(ConfigError, match="unknown key"):
        load_vehicle3d("paper_high_flex_3d", {"beam.stiffness": 1.0})
    with pytest.raises(ConfigError, match="needs a uniform beam"):
        load_vehicle3d("tank_aft_heavy_3d", {"modes.source": "cantilever"})
    with pytest.raises(ConfigError, match="tank_end_m"):
        load_vehicle3d("tank_aft_heavy_3d", {"beam.tank_end_m": 0.5})
    v = load_vehicle3d("paper_high_flex_3d")
    assert v.beam.is_uniform and v.body_mass_kg == pytest.approx(M1, rel=1e-12)
    assert v.planar_equivalent().thrust_N == pytest.approx(v.thrust_N)
    assert model_options("paper") is PAPER
