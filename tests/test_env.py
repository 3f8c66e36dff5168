"""FlexRocket-v0 single env: API contracts, determinism, reward sum, episode end, feasibility."""

from __future__ import annotations

import doctest
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env  # noqa: F401  (registers the env)
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.envs import flex_rocket_v0

ENV_ID = "flexrocket/FlexRocket-v0"

#: PD on the pitch error (rad -> rad of nozzle) that flies the default task in both modes
KP, KD = 1.0, 0.3
#: inner angle servo of the torque mode: natural frequency (rad/s), damping ratio
SERVO_WN, SERVO_ZETA = 30.0, 1.0


def pd_action(env: gym.Env, obs: np.ndarray) -> np.ndarray:
    """theta2_cmd = -KP e + KD gyro from the sensor observation (documented scales)."""
    task = env.unwrapped.task
    lim = np.radians(task.theta2_limit_deg)
    err, gyro = obs[9] * 0.1, obs[1] * 0.1
    cmd = float(np.clip(-KP * err + KD * gyro, -lim, lim))
    if task.action_mode == "angle":
        return np.array([cmd / lim], dtype=np.float32)
    j2 = env.unwrapped.core.p0[ix.J2]
    th2, th2d = obs[6] * lim, obs[7] * np.radians(task.rate_limit_degps)
    tau = j2 * SERVO_WN**2 * (cmd - th2) - 2 * SERVO_ZETA * j2 * SERVO_WN * th2d
    return np.array([np.clip(tau / task.torque_limit_Nm, -1, 1)], dtype=np.float32)


def run(env: gym.Env, policy, seed: int, n: int = 10_000):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, te, tr, info = env.step(policy(env, obs))
        out.append(obs)
        if te or tr:
            break
    return np.array(out), te, tr, info


def test_import_is_light():
    code = (
        "import sys, flexrocket_env, gymnasium; "
        "print('numba' in sys.modules, 'matplotlib' in sys.modules, "
        "'flexrocket/FlexRocket-v0' in gymnasium.registry)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    # importing the package registers the env without loading numba or matplotlib
    assert out == ["False", "False", "True"]


def test_make_with_module_prefix_without_import():
    code = (
        "import gymnasium as gym; "
        "e = gym.make('flexrocket_env:flexrocket/FlexRocket-v0'); "
        "print(e.spec.max_episode_steps, e.reset(seed=0)[0].shape)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
    assert out == "3600 (11,)"


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"action_mode": "angle"},
        {"observation_mode": "full_state"},
        {"dispersion": "dispersed", "action_mode": "angle"},
    ],
)
def test_gymnasium_check_env_no_warnings(kwargs):
    from gymnasium.utils.env_checker import check_env

    from flexrocket_env.envs.render import headless_reason

    env = gym.make(ENV_ID, **kwargs).unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(env)
    msgs = [str(w.message) for w in rec]
    if headless_reason() is not None:
        # check_env renders every declared mode: render_mode="human" without a display warns
        # (once) that it draws nothing (tests/test_render.py); nothing else may warn
        assert len(msgs) == 1 and "render_mode='human'" in msgs[0], msgs
        msgs = []
    assert msgs == []


@pytest.mark.parametrize("kwargs", [{}, {"action_mode": "angle", "observation_mode": "full_state"}])
def test_sb3_check_env_no_warnings(kwargs):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    assert [str(w.message) for w in rec] == []


def test_spaces():
    env = gym.make(ENV_ID)
    assert env.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    assert env.observation_space.shape == (11,)
    full = gym.make(ENV_ID, observation_mode="full_state")
    mu = full.unwrapped.core.mu
    assert full.observation_space.shape == (ix.state_size(mu) + 3,)
    assert len(flex_rocket_v0.full_state_names(mu)) == ix.state_size(mu) + 3


@pytest.mark.parametrize("mode", ["torque", "angle"])
def test_same_seed_same_trajectory_bit_for_bit(mode):
    a, *_ = run(gym.make(ENV_ID, action_mode=mode, dispersion="dispersed"), pd_action, 7, 300)
    b, *_ = run(gym.make(ENV_ID, action_mode=mode, dispersion="dispersed"), pd_action, 7, 300)
    c, *_ = run(gym.make(ENV_ID, action_mode=mode, dispersion="dispersed"), pd_action, 8, 300)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_reward_terms_follow_the_docstring():
    """Each reward term against its docstring formula from the info values (default weights;
    non-default weights, the caps and the limits: tests/test_task_spec.py), the reward their
    sum.  (A check of the sum alone could not see a wrong weight or formula.)"""
    env = gym.make(ENV_ID, dispersion="dispersed")
    t = env.unwrapped.task
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    seen = 0
    for _ in range(400):
        act = pd_action(env, obs) + rng.normal(0, 0.05, 1).astype(np.float32)
        obs, r, te, tr, info = env.step(np.clip(act, -1, 1))
        e = info["pitch_error_rad"] / np.radians(t.tracking_scale_deg)
        exp = {
            "reward_tracking": t.w_tracking * np.exp(-(e**2)),
            "reward_load": -t.w_load * min(info["qalpha_Pa_rad"] / t.qalpha_limit_Pa_rad, 10) ** 2,
            "reward_bending": -t.w_bending
            * min(abs(info["root_moment_Nm"]) / t.bending_limit_Nm, 10) ** 2,
            "reward_effort": -t.w_effort * (info["gimbal_torque_Nm"] / t.torque_limit_Nm) ** 2,
            "reward_success": t.w_success if info["is_success"] else 0.0,
        }
        assert sorted(k for k in info if k.startswith("reward_")) == sorted(exp)
        for k, v in exp.items():
            assert info[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
        assert r == pytest.approx(sum(exp.values()), abs=1e-12)
        seen += 1
        if te or tr:
            break
    assert seen > 100


def test_truncation_is_the_time_limit():
    env = gym.make(ENV_ID, max_episode_steps=20)
    obs, _ = env.reset(seed=0)
    for k in range(20):
        obs, r, te, tr, info = env.step(pd_action(env, obs))
        assert not te
        assert tr == (k == 19)


@pytest.mark.parametrize("dispersion", ["off", "nominal"])
def test_zero_action_tumbles_terminated(dispersion):
    env = gym.make(ENV_ID, dispersion=dispersion)
    obs, te, tr, info = run(env, lambda e, o: np.zeros(1, np.float32), 0)
    assert te and not tr
    assert info["termination_reason"] == "attitude_error_limit"
    assert not info["is_success"]
    assert info["time_s"] < 15.0


def test_paper_gimbal_profile_open_loop_tumbles():
    # Eqs. 69-70's first segment theta2 = 2.618e-3 t, commanded open loop (angle mode)
    env = gym.make(ENV_ID, action_mode="angle", dispersion="off")
    lim = np.radians(6.0)

    def paper(e, o):
        t = e.unwrapped.core.T[0]
        return np.array([min(2.618e-3 * t, lim) / lim], np.float32)

    _, te, tr, info = run(env, paper, 0)
    assert te and not tr
    assert info["termination_reason"] == "attitude_error_limit"
    assert info["time_s"] < 20.0


@pytest.mark.parametrize("mode", ["torque", "angle"])
@pytest.mark.parametrize("seed", [0, 1])
def test_pd_autopilot_reaches_burnout(mode, seed):
    env = gym.make(ENV_ID, action_mode=mode)
    obs, te, tr, info = run(env, pd_action, seed)
    assert te and not tr
    assert info["termination_reason"] == "burnout"
    assert info["is_success"] and info["reward_success"] == 100.0
    assert info["time_s"] == pytest.approx(70.0)
    assert np.isfinite(obs).all()


def test_bad_actions():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match="action"):
            env.step(np.array([bad], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, np.float32))
    # out-of-range actions are clipped to [-1, 1]
    a = gym.make(ENV_ID).unwrapped
    b = gym.make(ENV_ID).unwrapped
    a.reset(seed=1)
    b.reset(seed=1)
    for _ in range(5):
        oa = a.step(np.array([5.0], np.float32))[0]
        ob = b.step(np.array([1.0], np.float32))[0]
    assert np.array_equal(oa, ob)


def test_divergence_ends_with_reason_and_finite_obs():
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    env.core.Y[0, ix.NQ0 + 1] = 1e200  # a wrecked state
    env.core.Y[0, ix.NQ0 + 3] = 1e200
    obs, r, te, tr, info = env.step(np.zeros(1, np.float32))
    assert te and info["termination_reason"] in ("diverged", "bending_moment_limit")
    assert np.isfinite(obs).all() and np.isfinite(r)
    env.reset(seed=0)
    env.core.Y[0, ix.U1] = np.nan
    obs, r, te, tr, info = env.step(np.zeros(1, np.float32))
    assert te and info["termination_reason"] == "diverged"
    assert np.isfinite(obs).all()


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"control_hz": 0.0}, "control_hz"),
        ({"substeps": -1}, "substeps"),
        ({"substeps": 2.5}, "substeps"),
        ({"action_mode": "force"}, "action_mode"),
        ({"observation_mode": "pixels"}, "observation_mode"),
        ({"dispersion": "wild"}, "dispersion"),
        ({"theta2_limit_deg": -1.0}, "theta2_limit_deg"),
        ({"sensor_station": 1.5}, "sensor_station"),
        ({"vehicle": "no_such_rocket"}, "vehicle"),
        ({"model": "toy"}, "model"),
        ({"bogus": 1}, "bogus"),
        ({"pitch_kick_end_s": 1.0}, "pitch_kick_end_s"),
    ],
)
def test_kwargs_are_validated(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make(ENV_ID, **kwargs)


def test_render_mode_validated():
    with pytest.raises(ValueError, match="render_mode"):
        flex_rocket_v0.FlexRocketEnv(render_mode="ascii")


def test_render_rgb_array():
    pytest.importorskip("matplotlib")
    env = gym.make(ENV_ID, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    for _ in range(10):
        obs, *_ = env.step(pd_action(env, obs))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 5  # something is drawn
    env.close()


def test_docstring_example_runs():
    res = doctest.testmod(flex_rocket_v0, verbose=False)
    assert res.attempted > 0 and res.failed == 0


def test_automatic_substeps_resolve_the_highest_mode():
    """substeps=0 (default) picks the RK4 step from the vehicle's highest free-flight mode."""
    from flexrocket_env.config import load_vehicle
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.dynamics.frequencies import free_flight_hz
    from flexrocket_env.dynamics.params import PHYSICAL
    from flexrocket_env.envs.task import auto_substeps

    for name, expected in (("paper_high_flex", 4), ("paper_low_flex", 23), ("paper_rigid", 2)):
        p = ix.pack(load_vehicle(name), PHYSICAL)
        n = auto_substeps(p, 0.02)
        assert n == expected
        f = free_flight_hz(p, 70.0)
        if f.size:  # omega h within 0.85, and one step fewer would exceed it
            w = 2 * np.pi * f.max()
            assert w * 0.02 / n <= 0.85 < w * 0.02 / (n - 1)
    # the stiff rocket, which diverged in 0.26 s with a fixed 4 substeps, now flies level
    env = gym.make(ENV_ID, vehicle="paper_low_flex", dispersion="off")
    env.reset(seed=0)
    for _ in range(50):
        *_, te, tr, info = env.step(np.zeros(1, dtype=np.float32))
        assert not te, info["termination_reason"]
    assert abs(info["root_moment_Nm"]) < 1e4
