"""Time-varying modes: re-solving the eigenproblem vs interpolating a table of frozen
configurations, on the tank vehicle whose mode shapes change as the tank empties.

Prints the trajectory difference and the cost of each (wall time, eigen-solves)."""

from __future__ import annotations

import numpy as np
import pytest

from flexrocket_env.config import load_vehicle3d
from flexrocket_env.dynamics.params import PAPER
from flexrocket_env.dynamics.simulate import angle_gimbal, paper_gimbal
from flexrocket_env.dynamics.simulate3d import gimbal3d_from_planar, simulate3d

COLS = (
    "theta1_rad",
    "yaw_rad",
    "x_m",
    "z_m",
    "tip_defl_m",
    "tip_defl_z_m",
    "q1_m",
    "gimbal_torque_Nm",
    "f1_nat_hz",
)


def _yaw_profile():
    w = 2 * np.pi / 8.0
    return angle_gimbal(
        lambda t: 0.01 * np.sin(w * np.asarray(t)),
        lambda t: 0.01 * w * np.cos(w * np.asarray(t)),
        lambda t: -0.01 * w * w * np.sin(w * np.asarray(t)),
    )


@pytest.mark.slow  # 8 s of re-solved 3-D flight (an eigen-solve per stage): ~35 s idle
def test_resolved_vs_interpolated_modes_trajectory_and_cost() -> None:
    v = load_vehicle3d("tank_aft_heavy_3d")
    g = gimbal3d_from_planar(paper_gimbal(), _yaw_profile())
    kw = dict(t_end=8.0, dt=5e-3, integrator="rk4", output_dt=0.1, wind_mps=(4.0, 0.0, 3.0))
    ref = simulate3d(v, PAPER, g, modes="resolve", **kw)
    rows = []
    for method, n_tab in (
        ("interpolate", 3),
        ("interpolate", 5),
        ("interpolate", 9),
        ("frozen", 1),
    ):
        vv = load_vehicle3d("tank_aft_heavy_3d", {"modes.table_size": max(n_tab, 2)})
        tr = simulate3d(vv, PAPER, g, modes=method, **kw)
        err = {k: np.abs(tr[k] - ref[k]).max() / np.abs(ref[k]).max() for k in COLS}
        rows.append((f"{method}({n_tab})", tr.meta, err))
    print(
        f"\nre-solved modes: {ref.meta['wall_s']:.2f} s wall, {ref.meta['n_eigensolves']} "
        f"eigen-solves, {ref.meta['n_rhs']} rhs calls (8 s, RK4 5 ms)"
    )
    print("  method           wall_s  solves  " + " ".join(f"{k:>16s}" for k in COLS))
    for name, meta, err in rows:
        print(
            f"  {name:15s} {meta['wall_s']:7.2f} {meta['n_eigensolves']:7d}  "
            + " ".join(f"{err[k]:16.2e}" for k in COLS)
        )
    e = {name: err for name, _, err in rows}
    # interpolation converges toward re-solving as the table grows; frozen shapes are worse
    assert e["interpolate(9)"]["tip_defl_m"] < e["interpolate(3)"]["tip_defl_m"]
    assert e["interpolate(5)"]["theta1_rad"] < 1e-3
    assert e["frozen(1)"]["f1_nat_hz"] > e["interpolate(3)"]["f1_nat_hz"]
    # the cost: the interpolated run solves the eigenproblem only for its table rows, the
    # re-solved one at every stage time (wall-clock figures: ``flexrocket bench``, which
    # prints the cost ratio of a modal update; a timed assertion would fail under load)
    assert rows[1][1]["n_eigensolves"] == 5 and rows[3][1]["n_eigensolves"] <= 2
    assert ref.meta["n_eigensolves"] >= ref.meta["n_rhs"] // 4 > 100


def test_modal_update_counts() -> None:
    """One modal-data evaluation at a new time: re-solving runs one eigen-solve per new
    time, interpolating and freezing none after their tables (the wall-clock cost of each is
    a benchmark: ``flexrocket bench`` prints it and the ratio)."""
    from flexrocket_env.dynamics.modal3d import modal_source

    v = load_vehicle3d("tank_aft_heavy_3d")
    ts = np.linspace(0.0, 60.0, 21)
    solves = {}
    for method in ("resolve", "interpolate", "frozen"):
        src = modal_source(v, PAPER, method=method)
        before = src.n_solves
        for t in ts:
            src.flat(float(t))
        solves[method] = src.n_solves - before
    assert solves == {"resolve": ts.size, "interpolate": 0, "frozen": 0}, solves
