"""FlexRocket3D-v0: API contracts, the planar restriction, determinism, the modal table, the
two-axis actuator, crosswind flight with the PID, episode end and bad input."""

from __future__ import annotations

import doctest
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flexrocket_env  # noqa: F401  (registers the envs)
from agents.controllers.observations import yaw_view
from agents.controllers.pid import PIDController
from agents.controllers.pid3d import PID3DController
from flexrocket_env.config import ConfigError, load_vehicle3d
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.modal_table3d import modal_table, table_coordinate, table_row
from flexrocket_env.dynamics.params import model_options
from flexrocket_env.envs import flex_rocket3d_v0
from flexrocket_env.envs.core3d import TABLE_ROWS

ENV_ID = "flexrocket/FlexRocket3D-v0"
VEHICLES = Path(flexrocket_env.__file__).parent.parent / "configs" / "vehicles"


@pytest.fixture(scope="module")
def cantilever_yaml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """paper_high_flex_3d with the closed-form cantilever modes of the planar model."""
    text = (VEHICLES / "paper_high_flex_3d.yaml").read_text()
    assert "source: fe " in text
    p = tmp_path_factory.mktemp("veh") / "phf3d_cantilever.yaml"
    p.write_text(text.replace("source: fe ", "source: cantilever "))
    return p


def fly(env: gym.Env, ctrl, seed: int, n: int = 10_000, options=None):
    obs, info = env.reset(seed=seed, options=options)
    ctrl.reset()
    rows = []
    for _ in range(n):
        obs, r, te, tr, info = env.step(ctrl.act(obs[None])[0])
        rows.append((obs.copy(), r, info))
        if te or tr:
            break
    return rows, te, tr, info


@pytest.mark.parametrize("action_mode", ["torque", "angle"])
@pytest.mark.parametrize("observation_mode", ["sensors", "full_state"])
def test_check_env(action_mode: str, observation_mode: str) -> None:
    env = gym.make(ENV_ID, action_mode=action_mode, observation_mode=observation_mode)
    check_env(env.unwrapped, skip_render_check=True)
    mu = env.unwrapped.core.mu
    n = 17 if observation_mode == "sensors" else len(flex_rocket3d_v0.full_state_names3d(mu))
    assert env.observation_space.shape == (n,)
    assert env.action_space.shape == (2,)
    assert env.spec.max_episode_steps == 3600


def test_docstring_example() -> None:
    r = doctest.testmod(flex_rocket3d_v0, extraglobs={"np": np})
    assert r.attempted >= 5 and r.failed == 0


@pytest.mark.parametrize("action_mode", ["torque", "angle"])
def test_in_plane_flight_reproduces_the_planar_env(action_mode: str, cantilever_yaml) -> None:
    """With no yaw input and no crosswind, the 3-D env on the closed-form modes flies the
    planar env's flight: same pitch, altitude, root moment and (pitch-plane) observation to
    integration round-off (both integrate the same RK4 steps of two different kernels)."""
    e2 = gym.make("flexrocket/FlexRocket-v0", dispersion="off", action_mode=action_mode)
    e3 = gym.make(ENV_ID, dispersion="off", action_mode=action_mode, vehicle=str(cantilever_yaml))
    c2, c3 = PIDController.from_env(e2), PID3DController.from_env(e3)
    o2, i2 = e2.reset(seed=0)
    o3, i3 = e3.reset(seed=0)
    c2.reset()
    c3.reset()
    assert e3.unwrapped.core.substeps == 4
    d_th = d_m = d_obs = d_alt = 0.0
    m_max = 0.0
    for _ in range(1500):  # 30 s: through the kick, the turn and max-q
        a2, a3 = c2.act(o2[None])[0], c3.act(o3[None])[0]
        assert a3[1] == 0.0
        o2, r2, _, _, i2 = e2.step(a2)
        o3, r3, _, _, i3 = e3.step(a3)
        d_th = max(d_th, abs(i2["theta1_rad"] - i3["theta1_rad"]))
        d_m = max(d_m, abs(i2["root_moment_Nm"] - i3["root_moment_pitch_Nm"]))
        d_alt = max(d_alt, abs(i2["altitude_m"] - i3["altitude_m"]))
        d_obs = max(d_obs, float(np.max(np.abs(o2 - o3[:11]))))
        m_max = max(m_max, abs(i2["root_moment_Nm"]))
        assert i3["yaw_rad"] == 0.0 and i3["root_moment_yaw_Nm"] == 0.0
    # measured: 2e-10 rad, 1e-3 N m, 1e-8 m, 3e-8 (angle); 2e-9 rad, 0.2 N m, 7e-6 (torque)
    assert d_th < 1e-7
    assert d_m < 1e-4 * m_max
    assert d_alt < 1e-5
    assert d_obs < 1e-4
    assert abs(r2 - r3) < 1e-6


def _table_errors(src, n: int) -> np.ndarray:
    """Worst error of each block of the packed modal data (relative to the block's largest
    entry) at the midpoints between the rows of an ``n``-row table."""
    tab = modal_table(src, n, station_m=0.5 * src.vehicle.beam.length_m)
    tb = src.vehicle.propulsion.burn_time_s
    mu = src.vehicle.n_modes_total
    o = lx.modal_offsets(mu)
    out = np.empty(tab.flat.shape[1])
    worst = np.zeros(len(o) - 1)
    for k in range(n - 1):
        t = 0.5 * (tab.times[k] + tab.times[k + 1])
        j, f = table_coordinate(t, tb, 1.0, n)
        assert j == k and abs(f - 0.5) < 1e-12
        table_row(tab.flat, j, f, out)
        ref = src.flat(t)
        for b in range(len(o) - 1):
            s = slice(o[b], o[b + 1])
            den = np.max(np.abs(ref[s]))
            if den > 0:
                worst[b] = max(worst[b], np.max(np.abs(out[s] - ref[s])) / den)
    return worst


def test_modal_table_against_re_solving() -> None:
    """The env's table interpolation against the modal source itself: exact at the rows and
    for the mass-linear integrals (m1, s, I, E, P, D: the masses change linearly); second
    order in the spacing for the re-solved shapes of the non-uniform rocket."""
    v = load_vehicle3d("tank_aft_heavy_3d")
    src = modal_source(v, model_options("physical"), method="resolve")
    tab = modal_table(src, 9)
    out = np.empty(tab.flat.shape[1])
    j, f = table_coordinate(tab.times[3], v.propulsion.burn_time_s, 1.0, tab.n)
    table_row(tab.flat, j, f, out)
    assert np.allclose(out, src.flat(tab.times[3]), rtol=1e-12, atol=0)
    coarse, fine = _table_errors(src, 9), _table_errors(src, TABLE_ROWS)
    linear = [0, 1, 2, 6, 7, 8]  # m1, S0, I0, E, P, D
    assert fine[linear].max() < 1e-14
    # measured with the env's 33 rows: worst 4.3e-4 (geometric stiffness), 3.5e-4 (K),
    # 6.8e-5 (b); with 9 rows 12x larger (second order: 16x)
    assert fine.max() < 1e-3
    shape = [3, 4, 5, 9, 11]  # B, G, N, K, KGT
    assert np.all(coarse[shape] / fine[shape] > 8.0)
    # a 2 % faster burn is the nominal rocket 2 % later, extrapolated past the end
    tb = v.propulsion.burn_time_s
    j, f = table_coordinate(tb, tb, 1.02, tab.n)
    assert j == tab.n - 2 and abs(f - (1.0 + 0.02 * (tab.n - 1))) < 1e-12


def test_same_seed_same_trajectory_and_vector_env_equals_single() -> None:
    kw = dict(dispersion="dispersed")
    a = gym.make(ENV_ID, **kw)
    b = gym.make(ENV_ID, **kw)
    ca, cb = PID3DController.from_env(a), PID3DController.from_env(b)
    ra, *_ = fly(a, ca, 7, n=300)
    rb, *_ = fly(b, cb, 7, n=300)
    assert all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(ra, rb))
    rc, *_ = fly(b, cb, 8, n=300)
    assert not np.array_equal(ra[-1][0], rc[-1][0])
    # the native vector env: sub-env i is the single env with seed s + i
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    obs, _ = venv.reset(seed=6)
    ctrls = [PID3DController.from_env(a) for _ in range(3)]
    batch = PID3DController.from_env(venv)
    assert batch.n == 3
    for c in ctrls:
        c.reset()
    batch.reset()
    for _ in range(300):
        act = np.concatenate([c.act(o[None]) for c, o in zip(ctrls, obs)])
        assert np.array_equal(batch.act(obs), act)  # rows flown together = flown alone
        obs, rew, te, tr, infos = venv.step(act)
    assert np.array_equal(obs[1], ra[-1][0]) and rew[1] == ra[-1][1]
    with pytest.raises(ValueError, match=r"actions: expected shape \(3, 2\)"):
        venv.step(np.zeros((3, 1)))
    venv.close()


def test_torque_mode_keeps_both_axes_in_the_stops_and_rate_limit() -> None:
    # full torque tumbles the rocket: the load and attitude limits are opened for this test
    env = gym.make(
        ENV_ID,
        dispersion="off",
        attitude_error_limit_deg=180.0,
        bending_limit_Nm=1e9,
        qalpha_limit_Pa_rad=1e9,
    )
    env.reset(seed=0)
    lim = np.radians(env.unwrapped.task.theta2_limit_deg)
    rl = np.radians(env.unwrapped.task.rate_limit_degps)
    worst = np.zeros(4)
    for k in range(60):
        a = np.array([1.0, -1.0] if k < 30 else [-1.0, 1.0], np.float32)
        _, _, te, _, info = env.step(a)
        worst = np.maximum(
            worst,
            np.abs(
                [
                    info["theta2_rad"],
                    info["yaw_gimbal_rad"],
                    info["theta2_rate_radps"],
                    info["yaw_gimbal_rate_radps"],
                ]
            ),
        )
        assert not te
    # full torque drives each axis onto its stop (reached) and never beyond it
    assert worst[0] == pytest.approx(lim, rel=1e-12) and worst[1] == pytest.approx(lim, rel=1e-12)
    assert worst[2] <= rl * (1 + 1e-12) and worst[3] <= rl * (1 + 1e-12)


def test_pid_flies_a_crosswind_gust_in_both_planes() -> None:
    """A 15 m/s crosswind gust at max-q (pure Z, then 45 deg): the yaw channel holds the
    heading and the resultant root moment stays inside its limit; roll stays negligible."""
    env = gym.make(ENV_ID, dispersion="off")
    ctrl = PID3DController.from_env(env)
    peaks = []
    for az in (0.5 * np.pi, 0.25 * np.pi):
        ov = {
            "gust_amplitude_mps": 15.0,
            "gust_azimuth_rad": az,
            "gust_start_s": 32.0,
            "gust_duration_s": 3.0,
        }
        rows, te, tr, info = fly(env, ctrl, 0, options={"dispersion": ov})
        assert te and info["termination_reason"] == "burnout"
        yaw_err = max(abs(r[2]["yaw_error_rad"]) for r in rows)
        m_yaw = max(abs(r[2]["root_moment_yaw_Nm"]) for r in rows)
        assert 1e-4 < yaw_err < np.radians(2.0)
        assert m_yaw > 1e3
        assert max(abs(r[2]["roll_rate_radps"]) for r in rows) < 1e-3
        peaks.append(max(r[2]["root_moment_Nm"] for r in rows))
    assert max(peaks) < env.unwrapped.task.bending_limit_Nm


def test_pid_dispersed_episodes_reach_burnout() -> None:
    env = gym.make(ENV_ID, dispersion="dispersed")
    ctrl = PID3DController.from_env(env)
    for seed in (0, 1):
        _, te, _, info = fly(env, ctrl, 10_000 + seed)
        assert te and info["is_success"], info["termination_reason"]


def test_yaw_view_mirrors_the_pitch_plane() -> None:
    o = np.arange(17, dtype=np.float32) / 100.0
    v = yaw_view(o[None])[0]
    assert v[1] == -o[12] and v[2] == o[13] and v[6] == -o[14] and v[9] == o[11]
    assert v[8] == 0.0 and v[10] == o[10]
    assert v[0] == pytest.approx(-o[11] * 0.1 / (np.pi / 2))


def test_reward_is_the_sum_of_its_terms_and_divergence_ends_finite() -> None:
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([0.1, -0.1], np.float32))
    # each term against its docstring formula (non-default weights: tests/test_task_spec.py)
    t = env.task
    e = info["attitude_error_rad"] / np.radians(t.tracking_scale_deg)
    tau2 = info["gimbal_torque_Nm"] ** 2 + info["yaw_gimbal_torque_Nm"] ** 2
    exp = [
        t.w_tracking * np.exp(-(e**2)),
        -t.w_load * min(info["qalpha_Pa_rad"] / t.qalpha_limit_Pa_rad, 10) ** 2,
        -t.w_bending * min(info["root_moment_Nm"] / t.bending_limit_Nm, 10) ** 2,
        -t.w_effort * tau2 / t.torque_limit_Nm**2,
        0.0,
    ]
    names = ["reward_tracking", "reward_load", "reward_bending", "reward_effort"]
    got = [info[k] for k in names + ["reward_success"]]
    np.testing.assert_allclose(got, exp, rtol=1e-12, atol=1e-15)
    assert abs(info["reward_effort"]) > 0 and abs(r - sum(exp)) < 1e-12
    env.core.Y[0, lx.VEL] = np.nan
    obs, r, te, tr, info = env.step(np.zeros(2, np.float32))
    assert te and not tr and info["termination_reason"] == "diverged"
    assert np.isfinite(obs).all() and np.isfinite(r)
    env.reset(seed=0)
    env.core.Y[0, lx.QUAT] = np.nan  # a wrecked attitude: NaN errors in info, finite reward
    obs, r, te, tr, info = env.step(np.zeros(2, np.float32))
    assert te and info["termination_reason"] == "diverged"
    assert np.isfinite(obs).all() and np.isfinite(r)
    env.reset(seed=0)
    env.core.Y[0, lx.NQ0 : lx.NQ0 + 4] = 1e200  # a wrecked (finite) state
    obs, r, te, tr, info = env.step(np.zeros(2, np.float32))
    assert te and info["termination_reason"] in ("diverged", "bending_moment_limit")
    assert np.isfinite(obs).all() and np.isfinite(r)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"wind_speed_mps": -1.0}, "wind_speed_mps"),
        ({"bogus": 1}, "bogus: unknown keyword argument of FlexRocket3D-v0"),
        ({"action_mode": "force"}, "action_mode"),
        ({"vehicle": "no_such_vehicle_3d"}, "no_such_vehicle_3d"),
        ({"vehicle": "paper_high_flex"}, "'paper_high_flex' is not a 3-D vehicle"),
    ],
)
def test_bad_kwargs_name_the_field(kwargs, match) -> None:
    with pytest.raises((ConfigError, ValueError, FileNotFoundError), match=match):
        gym.make(ENV_ID, **kwargs)


def test_bad_actions_and_options() -> None:
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action: expected shape \(2,\)"):
        env.step(np.zeros(1, np.float32))
    with pytest.raises(ValueError, match="action: must be finite"):
        env.step(np.array([0.0, np.nan], np.float32))
    with pytest.raises(ValueError, match="gust_azimuth_rad"):
        env.reset(seed=0, options={"dispersion": {"gust_azimuth_rad": 99.0}})
    with pytest.raises(ValueError, match="'sensor_station': unknown"):
        env.reset(seed=0, options={"dispersion": {"sensor_station": 0.5}})


def test_flexrocket_evaluate_runs_the_3d_env(tmp_path: Path, capsys) -> None:
    from flexrocket_env.cli.evaluate import main

    out = tmp_path / "eval3d"
    argv = ["--env", ENV_ID, "--controller", "pid", "zero", "--episodes", "1", "--seed", "3"]
    assert main([*argv, "--dispersion", "dispersed", "--out", str(out), "--quiet"]) == 0
    rows = (out / "summary.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert head[:3] == ["controller", "episodes", "success_rate"]
    pid = dict(zip(head, rows[1].split(",")))
    zero = dict(zip(head, rows[2].split(",")))
    assert float(pid["success_rate"]) == 1.0 and float(zero["success_rate"]) == 0.0
    assert float(pid["attitude_rms_deg"]) >= float(pid["pitch_rms_deg"]) > 0.0
    ep = (out / "episodes.csv").read_text().splitlines()
    ep_pid = dict(zip(ep[0].split(","), ep[1].split(",")))
    att = float(pid["attitude_rms_deg"])
    assert float(ep_pid["attitude_rms_deg"]) == pytest.approx(att, rel=1e-5)
    # the two-axis LQR (agents.controllers.lqr3d) flies it on the full state
    out = tmp_path / "eval3d_lqr"
    argv = ["--env", ENV_ID, "--controller", "lqr", "--episodes", "1", "--seed", "3"]
    assert main([*argv, "--dispersion", "dispersed", "--out", str(out), "--quiet"]) == 0
    rows = (out / "summary.csv").read_text().splitlines()
    lqr = dict(zip(rows[0].split(","), rows[1].split(",")))
    assert lqr["controller"] == "lqr" and float(lqr["success_rate"]) == 1.0


def _reflect(y: np.ndarray, mu: int) -> np.ndarray:
    """The reflection y1 <-> z1 (and inertial Y <-> Z) of a 3-D state with the pitch gimbal
    at rest at zero: translations swap components, rotations swap and change sign
    (pseudo-vectors), the yaw gimbal becomes the pitch gimbal with the opposite sign, and
    pitch-plane modes become yaw-plane modes.  The mirror
    :func:`agents.controllers.observations.yaw_view` flies the yaw channel with."""
    M = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]])
    r = np.zeros_like(y)
    r[lx.POS : lx.POS + 3] = M @ y[lx.POS : lx.POS + 3]
    w, x, yy, z = y[lx.QUAT : lx.QUAT + 4]
    r[lx.QUAT : lx.QUAT + 4] = (w, -x, -z, -yy)  # M R(n, a) M = R(M n, -a)
    r[lx.VEL : lx.VEL + 3] = M @ y[lx.VEL : lx.VEL + 3]
    r[lx.OMG : lx.OMG + 3] = -M @ y[lx.OMG : lx.OMG + 3]
    r[lx.GYAW], r[lx.GPITCH] = -y[lx.GPITCH], -y[lx.GYAW]
    r[lx.GYAWD], r[lx.GPITCHD] = -y[lx.GPITCHD], -y[lx.GYAWD]
    n = mu // 2
    for off in (lx.NQ0, lx.NQ0 + mu):
        r[off : off + n], r[off + n : off + mu] = y[off + n : off + mu], y[off : off + n]
    return r


@pytest.mark.parametrize("mode", [lx.MODE_ACCEL, lx.MODE_TORQUE])
def test_kernel_is_symmetric_under_the_yaw_to_pitch_mirror(mode: int) -> None:
    """Independent check of the PID's yaw-channel mirror: with gravity and aerodynamics off
    (the only loads that tell the planes apart) the 3-D kernel commutes with the reflection
    y1 <-> z1 for a yaw-gimbal motion, to round-off.  A sign error in the mirror (rotations
    keep their sign, or delta_1 maps to +delta_2) breaks it at O(1).

    The gimbal sequence (delta_1 about y1, then delta_2 about the turned z axis) is not
    symmetric itself: the idle axis of the two systems coincides only at delta_1 = 0.  So the
    prescribed case (the idle axis locked, any delta_1) compares the state derivative and the
    driven axis's torque; the torque case (the idle axis free) is taken at delta_1 = 0."""
    from flexrocket_env.dynamics.kernel3d import rhs3d

    v = load_vehicle3d("paper_high_flex_3d")
    opts = model_options("physical", gravity="off", aero="off")
    src = modal_source(v, opts)
    p = lx.pack3d(v, opts)
    mu = v.n_modes_total
    rng = np.random.default_rng(5)
    for t in (3.0, 40.0):
        md = src.flat(t)
        y = lx.initial_state(mu)
        y[lx.POS : lx.POS + 3] = rng.normal(0, 100, 3)
        q = rng.normal(size=4)
        y[lx.QUAT : lx.QUAT + 4] = q / np.linalg.norm(q)
        y[lx.VEL : lx.VEL + 3] = rng.normal(0, 50, 3)
        y[lx.OMG : lx.OMG + 3] = rng.normal(0, 0.3, 3)
        # the pitch gimbal at rest at zero
        y[lx.GYAW], y[lx.GYAWD] = (0.05 if mode == lx.MODE_ACCEL else 0.0), -0.2
        y[lx.NQ0 :] = rng.normal(0, 0.02, 2 * mu)
        u = np.array([3.0, 0.0]) if mode == lx.MODE_ACCEL else np.array([2.0e3, 0.0])
        d, dr, tau, taur, w0 = (np.empty(y.size), np.empty(y.size), np.empty(2), np.empty(2),
                                np.zeros(3))  # fmt: skip
        rhs3d(t, y, p, md, mode, u, w0, d, tau)
        rhs3d(t, _reflect(y, mu), p, md, mode, -u[::-1], w0, dr, taur)
        expect = _reflect(d, mu)
        scale = np.abs(d).max()
        # measured: 1e-14 of the largest derivative; torques to 1e-15 relative
        assert np.abs(dr - expect).max() < 1e-11 * scale
        both = 2 if mode == lx.MODE_TORQUE else 1  # prescribed: only the driven axis
        assert np.allclose(taur[::-1][:both], -tau[:both], rtol=1e-10, atol=0.0)
        # and the mirror is not trivially satisfied: flipping the rotation signs breaks it
        bad = _reflect(y, mu)
        bad[lx.OMG : lx.OMG + 3] *= -1.0
        rhs3d(t, bad, p, md, mode, -u[::-1], w0, dr, taur)
        assert np.abs(dr - expect).max() > 1e-6 * scale
