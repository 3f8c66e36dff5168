"""The 3-D model restricted to the pitch plane reproduces the planar model (kernel, simulate).

Driven by the closed-form cantilever modal data (modes.source = cantilever), the 3-D kernel
sees exactly the planar kernel's modal integrals, so with the same RK4 step layout the
trajectories agree to round-off; with DOP853 to the integration tolerance.  The uniform FE
beam (24 elements) is close to it, limited by the O(h^2) FE error.
"""

from __future__ import annotations

import numpy as np
import pytest
from pitch_plane import to3d

from flexrocket_env.config import load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.kernel3d import rhs3d
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.params import PAPER, PHYSICAL
from flexrocket_env.dynamics.simulate import CSV_COLUMNS, simulate
from flexrocket_env.dynamics.simulate3d import CSV_COLUMNS_3D, simulate3d

COLS = (
    "x_m",
    "y_m",
    "theta1_rad",
    "theta2_rad",
    "u1_mps",
    "u2_mps",
    "theta1_rate_radps",
    "q1_m",
    "q2_m",
    "tip_defl_m",
    "mid_defl_m",
    "alpha_rad",
    "qbar_Pa",
    "mass1_kg",
    "f1_nat_hz",
    "f1_eff_hz",
    "gimbal_torque_Nm",
    "root_moment_Nm",
)
OUT_OF_PLANE = (
    "z_m",
    "yaw_rad",
    "roll_rad",
    "u3_mps",
    "omega1_radps",
    "omega2_radps",
    "yaw_gimbal_rad",
    "tip_defl_z_m",
    "q1_yaw_m",
    "q2_yaw_m",
)


@pytest.fixture(scope="module")
def v3c():
    return load_vehicle3d("paper_high_flex_3d", {"modes.source": "cantilever"})


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


@pytest.mark.parametrize("opts", [PAPER, PHYSICAL], ids=["paper", "physical"])
@pytest.mark.parametrize("mode", [ix.MODE_ACCEL, ix.MODE_TORQUE], ids=["accel", "torque"])
def test_kernel_in_plane_equals_planar_kernel(v3c, opts, mode) -> None:
    rng = np.random.default_rng(7)
    p2, p3 = ix.pack(v3c.planar_equivalent(), opts), lx.pack3d(v3c, opts)
    src = modal_source(v3c, opts)
    worst = 0.0
    for _ in range(5):
        y2 = np.zeros(ix.state_size(2))
        y2[:8] = rng.normal(size=8) * [50, 500, 0.5, 100, 10, 0.1, 0.03, 0.05]
        y2[ix.U1] += 150.0
        y2[8:] = rng.normal(size=4) * [0.05, 0.02, 0.2, 0.1]
        t, u, wind = float(rng.uniform(0, 70)), float(rng.normal() * 2), 7.0
        d2 = np.empty_like(y2)
        tau2 = rhs(t, y2, p2, mode, u, wind, d2)
        y3 = to3d(y2, 2)
        d3, tau3 = np.empty_like(y3), np.empty(2)
        rhs3d(t, y3, p3, src.flat(t), mode, np.array([0.0, u]), np.array([wind, 0, 0]), d3, tau3)
        worst = max(
            worst,
            _rel(
                d3[[0, 1, 7, 8, 12, 14, 16, 17, 18, 21, 22]],
                d2[[0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11]],
            ),
        )
        assert tau3[1] == pytest.approx(tau2, rel=1e-11, abs=1e-9)
        assert np.all(d3[[2, 9, 10, 11, 13, 15, 19, 20, 23, 24]] == 0.0)  # nothing leaves the plane
    print(f"\nin-plane kernel vs planar kernel ({opts.name}, mode {mode}): max rel {worst:.1e}")
    assert worst < 1e-11


@pytest.mark.parametrize("opts", [PAPER, PHYSICAL], ids=["paper", "physical"])
def test_simulate_in_plane_equals_planar_simulate(v3c, opts) -> None:
    """Paper gimbal (Eqs. 69-70) across the t = 10 s kink, 3 m/s wind, 12 s."""
    pv = v3c.planar_equivalent()
    for integ, tol in (("rk4", 1e-10), ("reference", 1e-6)):
        kw = dict(t_end=12.0, dt=2e-3, integrator=integ, output_dt=0.05)
        a = simulate(pv, opts, "paper", wind_mps=3.0, **kw)
        b = simulate3d(v3c, opts, "paper", wind_mps=(3.0, 0.0, 0.0), **kw)
        errs = {k: _rel(b[k], a[k]) for k in COLS}
        worst = max(errs, key=errs.get)
        print(
            f"\n{opts.name} {integ}: worst column {worst} rel {errs[worst]:.1e}; "
            f"x {errs['x_m']:.1e} q1 {errs['q1_m']:.1e} torque {errs['gimbal_torque_Nm']:.1e}"
        )
        assert errs[worst] < tol, worst
        for k in OUT_OF_PLANE:
            assert np.all(b[k] == 0.0), k


def test_uniform_fe_beam_is_close_to_cantilever_model(v3c) -> None:
    """The FE beam's modes against the cantilever's, not one code path against another: both
    flights on the fast path (equal to the verification path to 1e-10 for these linear-in-time
    modal data, tests/test_simulate3d_fast.py; 1e8 below the tolerances here)."""
    v3 = load_vehicle3d("paper_high_flex_3d")  # 24 elements, FE modes
    kw = dict(t_end=5.0, dt=2e-3, integrator="rk4", output_dt=0.05, fast=True)
    a = simulate3d(v3c, PAPER, "paper", **kw)
    b = simulate3d(v3, PAPER, "paper", **kw)
    e_pitch = _rel(b["theta1_rad"] - np.pi / 2, a["theta1_rad"] - np.pi / 2)
    e_tip = _rel(b["tip_defl_m"], a["tip_defl_m"])
    print(f"\nFE(24) vs cantilever, 5 s paper run: pitch {e_pitch:.1e}, tip {e_tip:.1e}")
    assert e_pitch < 2e-2 and e_tip < 5e-2


def test_csv_has_planar_columns_first(v3c, tmp_path) -> None:
    tr = simulate3d(v3c, PAPER, "paper", t_end=0.2, dt=5e-3)
    path = tr.to_csv(tmp_path / "run3d.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[: len(CSV_COLUMNS)] == list(CSV_COLUMNS)
    assert header[len(CSV_COLUMNS) : len(CSV_COLUMNS) + len(CSV_COLUMNS_3D)] == list(CSV_COLUMNS_3D)
    assert "q1_yaw_m" in header and "f1_yaw_nat_hz" in header
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (tr.t.size, len(header))
