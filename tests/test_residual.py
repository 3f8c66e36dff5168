"""Residual policies on the PID (``residual: pid``): wrapper, training, reload, errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import yaml

import flexrocket_env  # noqa: F401  (registers the env)

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

from agents.controllers.residual import ResidualPIDVecEnv, make_pid  # noqa: E402
from agents.controllers.sb3 import SB3Controller  # noqa: E402
from agents.training import make_vec_env, resolve_config  # noqa: E402
from flexrocket_env.cli.train import main  # noqa: E402
from flexrocket_env.config import ConfigError  # noqa: E402

ENV_ID = "flexrocket/FlexRocket-v0"
KW = {"action_mode": "torque", "dispersion": "dispersed", "max_episode_steps": 120}
FAST = [
    "residual=pid",
    "residual_scale_deg=0.5",
    "residual_filter_hz=2.0",
    "n_steps=250",
    "batch_size=250",
    "n_epochs=2",
    "eval_freq=1000",
    "n_eval_episodes=2",
    "checkpoint_freq=1000",
    "reward_threshold=null",
    "policy_kwargs.net_arch=[16,16]",
]


@pytest.mark.parametrize("mode", ["torque", "angle"])
def test_zero_residual_is_the_pid(mode):
    """With a zero residual the wrapper flies exactly the batched PID (same-step resets)."""
    kw = {**KW, "action_mode": mode}
    venv = ResidualPIDVecEnv(make_vec_env(ENV_ID, 3, kw, seed=11), kw, 1.0, 2.0)
    ref = make_vec_env(ENV_ID, 3, kw, seed=11)
    pid = make_pid(kw, 3)
    obs, obs_ref = venv.reset(), ref.reset()
    pid.reset()
    n_done = 0
    for _ in range(300):  # > 2 episodes of 120 steps per sub-env
        a = pid.act(obs_ref)
        obs, r, d, _ = venv.step(np.zeros((3, 1), np.float32))
        obs_ref, r_ref, d_ref, _ = ref.step(a)
        np.testing.assert_array_equal(obs, obs_ref)
        np.testing.assert_array_equal(r, r_ref)
        np.testing.assert_array_equal(d, d_ref)
        if d_ref.any():
            pid.reset(d_ref)
            n_done += int(d_ref.sum())
    assert n_done >= 6


def test_residual_filter_is_a_unit_dc_low_pass():
    from agents.controllers.residual import residual_filter

    f = residual_filter(1.0, 0.02)
    y = [f(1.0) for _ in range(500)]
    assert abs(y[-1] - 1.0) < 1e-9 and abs(y[0]) < 0.01
    assert residual_filter(None, 0.02) is None


def test_residual_shifts_the_command():
    """A residual of +1 adds residual_scale_deg to the PID's nozzle-angle command."""
    kw = {**KW, "action_mode": "angle"}
    venv = ResidualPIDVecEnv(make_vec_env(ENV_ID, 2, kw, seed=2), kw, 0.5)
    obs = venv.reset()
    pid = make_pid(kw, 2)
    lim = np.radians(6.0)
    expected = np.clip(pid.act(obs)[:, 0] + np.radians(0.5) / lim, -1, 1)
    sent = {}
    step_async = venv.venv.step_async
    venv.venv.step_async = lambda a: (sent.setdefault("a", a), step_async(a))
    venv.step(np.ones((2, 1), np.float32))
    np.testing.assert_allclose(sent["a"][:, 0], expected, rtol=1e-6)


def test_residual_trains_saves_reloads_and_matches_the_wrapper(tmp_path):
    """2,000 steps train; SB3Controller rebuilds PID + residual from config.yaml, and its
    scalar actions equal the training wrapper's on the same episode."""
    out = tmp_path / "res"
    argv = ["--algo", "ppo", "--timesteps", "2000", "--n-envs", "2", "--seed", "3"]
    argv += ["--out", str(out), "--no-progress-bar", "--env-kwargs", "action_mode=torque"]
    assert main([*argv, "--hyperparams", *FAST]) == 0
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["hyperparams"]["residual"] == "pid"
    ctrl = SB3Controller.load(out, env=gym.make(ENV_ID, action_mode="torque"))
    assert ctrl.pid is not None and ctrl.name.endswith("+pid")

    # the scalar path against the VecEnv wrapper driven by the same policy
    kw = {"action_mode": "torque", "dispersion": "dispersed", "max_episode_steps": 200}
    venv = ResidualPIDVecEnv(make_vec_env(ENV_ID, 1, kw, seed=21), kw, 0.5, 2.0)
    sent = []
    step_async = venv.venv.step_async
    venv.venv.step_async = lambda a: (sent.append(np.array(a)), step_async(a))
    obs_v = venv.reset()
    env = gym.make(ENV_ID, **kw)
    obs, info = env.reset(seed=21)
    ctrl.reset()
    for _ in range(200):
        np.testing.assert_array_equal(obs, obs_v[0])
        a = ctrl.act(obs[None])[0]
        res = ctrl.policy_action(obs_v[:1])
        obs_v, _, d, _ = venv.step(res.reshape(1, 1))
        np.testing.assert_allclose(a, sent[-1][0], rtol=0, atol=1e-7)
        obs, _, te, tr, info = env.step(a)
        if te or tr:
            assert d[0]
            break
    # zero policy output: the controller is the PID
    from agents.evaluation import make_controller

    pid, _, _ = make_controller("pid", {"action_mode": "torque"}, {})
    ctrl.policy_action = lambda o: np.zeros((len(o), 1), np.float32)
    env = gym.make(ENV_ID, action_mode="torque", dispersion="dispersed")
    obs, info = env.reset(seed=5)
    ctrl.reset()
    pid.reset()
    for _ in range(300):
        a = ctrl.act(obs[None])[0]
        np.testing.assert_array_equal(a, pid.act(obs[None])[0])
        obs, _, te, tr, info = env.step(a)
        if te or tr:
            break


def test_evaluate_runs_a_residual_policy(tmp_path):
    """``flexrocket evaluate --controller RUN`` flies the PID + residual with no extra flags."""
    from agents.evaluation import evaluate

    out = tmp_path / "res"
    argv = ["--algo", "ppo", "--timesteps", "1000", "--n-envs", "2", "--seed", "4"]
    argv += ["--out", str(out), "--no-progress-bar", "--env-kwargs", "action_mode=torque"]
    assert main([*argv, "--hyperparams", *FAST]) == 0
    (s,) = evaluate([str(out)], 1, 0, {"action_mode": "torque", "dispersion": "nominal"})
    assert s.config["env_kwargs"]["observation_mode"] == "sensors"
    assert s.episodes[0].t_end_s > 1.0

    # one row per rocket (montecarlo): the rows' PID and filter states are independent
    c2 = SB3Controller.load(out, n=2)
    assert c2.pid.n == 2 and c2.residual_filter.n == 2
    envs = [gym.make(ENV_ID, action_mode="torque", dispersion="dispersed") for _ in range(2)]
    obs = np.stack([e.reset(seed=s)[0] for e, s in zip(envs, (1, 2))])
    c2.reset()
    together = []
    for _ in range(50):
        a = c2.act(obs)
        together.append(a[1])
        obs = np.stack([e.step(x)[0] for e, x in zip(envs, a)])
    c1 = SB3Controller.load(out)
    env = gym.make(ENV_ID, action_mode="torque", dispersion="dispersed")
    o, _ = env.reset(seed=2)
    c1.reset()
    for k in range(50):
        a = c1.act(o[None])[0]
        np.testing.assert_array_equal(a, together[k])
        o = env.step(a)[0]


@pytest.mark.parametrize(
    "hp, words",
    [
        (["residual=lqr"], "residual: must be one of"),
        (["residual=pid", "residual_scale_deg=0"], "residual_scale_deg"),
        (["residual=pid", "residual_scale_deg=fast"], "residual_scale_deg"),
        (["residual=pid", "residual_filter_hz=-1"], "residual_filter_hz"),
        (["residual=pid", "guide=pid"], "exclude each other"),
    ],
)
def test_bad_residual_keys(hp, words):
    with pytest.raises(ConfigError, match=words):
        resolve_config("ppo", hyperparams=hp)


def test_residual_needs_sensors():
    with pytest.raises(ConfigError, match="sensors"):
        resolve_config(
            "ppo",
            hyperparams=["residual=pid"],
            env_kwargs=["observation_mode=full_state"],
        )
