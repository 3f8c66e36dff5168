"""Station loads of the step kernel (FlexRocket-v1): the JIT force summation against the
offline one, the env's per-step maximum against an offline replay of the same flight, the
gimbal-torque identity at O, convergence in the modes, the load envelope and the v1 env."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env  # noqa: F401  (registers the envs)
from agents.controllers.registry import make_controller
from flexrocket_env import ENV_ID_V1
from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.basis import planar_basis
from flexrocket_env.dynamics.integrators import rk4_step
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.params import PAPER, PHYSICAL, ConfigError, Structure, model_options
from flexrocket_env.dynamics.section_loads import (
    N_STATIONS,
    bending_moments,
    station_moments,
    station_table,
)
from flexrocket_env.dynamics.simulate import angle_gimbal, simulate
from flexrocket_env.envs import _kernels as K
from flexrocket_env.models import PLANAR
from flexrocket_env.records import SENSORS

OPTION_SETS = {
    "paper": PAPER,
    "physical": PHYSICAL,
    "physical+jet": model_options("physical", jet_damping=True),
}


def _random_state(rng: np.random.Generator, mu: int) -> np.ndarray:
    y = ix.initial_state(mu)
    y[ix.TH1] = rng.uniform(0.5, 1.6)
    y[ix.Y] = rng.uniform(0, 2e4)
    y[ix.U1], y[ix.U2], y[ix.W] = rng.uniform(50, 600), rng.normal(0, 10), rng.normal(0, 0.1)
    y[ix.TH2], y[ix.TH2D] = rng.normal(0, 0.03), rng.normal(0, 0.1)
    y[ix.NQ0 :] = rng.normal(0, 0.02, 2 * mu)
    return y


@pytest.mark.parametrize("mu", [0, 2, 4])
@pytest.mark.parametrize("opt", sorted(OPTION_SETS))
@pytest.mark.parametrize("mode", [ix.MODE_ACCEL, ix.MODE_TORQUE])
def test_jit_station_moments_equal_the_offline_force_summation(mu, opt, mode) -> None:
    """The modal expansion of the kernel (precomputed shape integrals) and the quadrature of
    the particle loads (section_loads.bending_moments) are the same sum: 1e-11 of the
    largest moment (round-off of loads of order 1e6 N m), and M(0) is the gimbal torque."""
    veh = load_vehicle("paper_high_flex", {"body.n_modes": mu, "body.modal_damping": [0.02]})
    basis = planar_basis(veh.body) if mu else None
    p = ix.pack(veh, OPTION_SETS[opt])
    L = veh.body.length_m
    x = np.linspace(0.0, L, N_STATIONS)
    tab = station_table(basis, L, x)
    rng = np.random.default_rng(7 * mu + mode)
    d = np.empty(ix.state_size(mu))
    out = np.empty(x.size)
    for _ in range(4):
        y = _random_state(rng, mu)
        t, u, wind = rng.uniform(0, 69), rng.normal(0, 1e3 if mode else 0.5), rng.normal(0, 10)
        tau = rhs(t, y, p, mode, u, wind, d)
        ref = bending_moments(t, y, p, mode, u, wind, x, basis=basis)
        station_moments(t, y, d, p, wind, tab, math.nan, out)
        scale = np.abs(ref).max()
        assert scale > 1e2  # a real load
        assert np.abs(out - ref).max() < 1e-11 * scale
        assert out[0] == pytest.approx(tau, rel=1e-9, abs=1e-9 * scale)
        assert out[-1] == 0.0


def _v1(**kw):
    return gym.make(ENV_ID_V1, disable_env_checker=True, **kw)


def test_env_maximum_equals_an_offline_replay_of_the_same_flight() -> None:
    """Step FlexRocket-v1 (nominal winds, the PID), then replay every step offline: the same
    RK4 substeps from the saved state (dynamics.integrators.rk4_step), the NumPy force
    summation (section_loads.bending_moments) at the 41 stations at each substep's start;
    max |M|, its station and max |M| / M_allow equal the env's info to 1e-9 relative."""
    from agents.controllers.registry import make_controller

    ctrl, kw, _ = make_controller("pid", {"dispersion": "nominal"}, env_id=ENV_ID_V1)
    env = _v1(**kw)
    core = env.unwrapped.core
    obs, info = env.reset(seed=3)
    ctrl.reset()
    assert info["bending_load_frac"] == 0.0  # no step yet
    C = core.C
    h, nsub = C[K.T.substep_s], int(C[K.T.substeps])
    rl = C[K.T.rate_limit_radps]
    p, basis = core.P[0], core.modes
    L = float(p[ix.L])
    x = np.linspace(0.0, L, N_STATIONS)
    allow = core.vehicle.structure.allowable(x / L)
    mu = core.mu
    n = ix.state_size(mu)
    kbuf, ynew = np.empty((5, n)), np.empty(n)
    checked = 0
    for step in range(150):
        y, t0 = core.Y[0].copy(), float(core.T[0])
        act = np.asarray(ctrl.act(obs[None]), np.float32)[0]
        a = float(np.clip(act[0], -1.0, 1.0))  # the env reads the float32 action
        obs, _, term, _, info = env.step(act)
        assert not term
        if step % 10:
            continue
        u = a * C[K.T.torque_limit_Nm]
        wind = K.wind_speed(y[ix.Y], t0, core.D[0])
        Ms = []
        for s in range(nsub):
            Ms.append(bending_moments(t0 + s * h, y, p, ix.MODE_TORQUE, u, wind, x, basis=basis))
            rk4_step(t0 + s * h, y, p, ix.MODE_TORQUE, u, u, u, wind, h, ynew, kbuf)
            y = ynew.copy()
            y[ix.TH2D] = min(max(y[ix.TH2D], -rl), rl)
        A = np.abs(np.array(Ms))
        s, k = np.unravel_index(A.argmax(), A.shape)
        assert info["bending_moment_max_Nm"] == pytest.approx(A[s, k], rel=1e-9)
        assert info["bending_moment_station_m"] == x[k]
        assert info["bending_load_frac"] == pytest.approx((A / allow).max(), rel=1e-9)
        checked += 1
    assert checked == 15
    assert info["bending_moment_max_Nm"] > 1e3  # a flight with real loads


@pytest.mark.slow  # an 8-mode simulate flight (the offline sum's twin: test_section_loads.py)
def test_station_maximum_converges_in_the_modes_where_the_root_moment_does_not() -> None:
    """Nozzle held at 0.01 rad, no aero, 2 s (the case of docs/paper-notes.md): the step
    kernel's maximum over the 41 stations (PLANAR.loads) changes < 2 % from 2 to 8 modes,
    EI w''(0) several-fold; at O it is the gimbal torque."""
    z = lambda t: np.zeros_like(np.asarray(t, dtype=float))  # noqa: E731
    g = angle_gimbal(lambda t: 0.01 + z(t), z, z)
    fs, modal = [], []
    opts = model_options("physical", aero="off")
    for mu in (2, 8):
        veh = load_vehicle("paper_high_flex", {"body.n_modes": mu, "body.modal_damping": [0.05]})
        basis = planar_basis(veh.body)
        tr = simulate(veh, opts, g, t_end=2.0, output_dt=0.5)
        p = ix.pack(veh, opts, basis=basis)
        tab, allow = PLANAR.load_stations(veh, basis, N_STATIONS)
        y = np.array([tr[name][-1] for name in ix.state_names(mu)])
        M = PLANAR.loads(2.0, y, p, np.zeros(1), np.zeros(1), tab, mode=ix.MODE_ACCEL)
        d = np.empty_like(y)
        tau = rhs(2.0, y, p, ix.MODE_ACCEL, 0.0, 0.0, d)
        assert M[0] == pytest.approx(tau, rel=1e-9, abs=1e-9 * np.abs(M).max())
        fs.append(np.abs(M).max())
        modal.append(tr["root_moment_Nm"][-1])
        assert allow.shape == (N_STATIONS,) and (allow > 0).all()
    assert abs(fs[1] - fs[0]) / fs[1] < 0.02
    assert abs(modal[0] / modal[1]) > 3.0


def test_station_count_converges_the_maximum() -> None:
    """41 stations: the maximum over the stations within 0.1 % of 321 stations (a mid-flight
    state with both modes excited); the table in docs/paper-notes.md."""
    veh = load_vehicle("paper_high_flex")
    basis = planar_basis(veh.body)
    p = ix.pack(veh, PHYSICAL, basis=basis)
    y = _random_state(np.random.default_rng(5), 2)
    d = np.empty_like(y)
    rhs(30.0, y, p, ix.MODE_TORQUE, 5e3, 5.0, d)
    L = veh.body.length_m
    best = {}
    for n in (41, 321):
        x = np.linspace(0.0, L, n)
        out = np.empty(n)
        station_moments(30.0, y, d, p, 5.0, station_table(basis, L, x), math.nan, out)
        best[n] = np.abs(out).max()
    assert abs(best[41] - best[321]) < 1e-3 * best[321]


def test_load_envelope_is_validated() -> None:
    s = Structure(((0.0, 2.0e5), (0.5, 1.0e5), (1.0, 5.0e4)))
    assert s.allowable(0.25) == pytest.approx(1.5e5)
    bad = (
        (((0.0, 1.0),), "at least 2"),
        (((0.1, 1.0), (1.0, 1.0)), "increase strictly from 0 to 1"),
        (((0.0, 1.0), (0.6, 1.0), (0.5, 1.0), (1.0, 1.0)), "increase strictly"),
        (((0.0, 1.0), (1.0, -5.0)), "must be > 0"),
        (((0.0, 1.0), (1.0, float("nan"))), "pair"),
        ((("a", 1.0), (1.0, 1.0)), "pair"),
    )
    for table, msg in bad:
        with pytest.raises(ConfigError, match=f"structure.allowable_moment_Nm: .*{msg}"):
            Structure(table)
    # the built-in vehicles carry their envelope (docs/paper-notes.md, "Load envelope")
    assert load_vehicle("paper_high_flex").structure.allowable(0.3) == pytest.approx(104457.0)
    with pytest.raises(ConfigError, match="structure.allowable_moment_Nm"):
        load_vehicle("paper_high_flex", {"structure.allowable_moment_Nm": [[0, 1], [0.9, 1]]})


def test_v1_keywords() -> None:
    with pytest.raises(ConfigError, match="bending_limit_Nm: unknown keyword argument of "):
        _v1(bending_limit_Nm=1e5)
    with pytest.raises(ConfigError, match="bending_load_limit"):
        _v1(bending_load_limit=0.0)
    with pytest.raises(ConfigError, match="accelerometer_axis"):
        _v1(accelerometer_axis="sideways")


def test_accelerometer_along_the_deformed_axis() -> None:
    """The v1 accelerometer is the specific force along the deformed local axis at the IMU:
    PLANAR.sensors (Eq. 10 at the station from the mode basis, rotated by the elastic slope)
    gives the same reading; "undeformed" is v0's reading, and the tilt term is slope x axial
    specific force."""
    # with v0's air data and geometric stiffness (the other v1 switches), so that the
    # "undeformed" reading is v0's
    v0_physics = {"alpha_point": "gimbal", "axial_load_drag": False}
    envs = {
        a: _v1(dispersion="off", accelerometer_axis=a, **v0_physics)
        for a in ("deformed", "undeformed")
    }
    v0 = gym.make("flexrocket/FlexRocket-v0", dispersion="off", disable_env_checker=True)
    obs = {name: e.reset(seed=0)[0] for name, e in envs.items()}
    v0.reset(seed=0)
    core = envs["deformed"].unwrapped.core
    scale = SENSORS.scale.lateral_accelerometer
    # the PID (which does not read the accelerometer, so all three envs fly one trajectory)
    # plus a sinusoid that bends the body; open loop the free nozzle diverges within 0.2 s
    pid, _, _ = make_controller("pid", {"dispersion": "off"}, {}, ENV_ID_V1, 1)
    worst, checked = 0.0, 0
    for k in range(400):
        u = pid.act(obs["undeformed"][None])[0, 0] + 0.05 * math.sin(0.3 * k)
        a = np.array([np.clip(u, -1.0, 1.0)], np.float32)
        steps = {name: e.step(a) for name, e in envs.items()}
        out = obs = {name: st[0] for name, st in steps.items()}
        o0 = v0.step(a)[0]
        assert out["undeformed"][2] == o0[2]
        if any(st[2] or st[3] for st in steps.values()):
            break  # the open-loop flight ends (a step after the end raises ResetNeeded)
        if k % 25 == 24:
            checked += 1
            y, t = core.Y[0], float(core.T[0])
            u = np.array([a[0] * core.C[K.T.torque_limit_Nm]])
            w = np.array([K.wind_speed(y[ix.Y], t, core.D[0])])
            xs = float(core.D[0][K.E.sensor_station_m])
            ref = PLANAR.sensors(t, y, core.P[0], u, w, xs, core.modes, mode=ix.MODE_TORQUE)
            und = PLANAR.sensors(
                t, y, core.P[0], u, w, xs, core.modes, mode=ix.MODE_TORQUE, deformed_axis=False
            )
            got = float(out["deformed"][2]) * scale
            assert got == pytest.approx(ref["lateral_specific_force_mps2"], rel=1e-5, abs=1e-6)
            assert float(out["undeformed"][2]) * scale == pytest.approx(
                und["lateral_specific_force_mps2"], rel=1e-5, abs=1e-6
            )
            tilt = und["lateral_specific_force_mps2"] - ref["lateral_specific_force_mps2"]
            slope = ref["attitude_rad"] - y[ix.TH1]
            assert tilt == pytest.approx(slope * und["axial_specific_force_mps2"], rel=1e-3)
            worst = max(worst, abs(tilt))
    assert checked >= 4 and worst > 1e-3  # the term is not negligible (m/s^2)


def test_v1_checkers_and_vector_env() -> None:
    from gymnasium.utils.env_checker import check_env

    from flexrocket_env.envs.render import headless_reason

    env = gym.make(ENV_ID_V1).unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(env)
    msgs = [str(w.message) for w in rec]
    if headless_reason() is not None:  # render_mode="human" without a display warns once
        assert len(msgs) == 1 and "render_mode='human'" in msgs[0], msgs
        msgs = []
    assert msgs == []
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_ID_V1, action_mode="angle", dispersion="dispersed")
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    assert [str(w.message) for w in rec] == []
    # the native vector env is the single env's rows
    venv = gym.make_vec(ENV_ID_V1, num_envs=2, vectorization_mode="vector_entry_point")
    single = gym.make(ENV_ID_V1, disable_env_checker=True)
    venv.reset(seed=4)
    single.reset(seed=5)
    a = np.full((2, 1), 0.02, np.float32)
    for _ in range(4):
        _, _, vt, _, vi = venv.step(a)
        _, _, st, _, si = single.step(a[1])
        assert not st and not vt.any()
        for key in ("bending_moment_max_Nm", "bending_moment_station_m", "bending_load_frac"):
            assert vi[key][1] == si[key]
    assert si["bending_moment_max_Nm"] > 0.0


def test_severe_level_is_the_dispersed_vehicle_in_the_design_wind() -> None:
    """``severe`` (v1 only) draws what ``dispersed`` draws, so a seed gives the same vehicle,
    and maps the wind draws to the design profile (task docstring table)."""
    from flexrocket_env.envs.task import SEVERE_GUST_MPS, SEVERE_PEAK_MPS

    with pytest.raises(ConfigError, match="dispersion"):
        gym.make("flexrocket/FlexRocket-v0", dispersion="severe")
    rows = {}
    for level in ("dispersed", "severe"):
        core = _v1(dispersion=level).unwrapped.core
        core.reset_rows(range(1), [np.random.default_rng(11)])
        rows[level] = (core.P[0].copy(), K.EPISODE.unpack(core.D[0], core.mu))
    assert np.array_equal(rows["dispersed"][0], rows["severe"][0])
    d = rows["severe"][1]
    assert 0.8 * SEVERE_PEAK_MPS <= abs(d["wind_peak_mps"]) <= SEVERE_PEAK_MPS
    assert 7.5e3 <= d["wind_peak_height_m"] <= 9.5e3 and d["wind_width_m"] == 2e3
    assert d["gust_amplitude_mps"] == math.copysign(SEVERE_GUST_MPS, d["wind_peak_mps"])
    assert d["gyro_noise_radps"] == rows["dispersed"][1]["gyro_noise_radps"]


def test_pid_lr_registered_with_margins_from_the_linear_model() -> None:
    """pid_lr flies the planar envs; its frozen-time loops (planar linear model with the
    bending modes, agents.margins) meet the 6 dB / 30 deg / gain-stabilised targets at
    max-q, where the load relief is largest."""
    from agents.controllers.pid_lr import PIDLRConfig
    from agents.controllers.registry import make_controller
    from agents.margins import margins, pid_return_ratio

    ctrl, kw, cfg = make_controller("pid_lr", {"dispersion": "off"}, env_id=ENV_ID_V1)
    assert cfg["type"] == "pid_lr" and kw["observation_mode"] == "sensors"
    assert ctrl.config.relief(0.5)[0] == pytest.approx(0.45) and ctrl.config.relief(0.0)[0] == 0.0
    L, sysc = pid_return_ratio(ctrl, 35.0, True)
    m = margins(L, 35.0, "pid_lr", sysc)
    assert m.meets_targets, m
    with pytest.raises(ConfigError, match="load_relief_schedule: needs one value per"):
        PIDLRConfig.load(load_relief_schedule=[0.0, 0.1])
    with pytest.raises(ConfigError, match="--controller pid_lr: the load-relief PID is planar"):
        make_controller("pid_lr", {}, env_id="flexrocket/FlexRocket3D-v0")
    with pytest.raises(ConfigError, match="planar; for .*FlexRocket3D-v1 use pid, lqr"):
        make_controller("pid_lr", {}, env_id="flexrocket/FlexRocket3D-v1")
