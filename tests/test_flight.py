"""Flights: rocket equation, torque round trip, rigid limit, frequencies, and the CLIs."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml
from scipy.interpolate import CubicSpline

from flexrocket_env import cli
from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.frequencies import effective_hz, free_flight_hz, natural_hz
from flexrocket_env.dynamics.params import PAPER, PHYSICAL, Vehicle, model_options
from flexrocket_env.dynamics.simulate import (
    CSV_COLUMNS,
    TorqueGimbal,
    angle_gimbal,
    simulate,
)


def _rocket_equation(v: Vehicle, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """v(t) = c ln(m0/m) - g t and its integral, m0 = m1 + m2 (the nozzle is not burned)."""
    c = v.propulsion.isp_s * v.g0_mps2
    k = v.propulsion.mass_flow_kgps
    m0 = v.liftoff_mass_kg
    m = m0 - k * t
    g = v.gravity_mps2
    vel = c * np.log(m0 / m) - g * t
    h = c * (t - (m / k) * np.log(m0 / m)) - 0.5 * g * t * t
    return vel, h


@pytest.mark.parametrize("name", ["paper_rigid", "paper_high_flex"])
@pytest.mark.parametrize("integrator", ["rk4", "reference"])
def test_rocket_equation(name: str, integrator: str) -> None:
    v = load_vehicle(name)
    opts = model_options("paper", aero="off")
    tr = simulate(v, opts, "zero", t_end=70.0, output_dt=0.5, integrator=integrator)
    vel, h = _rocket_equation(v, tr.t)
    # The vertical flight has thrust only along x1 and no lateral load: RK4 integrates
    # T/m(t) - g (a function of t alone) with O(h^4) error, measured 2e-15 relative (the
    # burnout fix in simulate.py: before it the last step saw T = 0 at t = 70 s, 5.5e-5);
    # DOP853 at rtol 1e-11: measured 2e-12.  1e-10 relative separates both from any O(h) bug.
    assert np.max(np.abs(tr["u1_mps"] - vel)) / vel[-1] < 1e-10
    assert np.max(np.abs(tr["y_m"] - h)) / h[-1] < 1e-10
    assert vel[-1] == pytest.approx(1765.745, abs=1e-3)  # m/s at burnout
    assert np.max(np.abs(tr["x_m"])) < 1e-6 and np.max(np.abs(tr["q1_m"])) < 1e-6


def test_torque_round_trip(high_flex: Vehicle) -> None:
    """A torque-driven run fed the torque of a prescribed-angle run recovers the angle."""
    A, w = 0.02, 2 * np.pi / 8.0
    g = angle_gimbal(
        lambda t: A * np.sin(w * np.asarray(t)),
        lambda t: A * w * np.cos(w * np.asarray(t)),
        lambda t: -A * w * w * np.sin(w * np.asarray(t)),
    )
    dt_out = 0.005
    pr = simulate(high_flex, PAPER, g, t_end=10.0, output_dt=dt_out, integrator="reference")
    spline = CubicSpline(pr.t, pr["gimbal_torque_Nm"])
    y0 = ix.initial_state(2, theta2_rate=A * w)  # matching theta2 rate at t = 0
    tq = simulate(
        high_flex, PAPER, TorqueGimbal(spline), t_end=10.0, output_dt=dt_out,
        integrator="reference", y0=y0,
    )  # fmt: skip
    err = np.max(np.abs(tq["theta2_rad"] - pr["theta2_rad"]))
    # The only error source is the cubic spline of the sampled torque, O(dt^4 tau''''); tau
    # carries the 0.6 and 3.8 Hz bending modes, so at 5 ms the measured error is 5.3e-7 rad
    # (2.7e-5 of the 0.02 rad amplitude; 4.8e-5 rad at 10 ms, 1.6e-3 at 20 ms).  The free
    # nozzle integrates torque errors twice, so the tolerance is 4x the measured value.
    assert err < 2e-6, err
    assert np.max(np.abs(tq["theta1_rad"] - pr["theta1_rad"])) < 2e-6
    # the torque returned in torque mode is the input itself
    assert np.allclose(tq["gimbal_torque_Nm"], spline(tq.t), rtol=1e-12, atol=1e-9)
    # The physical thrust path makes the torque-free nozzle a follower-force instability
    # (thrust along x2 through O): there the same round trip diverges within 3 s.  Not a test
    # failure, a property of the model; documented here so nobody tries to tighten it.


def test_rigid_limit(rigid: Vehicle, high_flex: Vehicle) -> None:
    """As EI grows the flexible trajectory approaches the rigid one, the error ~ 1/EI."""
    t_end = 20.0
    ref = simulate(rigid, PAPER, "paper", t_end=t_end, output_dt=0.1, dt=1e-3)
    ei = high_flex.body.bending_stiffness_Nm2
    errs = []
    for factor in (10.0, 100.0, 1000.0):
        v = load_vehicle("paper_high_flex", {"body.bending_stiffness_Nm2": ei * factor})
        tr = simulate(v, PAPER, "paper", t_end=t_end, output_dt=0.1)
        errs.append([np.max(np.abs(tr[k] - ref[k])) for k in ("x_m", "y_m", "theta1_rad")])
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    # Quasi-static deflection and its effect on the trajectory are O(1/EI); the O(1/EI^2)
    # remainder makes the first ratio 10.4, the second 10.03 (measured).  [8.5, 12] rejects
    # a 1/sqrt(EI) (3.2) or 1/EI^2 (100) law.
    assert np.all((ratios > 8.5) & (ratios < 12.0)), ratios
    assert errs[-1, 0] < 0.1 and errs[-1, 2] < 1e-4  # 6.6 cm and 3.3e-5 rad at EI x 1000


def test_frequencies_soften_under_thrust_and_rise_with_mass_loss(high_flex: Vehicle) -> None:
    for opts in (PAPER, PHYSICAL):
        p = ix.pack(high_flex, opts)
        t = np.array([0.0, 20.0, 40.0, 69.0])
        nat = np.array([natural_hz(p, ti) for ti in t])
        eff = np.array([effective_hz(p, ti) for ti in t])
        # mass loss: w_i^2 = k_i / m1(t) exactly (physics notes item 9)
        m1 = np.array([high_flex.body_mass_kg(ti) for ti in t])
        assert np.allclose(nat[:, 0] / nat[0, 0], np.sqrt(m1[0] / m1), rtol=1e-13)
        assert np.all(np.diff(nat[:, 0]) > 0)
        # thrust softens: effective below natural during the burn, equal after burnout
        assert np.all(eff[:, 0] < nat[:, 0])
        assert np.allclose(effective_hz(p, 75.0), natural_hz(p, 75.0), rtol=1e-13)
    # the tip-load form overstates first-mode softening (physics notes): compare the drops
    drop = {}
    for opts in (PAPER, PHYSICAL):
        p = ix.pack(high_flex, opts)
        drop[opts.name] = 1 - effective_hz(p, 0.0)[0] / natural_hz(p, 0.0)[0]
    assert drop["paper"] > 2 * drop["physical"] > 0
    # free-flight frequencies lie far above the clamped ones
    p = ix.pack(high_flex, PAPER)
    assert np.all(free_flight_hz(p, 0.0) > 2 * natural_hz(p, 0.0))


def test_cli_simulate_writes_csv(tmp_path, capsys) -> None:
    out = tmp_path / "flight.csv"
    rc = cli.main(
        ["simulate", "--t-end", "2", "--output-dt", "0.1", "--set", "body.n_modes=3",
         "--out", str(out)]
    )  # fmt: skip
    assert rc == 0
    assert "wrote" in capsys.readouterr().out
    with out.open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert tuple(header[: len(CSV_COLUMNS)]) == CSV_COLUMNS
    assert "q3_m" in header
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (21, len(header))
    col = {n: data[:, i] for i, n in enumerate(header)}
    assert col["t_s"][-1] == pytest.approx(2.0)
    assert np.all(np.diff(col["y_m"]) >= 0) and col["y_m"][-1] > 10.0  # climbing
    # the resolved config is written beside the CSV, with the override applied
    side = yaml.safe_load(out.with_suffix(".yaml").read_text())
    assert side["vehicle"]["body"]["n_modes"] == 3
    assert side["model"]["name"] == "paper" and side["run"]["frequency_source"] == "from_ei"


def test_cli_unknown_set_key_exits_2(tmp_path, capsys) -> None:
    out = tmp_path / "x.csv"
    rc = cli.main(["simulate", "--t-end", "1", "--set", "body.nmodes=3", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "body.nmodes" in err and "unknown key" in err
    assert not out.exists()
    rc = cli.main(["modes", "--set", "model.gravitty=off"])
    assert rc == 2
    assert "gravitty" in capsys.readouterr().err


def test_cli_modes_json(capsys, high_flex: Vehicle) -> None:
    assert cli.main(["modes", "--json", "--t", "10"]) == 0
    out = json.loads(capsys.readouterr().out)
    p = ix.pack(high_flex, PAPER)
    assert out["natural_hz"] == pytest.approx(natural_hz(p, 10.0).tolist(), rel=1e-14)
    assert out["effective_hz"] == pytest.approx(effective_hz(p, 10.0).tolist(), rel=1e-14)
    assert len(out["free_flight_hz"]) == 2
    assert out["frequency_source"] == "from_ei" and out["vehicle"] == "paper_high_flex"
    assert cli.main(["modes", "--t", "-1"]) == 2
    assert "--t" in capsys.readouterr().err


def test_torque_driven_nozzle_leaves_its_stop_when_the_torque_reverses(high_flex) -> None:
    """The angle stop pushes but never pulls: a reversed torque frees the nozzle at once."""
    lim = 0.02

    def torque(t):
        return np.where(np.asarray(t) < 1.0, 2000.0, -2000.0)

    g = TorqueGimbal(torque, theta2_limit_rad=lim)
    tr = simulate(high_flex, PAPER, g, t_end=1.5, dt=1e-3, output_dt=0.01)
    th2 = tr["theta2_rad"]
    on_stop = (tr.t > 0.5) & (tr.t <= 1.0)
    assert np.all(np.abs(th2) <= lim + 1e-15)  # never through the limit
    # pushed onto the stop and held there most of the time (the oscillating body makes the
    # nozzle chatter on its inelastic stop)
    assert np.mean(th2[on_stop] == lim) > 0.5
    after = (tr.t >= 1.02) & (tr.t <= 1.08)
    assert np.all(th2[after] < lim - 1e-3)  # released inwards within 20 ms
    assert np.all(tr["theta2_rate_radps"][after] < 0)


def test_batched_rk4_equals_the_single_rocket_integrator() -> None:
    """rk4_batch over dispersed rockets = rk4_run of each rocket alone, bit for bit."""
    from flexrocket_env.dynamics.integrators import rk4_batch, rk4_run

    veh = load_vehicle("paper_high_flex")
    p0 = ix.pack(veh, PHYSICAL, theta2_limit_rad=0.1)
    rng = np.random.default_rng(3)
    N, nsub, h = 5, 20, 1e-3
    P = np.tile(p0, (N, 1))
    o = ix.offsets(2)
    P[:, o["K"]] *= rng.uniform(0.8, 1.2, (N, 1))  # EI dispersed per rocket
    Y = np.tile(ix.initial_state(2), (N, 1))
    Y[:, ix.TH2] = rng.uniform(-0.05, 0.05, N)
    U = rng.uniform(-2000.0, 2000.0, N)
    wind = rng.uniform(-5.0, 5.0, N)
    Y0 = Y.copy()
    tau = np.empty(N)
    rk4_batch(2.0, Y, P, ix.MODE_TORQUE, U, wind, h, nsub, tau)
    for r in range(N):
        ys = np.empty((nsub + 1, Y.shape[1]))
        ts = np.empty(nsub + 1)
        ust = np.full((nsub, 3), U[r])
        assert rk4_run(2.0, Y0[r], P[r], ix.MODE_TORQUE, ust, wind[r], h, ys, ts) == nsub
        assert np.array_equal(Y[r], ys[-1])
        assert tau[r] == pytest.approx(ts[:-1].mean(), rel=1e-15)
    assert len({float(y) for y in Y[:, ix.NQ0]}) == N  # the dispersed rockets really differ
