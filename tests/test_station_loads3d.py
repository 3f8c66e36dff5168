"""Station loads of the 3-D step kernel (FlexRocket3D-v1): the JIT force summation against the
offline per-station sum, the hinge torques at O in both planes, the env's per-step maximum
against an offline replay, the pitch-plane flight against the planar v1 loads, convergence in
the stations and the modes, the stop lock, the dispersed IMU station, the deformed-axis
accelerometer and the v1 env's contracts."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from pitch_plane import to3d

import flexrocket_env  # noqa: F401  (registers the envs)
from agents.controllers.registry import make_controller
from flexrocket_env import ENV_ID_3D, ENV_ID_3D_V1
from flexrocket_env.config import load_vehicle, load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.basis import planar_basis
from flexrocket_env.dynamics.gimbal_stop3d import MODE_TORQUE_STOP, rhs3d_stop
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.kernel3d import rhs3d, work3d
from flexrocket_env.dynamics.kinematics3d import gimbal_dcm
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.params import PAPER, PHYSICAL, ConfigError, model_options
from flexrocket_env.dynamics.section_loads import N_STATIONS, station_moments, station_table
from flexrocket_env.dynamics.section_loads3d import (
    bending_moments3d,
    load_particles,
    load_tables3d,
    station_moments3d,
)
from flexrocket_env.envs import _kernels as K
from flexrocket_env.envs import _kernels3d as K3
from flexrocket_env.models import SPATIAL
from flexrocket_env.records import EPISODE_3D_V1, SENSORS_3D

OPTION_SETS = {
    "paper": PAPER,
    "physical": PHYSICAL,
    "physical+jet": model_options("physical", jet_damping=True),
}


def _random_state(rng: np.random.Generator, mu: int) -> np.ndarray:
    y = lx.initial_state(
        mu, pitch=rng.uniform(0.6, 1.5), yaw=rng.normal(0, 0.1), roll=rng.normal(0, 0.2)
    )
    y[lx.POS + 1] = rng.uniform(0, 2e4)
    y[lx.VEL : lx.VEL + 3] = [rng.uniform(50, 600), rng.normal(0, 10), rng.normal(0, 10)]
    y[lx.OMG : lx.OMG + 3] = rng.normal(0, 0.1, 3)
    y[lx.GYAW], y[lx.GPITCH] = rng.normal(0, 0.05, 2)
    y[lx.GYAWD], y[lx.GPITCHD] = rng.normal(0, 0.1, 2)
    y[lx.NQ0 :] = rng.normal(0, 0.02, 2 * mu)
    return y


def _offline(src, t, y, dy, p, md, wind, x, sph=None):
    """The NumPy reference at time t: particles and station shapes straight from the source
    (``sph``: the station shapes, if already evaluated)."""
    if sph is None:
        sph = np.stack([src.station(t, float(s)) for s in x])
    return bending_moments3d(t, y, dy, p, md, wind, load_particles(src, t, x), x, sph)


@pytest.mark.parametrize("vehicle", ["paper_high_flex_3d", "tank_aft_heavy_3d"])
@pytest.mark.parametrize("opt", sorted(OPTION_SETS))
@pytest.mark.parametrize("mode", [lx.MODE_ACCEL, lx.MODE_TORQUE])
def test_jit_moments_equal_the_offline_sum_and_the_hinge_torques(vehicle, opt, mode) -> None:
    """The running sums of the step kernel and the direct per-station sum of the NumPy
    reference agree to round-off (1e-12 of the largest moment); at O the moment's components
    along the gimbal axes are the gimbal torques, y1: tau_1, z2: tau_2, an identity of the
    equations of motion (1e-9 of the largest moment: round-off of loads of order 1e6 N m);
    nothing is forward of the nose.  The uniform beam (frozen shapes) and the tank-aft vehicle
    (re-solved shapes, point mass, tapered EI), at a row of the tables."""
    v = load_vehicle3d(vehicle)
    opts = OPTION_SETS[opt]
    src = modal_source(v, opts)
    p = lx.pack3d(v, opts)
    mu = v.n_modes_total
    x = np.linspace(0.0, v.beam.length_m, N_STATIONS)
    times = np.linspace(0.0, v.propulsion.burn_time_s, 5)
    lt = load_tables3d(src, times, x, np.ones(x.size))
    rng = np.random.default_rng(3 * mode + len(opt))
    for j in (1, 3):
        t = float(times[j])
        md = src.flat(t).copy()
        TAB = np.tile(md, (times.size, 1))
        y = _random_state(rng, mu)
        u = rng.normal(0, 1e3 if mode == lx.MODE_TORQUE else 0.5, 2)
        wind = np.array([rng.normal(0, 10), 0.0, rng.normal(0, 10)])
        dy, tau, out = np.empty_like(y), np.empty(2), np.empty((x.size, 3))
        rhs3d(t, y, p, md, mode, u, wind, dy, tau)
        station_moments3d(t, y, dy, p, TAB, j, 0.0, wind, lt, out)
        ref = _offline(src, t, y, dy, p, md, wind, x)
        scale = np.abs(ref).max()
        assert scale > 1e3  # a real load
        assert np.abs(out - ref).max() < 1e-12 * scale
        z2 = gimbal_dcm(y[lx.GYAW], y[lx.GPITCH])[:, 2]
        assert ref[0, 1] == pytest.approx(tau[0], rel=1e-9, abs=1e-9 * scale)
        assert ref[0] @ z2 == pytest.approx(tau[1], rel=1e-9, abs=1e-9 * scale)
        assert np.all(ref[-1] == 0.0)


def _v1(**kw):
    return gym.make(ENV_ID_3D_V1, disable_env_checker=True, **kw)


def test_env_maximum_equals_an_offline_replay_of_the_same_flight() -> None:
    """Step FlexRocket3D-v1 (nominal winds from random azimuths, the 3-D PID), then replay
    every tenth step offline: the env's RK4 substeps from the saved state, the NumPy sum
    (bending_moments3d, particles and shapes from the modal source, not the env's tables) at
    the 41 stations at each substep's start; the largest resultant, its station and the
    largest resultant / M_allow equal the env's info to 1e-9 relative."""
    ctrl, kw, _ = make_controller("pid", {"dispersion": "nominal"}, env_id=ENV_ID_3D_V1)
    env = _v1(**kw)
    core = env.unwrapped.core
    obs, info = env.reset(seed=3)
    ctrl.reset()
    assert info["bending_load_frac"] == 0.0  # no step yet
    C, p, d = core.C, core.P[0], core.D[0]
    h, nsub = C[K.T.substep_s], int(C[K.T.substeps])
    lim, rl = C[K.T.theta2_limit_rad], C[K.T.rate_limit_radps]
    v = core.vehicle
    src = modal_source(v, core.options)
    L = v.beam.length_m
    x = np.linspace(0.0, L, N_STATIONS)
    allow = v.structure.allowable(x / L)
    TAB = core.prepared.extra[0].TAB
    n = core.n_state
    kbuf, ynew, md = np.empty((5, n)), np.empty(n), np.empty(TAB.shape[1])
    tq, tacc, wind = np.empty(2), np.zeros(2), np.empty(3)
    ws = work3d(core.mu)
    sph = np.stack([src.station(0.0, float(s)) for s in x])  # frozen shapes (uniform loss)
    assert np.array_equal(sph, np.stack([src.station(50.0, float(s)) for s in x]))
    checked = 0
    for step in range(60):
        y, t0 = core.Y[0].copy(), float(core.T[0])
        act = np.asarray(ctrl.act(obs[None]), np.float32)[0]
        obs, _, term, _, info = env.step(act)
        assert not term
        if step % 10:
            continue
        a = np.clip(act.astype(float), -1.0, 1.0)
        u = np.array([a[1], a[0]]) * C[K.T.torque_limit_Nm]  # kernel order (yaw, pitch)
        K3.wind3(y[lx.POS + 1], t0, d, wind)
        Ms = []
        for s in range(nsub):
            ts = t0 + s * h
            K3._rk4(ts, y, p, d, C, TAB, MODE_TORQUE_STOP, u, wind, h, ynew, kbuf, md, tq, tacc, ws)
            K3.modal_at(ts, p, d, C, TAB, md)
            M = _offline(src, ts, y, kbuf[0], p, md, wind, x, sph)
            Ms.append(np.hypot(M[:, 1], M[:, 2]))
            y = ynew.copy()
            K3._normalise_quat(y)
            K3._clamp_gimbal(y, lim, rl)
        A = np.array(Ms)
        s, k = np.unravel_index(A.argmax(), A.shape)
        assert info["bending_moment_max_Nm"] == pytest.approx(A[s, k], rel=1e-9)
        assert info["bending_moment_station_m"] == x[k]
        assert info["bending_load_frac"] == pytest.approx((A / allow).max(), rel=1e-9)
        checked += 1
    assert checked == 6
    assert info["bending_moment_max_Nm"] > 1e3  # a flight with real loads


@pytest.mark.parametrize("opt", ["paper", "physical"])
def test_pitch_plane_flight_gives_the_planar_v1_loads(opt) -> None:
    """The 3-D model on the closed-form cantilever basis flown in the pitch plane is the
    planar model (tests/test_3d_plane.py): its station moments (3-D running sums over Gauss
    particles between the stations) equal the planar v1 kernel's (modal expansion with
    per-station shape integrals, :func:`section_loads.station_moments`) at the same state:
    M_pitch to 1e-9 of the largest moment (two quadratures of the same smooth integrals,
    exact to round-off), M_yaw and the resultant's excess exactly 0 up to round-off."""
    opts = OPTION_SETS[opt]
    v2 = load_vehicle("paper_high_flex")
    v3 = load_vehicle3d("paper_high_flex_3d", {"modes.source": "cantilever"})
    n = v2.body.n_modes
    basis = planar_basis(v2.body)
    p2 = ix.pack(v2, opts, basis=basis)
    p3 = lx.pack3d(v3, opts)
    src = modal_source(v3, opts)
    L = v2.body.length_m
    x = np.linspace(0.0, L, N_STATIONS)
    tab2 = station_table(basis, L, x)
    t = 35.0
    lt = load_tables3d(src, np.array([t, t + 1.0]), x, np.ones(x.size))
    rng = np.random.default_rng(11)
    for mode in (ix.MODE_ACCEL, ix.MODE_TORQUE):
        y2 = ix.initial_state(n)
        y2[ix.TH1] = rng.uniform(0.8, 1.5)
        y2[ix.Y] = rng.uniform(1e3, 1.5e4)
        y2[ix.U1], y2[ix.U2], y2[ix.W] = rng.uniform(100, 500), rng.normal(0, 10), 0.05
        y2[ix.TH2], y2[ix.TH2D] = 0.02, -0.05
        y2[ix.NQ0 :] = rng.normal(0, 0.02, 2 * n)
        u, w = (3e3, 8.0) if mode == ix.MODE_TORQUE else (0.4, 8.0)
        d2 = np.empty_like(y2)
        rhs(t, y2, p2, mode, u, w, d2)
        m2 = np.empty(x.size)
        station_moments(t, y2, d2, p2, w, tab2, math.nan, m2)
        y3 = to3d(y2, n)
        md = src.flat(t).copy()
        u3 = np.array([0.0, u])
        w3 = np.array([w, 0.0, 0.0])
        d3 = SPATIAL.rhs(t, y3, p3, u3, w3, mode=mode, modal=md)
        m3 = np.empty((x.size, 3))
        station_moments3d(t, y3, d3, p3, np.tile(md, (2, 1)), 0, 0.0, w3, lt, m3)
        scale = np.abs(m2).max()
        assert scale > 1e4
        assert np.abs(m3[:, 2] - m2).max() < 1e-9 * scale
        assert np.abs(m3[:, 1]).max() < 1e-9 * scale


def test_station_count_converges_the_maximum() -> None:
    """41 stations: the largest resultant within 0.5 % of 321 stations (a mid-flight state
    with all four modes excited; FE vehicle, the moment is piecewise smooth between the
    lumped masses)."""
    v = load_vehicle3d("paper_high_flex_3d")
    src = modal_source(v, PHYSICAL)
    p = lx.pack3d(v, PHYSICAL)
    y = _random_state(np.random.default_rng(5), v.n_modes_total)
    t = 30.0
    md = src.flat(t).copy()
    dy = SPATIAL.rhs(t, y, p, np.array([3e3, -4e3]), np.array([5.0, 0, 2.0]), mode=0, modal=md)
    best = {}
    for ns in (41, 321):
        x = np.linspace(0.0, v.beam.length_m, ns)
        lt = load_tables3d(src, np.array([t, t + 1.0]), x, np.ones(ns))
        out = np.empty((ns, 3))
        station_moments3d(
            t, y, dy, p, np.tile(md, (2, 1)), 0, 0.0, np.array([5.0, 0, 2.0]), lt, out
        )
        best[ns] = np.hypot(out[:, 1], out[:, 2]).max()
    assert abs(best[41] - best[321]) < 5e-3 * best[321]


def _held_flight(v, opts, gimbal: float, t_end: float):
    """The gimbal held at ``gimbal`` rad on both axes from lift-off, no aero: the state at
    t_end by the 3-D kernel in prescribed-motion mode (fixed-step RK4, the env's _rk4)."""
    src = modal_source(v, opts)
    p = lx.pack3d(v, opts)
    mu = v.n_modes_total
    y = lx.initial_state(mu, gimbal=(gimbal, gimbal))
    # RK4 stable for the highest mode (8 per plane: about 600 Hz at lift-off)
    h, k, ynew = 2.5e-4, np.empty((5, y.size)), np.empty(y.size)
    TAB = np.stack([src.flat(0.0), src.flat(t_end)])
    C = np.zeros(len(K3.TASK_3D))
    C[K.T.burn_time_s], C[K3.T3.table_rows] = t_end, 2.0
    d = np.zeros(EPISODE_3D_V1.size(mu))
    d[K3.E3.flow_factor], d[K3.E3.ei_factor] = 1.0, 1.0
    C[K.T.theta2_limit_rad] = 1.0
    md, tq, tacc = np.empty(TAB.shape[1]), np.empty(2), np.zeros(2)
    zero, ws = np.zeros(2), work3d(mu)
    for s in range(int(round(t_end / h))):
        K3._rk4(s * h, y, p, d, C, TAB, lx.MODE_ACCEL, zero, np.zeros(3), h, ynew, k, md, tq, tacc,
                ws)  # fmt: skip
        y = ynew.copy()
        K3._normalise_quat(y)
    return src, p, y, TAB


def test_station_maximum_converges_in_the_modes_where_the_root_moment_does_not() -> None:
    """Nozzle held at 0.01 rad on both axes, no aero, 2 s (the planar case of
    docs/paper-notes.md in both planes): the largest resultant over the 41 stations changes
    < 2 % from 2 to 8 modes per plane, the resultant modal root moment several-fold."""
    fs, modal = [], []
    opts = model_options("physical", aero="off")
    t_end = 2.0
    for n in (2, 8):
        v = load_vehicle3d(
            "paper_high_flex_3d", {"modes.n_modes": n, "modes.modal_damping": [0.05]}
        )
        src, p, y, TAB = _held_flight(v, opts, 0.01, t_end)
        lt, allow = SPATIAL.load_stations(v, src, N_STATIONS, times=np.array([0.0, t_end]))
        md = TAB[1].copy()
        M = SPATIAL.loads(
            t_end, y, p, np.zeros(2), np.zeros(3), lt, mode=lx.MODE_ACCEL, modal=md,
            burn_time_s=t_end,
        )  # fmt: skip
        fs.append(M.max())
        root = src.data(t_end).root_moment
        q = y[lx.NQ0 : lx.NQ0 + 2 * n]
        modal.append(math.hypot(root[:n] @ q[:n], root[n:] @ q[n:]))
    assert abs(fs[1] - fs[0]) / fs[1] < 0.02
    assert modal[0] / modal[1] > 3.0 or modal[1] / modal[0] > 3.0


def _on_stops(mu: int, rng: np.random.Generator, lim: float) -> np.ndarray:
    y = _random_state(rng, mu)
    y[lx.GYAW], y[lx.GPITCH] = lim, -lim
    y[lx.GYAWD], y[lx.GPITCHD] = 0.0, 0.0
    return y


def test_stop_lock_equals_the_held_gimbal() -> None:
    """Both axes on their stops and driven outward: the locked torque-mode derivative equals
    the prescribed-motion kernel's with both gimbal accelerations 0 (Eqs. 35-53, an
    independent algorithm) to 1e-9, and a flight of 50 RK4 steps stays on the prescribed
    flight; a torque pulling one axis back frees that axis at once (its acceleration is the
    free kernel's) while the other stays locked; off the stops the lock is the free kernel."""
    v = load_vehicle3d("paper_high_flex_3d")
    src = modal_source(v, PHYSICAL)
    p = lx.pack3d(v, PHYSICAL)
    mu, lim = v.n_modes_total, math.radians(6.0)
    md = src.flat(20.0).copy()
    rng = np.random.default_rng(2)
    wind = np.array([5.0, 0.0, -3.0])
    out = np.array([1e6, -1e6])  # yaw pushed hard to +lim, pitch to -lim
    for _ in range(3):
        y = _on_stops(mu, rng, lim)
        a, b, ta, tb = np.empty_like(y), np.empty_like(y), np.empty(2), np.empty(2)
        rhs3d_stop(20.0, y, p, md, MODE_TORQUE_STOP, out, wind, a, ta, lim)
        rhs3d(20.0, y, p, md, lx.MODE_ACCEL, np.zeros(2), wind, b, tb)
        b[lx.GYAW] = b[lx.GPITCH] = 0.0  # held: the angles do not move
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
        assert list(ta) == list(out)  # the actuator's torque (the stop reacts the rest)
        # pull the pitch axis back: it is free, the yaw axis stays locked
        back = np.array([1e6, 1e6])
        rhs3d_stop(20.0, y, p, md, MODE_TORQUE_STOP, back, wind, a, ta, lim)
        assert a[lx.GYAWD] == 0.0 and a[lx.GPITCHD] > 0.0
    # off the stops: exactly the free kernel
    y = _random_state(rng, mu)
    rhs3d_stop(20.0, y, p, md, MODE_TORQUE_STOP, out, wind, a, ta, lim)
    rhs3d(20.0, y, p, md, lx.MODE_TORQUE, out, wind, b, tb)
    assert np.array_equal(a, b)
    # a flight on the stops: locked torque mode against the prescribed held gimbal
    TAB = np.tile(md, (2, 1))
    C = np.zeros(len(K3.TASK_3D))
    C[K.T.burn_time_s], C[K3.T3.table_rows], C[K.T.theta2_limit_rad] = 70.0, 2.0, lim
    d = np.zeros(EPISODE_3D_V1.size(mu))
    d[K3.E3.flow_factor] = d[K3.E3.ei_factor] = 1.0
    ys, ws = {}, work3d(mu)
    for mode, u in ((MODE_TORQUE_STOP, out), (lx.MODE_ACCEL, np.zeros(2))):
        y = _on_stops(mu, np.random.default_rng(9), lim)
        k, ynew, mdd, tq, tacc = (np.empty((5, y.size)), np.empty(y.size),
                                  np.empty(md.size), np.empty(2), np.zeros(2))  # fmt: skip
        for _ in range(50):
            K3._rk4(20.0, y, p, d, C, TAB, mode, u, wind, 2e-3, ynew, k, mdd, tq, tacc, ws)
            y = ynew.copy()
        ys[mode] = y
    assert ys[MODE_TORQUE_STOP][lx.GYAW] == lim and ys[MODE_TORQUE_STOP][lx.GPITCH] == -lim
    ref = ys[lx.MODE_ACCEL]
    assert np.allclose(ys[MODE_TORQUE_STOP], ref, rtol=1e-8, atol=1e-9 * np.abs(ref).max())


def test_stop_lock_in_the_pitch_plane_is_the_planar_lock() -> None:
    """A pitch-plane state on the pitch stop driven outward: the 3-D locked derivative
    (cantilever basis) equals the planar kernel's in-dynamics lock (kernel.rhs, its own
    re-solve) to 1e-9."""
    v2 = load_vehicle("paper_high_flex")
    v3 = load_vehicle3d("paper_high_flex_3d", {"modes.source": "cantilever"})
    n, lim = v2.body.n_modes, math.radians(6.0)
    p2 = ix.pack(v2, PHYSICAL, theta2_limit_rad=lim, basis=planar_basis(v2.body))
    p3 = lx.pack3d(v3, PHYSICAL)
    md = modal_source(v3, PHYSICAL).flat(25.0).copy()
    y2 = ix.initial_state(n)
    y2[ix.TH1], y2[ix.Y], y2[ix.U1], y2[ix.U2], y2[ix.W] = 1.2, 4e3, 300.0, 4.0, 0.02
    y2[ix.TH2], y2[ix.TH2D] = lim, 0.0
    y2[ix.NQ0 :] = [0.01, -0.003, 0.02, 0.1]
    d2 = np.empty_like(y2)
    tau2 = rhs(25.0, y2, p2, ix.MODE_TORQUE, 2e4, 6.0, d2)
    assert d2[ix.TH2D] == 0.0 and d2[ix.TH2] == 0.0  # locked
    y3 = to3d(y2, n)
    d3, t3 = np.empty_like(y3), np.empty(2)
    rhs3d_stop(25.0, y3, p3, md, MODE_TORQUE_STOP, np.array([0.0, 2e4]), np.array([6.0, 0, 0]),
               d3, t3, lim)  # fmt: skip
    assert t3[1] == tau2 == 2e4
    assert d3[lx.GPITCHD] == 0.0 and d3[lx.GPITCH] == 0.0
    s = np.abs(d2).max()
    assert d3[lx.VEL] == pytest.approx(d2[ix.U1], abs=1e-9 * s)
    assert d3[lx.VEL + 1] == pytest.approx(d2[ix.U2], abs=1e-9 * s)
    assert d3[lx.OMG + 2] == pytest.approx(d2[ix.W], abs=1e-9 * s)
    qd0 = lx.NQ0 + 2 * n
    assert np.allclose(d3[qd0 : qd0 + n], d2[ix.NQ0 + n :], atol=1e-9 * s)


def test_sensor_station_is_dispersed_as_documented() -> None:
    """dispersed/severe: x_s / L = sensor_station + U(-0.03, 0.03) (Kolmogorov-Smirnov against
    the uniform law, 400 seeded episodes), drawn after v0's numbers (the same vehicle as
    FlexRocket3D-v0 for a seed); nominal: not dispersed; an override sets it; the IMU shapes
    from the sensor grid equal the FE shapes there to round-off."""
    from scipy.stats import kstest

    core = _v1(dispersion="dispersed").unwrapped.core
    core0 = gym.make(ENV_ID_3D, dispersion="dispersed", disable_env_checker=True).unwrapped.core
    rows = range(1)
    L = core.vehicle.beam.length_m
    ix_s = EPISODE_3D_V1.slice("sensor_station_m", core.mu).start
    xs = []
    for seed in range(400):
        core.reset_rows(rows, [np.random.default_rng(seed)])
        xs.append(core.D[0, ix_s] / L)
        if seed < 3:
            core0.reset_rows(rows, [np.random.default_rng(seed)])
            assert np.array_equal(core.P[0], core0.P[0])
            assert np.array_equal(core.D[0, : core0.D.shape[1]], core0.D[0])
    xs = np.array(xs)
    assert xs.min() >= 0.47 and xs.max() <= 0.53
    assert kstest(xs, "uniform", args=(0.47, 0.06)).pvalue > 0.01
    nominal = _v1(dispersion="nominal").unwrapped.core
    nominal.reset_rows(rows, [np.random.default_rng(1)])
    assert nominal.D[0, ix_s] == 0.5 * L
    core.reset_rows(rows, [np.random.default_rng(1)], [{"sensor_station": 0.31}])
    assert core.D[0, ix_s] == 0.31 * L
    lt = core.prepared.extra[1]
    src = modal_source(core.vehicle, core.options)
    e, hw = K3._hermite(lt.GX, 0.31 * L)
    mu = core.mu
    want_phi, want_slope = src.station(0.0, 0.31 * L), src.station(0.0, 0.31 * L, 1)
    for i in range(mu):
        got = K3._imu_shapes(lt, 0, 0.0, i, mu, e, hw)
        assert np.allclose(got[:2], want_phi[1:, i], rtol=1e-12, atol=1e-14)
        assert np.allclose(got[2:], want_slope[1:, i], rtol=1e-12, atol=1e-14)


def test_accelerometer_along_the_deformed_axes() -> None:
    """Observations 2 and 13 of v1 are the specific force at the IMU along the deformed local
    y and z axes: SPATIAL.sensors (Eq. 10 with the mode shapes of the modal source, the
    section rotation by Rodrigues' formula) gives the same readings; "undeformed" is v0's
    reading; the tilt is not negligible."""
    ctrl, kw, _ = make_controller("pid", {"dispersion": "off"}, env_id=ENV_ID_3D_V1)
    envs = {a: _v1(accelerometer_axis=a, **kw) for a in ("deformed", "undeformed")}
    v0 = gym.make(ENV_ID_3D, disable_env_checker=True, **kw)
    obs = {name: e.reset(seed=0)[0] for name, e in envs.items()}
    v0.reset(seed=0)
    core = envs["deformed"].unwrapped.core
    src = modal_source(core.vehicle, core.options)
    TAB = core.prepared.extra[0].TAB
    sc = SENSORS_3D.scale
    worst, checked = 0.0, 0
    for k in range(300):
        a = ctrl.act(obs["undeformed"][None])[0].copy()
        a += 0.05 * np.array([math.sin(0.3 * k), math.cos(0.23 * k)])
        a = np.clip(a, -1, 1).astype(np.float32)
        steps = {name: e.step(a) for name, e in envs.items()}
        obs = {name: st[0] for name, st in steps.items()}
        o0 = v0.step(a)[0]
        assert obs["undeformed"][2] == o0[2] and obs["undeformed"][13] == o0[13]
        if k % 50 == 49:
            checked += 1
            y, t = core.Y[0], float(core.T[0])
            u = np.array([a[1], a[0]], dtype=float) * core.C[K.T.torque_limit_Nm]
            w = np.empty(3)
            K3.wind3(y[lx.POS + 1], t, core.D[0], w)
            md = np.empty(TAB.shape[1])
            K3.modal_at(t, core.P[0], core.D[0], core.C, TAB, md)
            xs = 0.5 * core.vehicle.beam.length_m
            ref = SPATIAL.sensors(t, y, core.P[0], u, w, xs, src, mode=MODE_TORQUE_STOP,
                                  modal=md)  # fmt: skip
            got = (float(obs["deformed"][2]) * sc.lateral_accelerometer,
                   float(obs["deformed"][13]) * sc.lateral_accelerometer_z)  # fmt: skip
            assert got[0] == pytest.approx(ref["lateral_specific_force_mps2"], rel=1e-5, abs=1e-6)
            assert got[1] == pytest.approx(ref["lateral_specific_force_z_mps2"], rel=1e-5, abs=1e-6)
            worst = max(worst, abs(got[0] - float(obs["undeformed"][2]) * sc.lateral_accelerometer))
    assert checked == 6 and worst > 1e-3


def test_v1_keywords_and_envelope() -> None:
    with pytest.raises(ConfigError, match="bending_limit_Nm: unknown keyword argument of "):
        _v1(bending_limit_Nm=1e5)
    with pytest.raises(ConfigError, match="bending_load_limit"):
        _v1(bending_load_limit=0.0)
    with pytest.raises(ConfigError, match="dispersion"):
        gym.make(ENV_ID_3D, dispersion="severe")
    # the built-in 3-D envelopes: the tube derivation of docs/paper-notes.md at the local EI
    r = math.sqrt(4.27353984 / math.pi)

    def tube(ei: float) -> float:
        i = ei / 72.4e9
        t = i / (math.pi * r**3)
        gam = 1 - 0.731 * (1 - math.exp(-math.sqrt(r / t) / 16))
        return min(gam * 0.605 * 72.4e9 * t / r * i / r, 351e6 * i / r)

    for name in ("paper_high_flex_3d", "tank_aft_heavy_3d"):
        v = load_vehicle3d(name)
        st = v.beam.stations_m
        for xl, m in v.structure.allowable_moment_Nm:
            ei = np.interp(xl * v.beam.length_m, st, v.beam.bending_stiffness_Nm2)
            assert m == pytest.approx(tube(ei), abs=0.6)
    v = load_vehicle3d("paper_high_flex_3d")
    with pytest.raises(ConfigError, match="structure.allowable_moment_Nm"):
        SPATIAL.load_stations(
            type(v)(**{**v.__dict__, "structure": None}), modal_source(v, PHYSICAL), 41
        )


def test_v1_checkers_vector_env_and_render() -> None:
    from gymnasium.utils.env_checker import check_env

    from flexrocket_env.envs.render import headless_reason

    env = gym.make(ENV_ID_3D_V1).unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(env)
    msgs = [str(w.message) for w in rec]
    if headless_reason() is not None:  # render_mode="human" without a display warns once
        msgs = [m for m in msgs if "render_mode='human'" not in m]
    assert msgs == []
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_ID_3D_V1, action_mode="angle", dispersion="severe")
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    assert [str(w.message) for w in rec] == []
    r = gym.make(ENV_ID_3D_V1, render_mode="rgb_array", dispersion="off")
    r.reset(seed=0)
    f0 = r.render()
    r.step(np.full(2, 0.1, np.float32))
    f1 = r.render()
    assert f0.dtype == np.uint8 and f0.ndim == 3 and f0.shape[2] == 3 and f1.shape == f0.shape
    # the native vector env is the single env's rows
    venv = gym.make_vec(ENV_ID_3D_V1, num_envs=2, vectorization_mode="vector_entry_point")
    single = gym.make(ENV_ID_3D_V1, disable_env_checker=True)
    venv.reset(seed=4)
    single.reset(seed=5)
    a = np.full((2, 2), 0.05, np.float32)
    for _ in range(4):
        _, _, vt, _, vi = venv.step(a)
        _, _, st, _, si = single.step(a[1])
        assert not st and not vt.any()
        for key in ("bending_moment_max_Nm", "bending_moment_station_m", "bending_load_frac"):
            assert vi[key][1] == si[key]
    assert si["bending_moment_max_Nm"] > 0.0 and "termination_code" in si


def test_in_plane_env_flight_gives_the_planar_v1_loads(tmp_path) -> None:
    """FlexRocket3D-v1 on the closed-form modes, no crosswind, no yaw input, flies the planar
    FlexRocket-v1 flight (the 3-D kernel in the plane is the planar kernel, same RK4 steps):
    its per-step station-load maximum, station and load fraction equal the planar env's
    info to integration round-off (1e-4 of the peak over 10 s; the planar v1 fidelity terms
    that the 3-D v1 kernel does not have, when present, are switched off)."""
    from dataclasses import fields

    from agents.controllers.pid import PIDController
    from agents.controllers.pid3d import PID3DController
    from flexrocket_env import ENV_ID_V1
    from flexrocket_env.envs.task import AscentTaskV1

    vehicles = Path(flexrocket_env.__file__).parent.parent / "configs" / "vehicles"
    text = (vehicles / "paper_high_flex_3d.yaml").read_text()
    yml = tmp_path / "phf3d_cantilever.yaml"
    yml.write_text(text.replace("source: fe ", "source: cantilever "))
    planar = {f.name for f in fields(AscentTaskV1)}
    off = {k: v for k, v in (("alpha_point", "gimbal"), ("axial_load_drag", False)) if k in planar}
    e2 = gym.make(ENV_ID_V1, dispersion="off", disable_env_checker=True, **off)
    e3 = _v1(dispersion="off", vehicle=str(yml))
    c2, c3 = PIDController.from_env(e2), PID3DController.from_env(e3)
    o2, _ = e2.reset(seed=0)
    o3, _ = e3.reset(seed=0)
    c2.reset()
    c3.reset()
    worst = peak = worst_frac = 0.0
    at_peak = (0.0, 1.0)
    for _ in range(500):
        a2, a3 = c2.act(o2[None])[0], c3.act(o3[None])[0]
        o2, _, t2, _, i2 = e2.step(a2)
        o3, _, t3, _, i3 = e3.step(a3)
        assert not t2 and not t3
        m2 = i2["bending_moment_max_Nm"]
        worst = max(worst, abs(m2 - i3["bending_moment_max_Nm"]))
        worst_frac = max(worst_frac, abs(i2["bending_load_frac"] - i3["bending_load_frac"]))
        if m2 >= peak:
            peak = m2
            at_peak = (i2["bending_moment_station_m"], i3["bending_moment_station_m"])
    # the two kernels' round-off grows along the flight (tests/test_env3d.py: root moments to
    # 1e-4 of the peak over 30 s); the station of a flat-topped M(x) may flip between steps,
    # not that of the flight's peak
    assert peak > 1e3 and worst < 1e-4 * peak
    assert worst_frac < 1e-4 * peak / 104457.0
    assert at_peak[0] == at_peak[1]


def test_docstring_example() -> None:
    import doctest

    from flexrocket_env.envs import flex_rocket3d_v1

    r = doctest.testmod(flex_rocket3d_v1)
    assert r.attempted >= 5 and r.failed == 0
