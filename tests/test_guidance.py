"""PID guidance (agents/guidance.py, pipeline key ``guide: pid``): behaviour cloning."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env  # noqa: F401  (registers the env)

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

from agents.controllers.sb3 import SB3Controller  # noqa: E402
from agents.guidance import bc_error, clone, collect_pid, fit_vecnormalize  # noqa: E402
from flexrocket_env.cli.train import main  # noqa: E402
from flexrocket_env.config import ConfigError  # noqa: E402

ENV_ID = "flexrocket/FlexRocket-v0"
KW = {"action_mode": "torque", "dispersion": "dispersed"}


def test_collect_labels_are_the_pid_actions():
    from agents.evaluation import make_controller

    d = collect_pid(KW, 2, 400, seed=5)
    assert d.obs.shape == (200, 2, 11) and d.act.shape == (200, 2, 1)
    # sub-env 0 is the single env reset with seed 5, flown by the scalar PID
    pid, kw, _ = make_controller("pid", KW, {})
    env = gym.make(ENV_ID, **kw)
    obs, info = env.reset(seed=5)
    pid.reset()
    for k in range(200):
        a = pid.act(obs[None])[0]
        assert np.array_equal(d.obs[k, 0], obs) and np.array_equal(d.act[k, 0], a)
        obs, _, te, tr, info = env.step(a)
        assert not (te or tr)


def test_bc_reduces_action_error_and_loads(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.vec_adapter import make_native_vec_env

    d = collect_pid(KW, 4, 2000, seed=1, noise=0.005)
    venv = VecNormalize(make_native_vec_env(ENV_ID, 2, KW), gamma=0.99)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu")
    fit_vecnormalize(venv, d)
    o, _ = d.flat()
    assert np.allclose(venv.obs_rms.mean, o.mean(axis=0), atol=1e-5)
    before = bc_error(model, venv, d)
    clone(model, venv, d, epochs=5, batch_size=128, log_std=-4.0)
    after = bc_error(model, venv, d)
    assert after < 0.7 * before
    assert np.allclose(model.policy.log_std.detach().numpy(), -4.0)
    model.save(tmp_path / "m.zip")
    venv.save(str(tmp_path / "m_vecnormalize.pkl"))
    (tmp_path / "m_config.yaml").write_text(json.dumps({"algo": "ppo", "env_kwargs": KW}))
    ctrl = SB3Controller.load(tmp_path / "m.zip", trust_pickle=True)  # this test's own pickle
    env = gym.make(ENV_ID, **KW)
    obs, _ = env.reset(seed=1)
    a = ctrl.act(obs[None])[0]
    assert a.shape == (1,) and np.all(np.abs(a) <= 1.0)


def test_guide_key_in_pipeline(tmp_path):
    out = tmp_path / "g"
    hp = ["n_steps=64", "batch_size=64", "n_epochs=1", "eval_freq=1000", "n_eval_episodes=1"]
    hp += ["policy_kwargs.net_arch=[16,16]", "guide=pid", "bc_steps=1600", "bc_epochs=2"]
    hp += ["residual=null"]  # the package recipe is a PID residual
    argv = ["--algo", "ppo", "--timesteps", "128", "--n-envs", "2", "--seed", "3"]
    argv += ["--out", str(out), "--no-progress-bar", "--env-kwargs", "action_mode=torque"]
    assert main([*argv, "--hyperparams", *hp]) == 0
    stats = json.loads((out / "bc_stats.json").read_text())
    assert stats["bc_rmse"] < stats["bc_rmse_before"]
    assert (out / "bc_model_vecnormalize.pkl").is_file()
    assert (out / "bc_model_vecnormalize.npz").is_file()
    ctrl = SB3Controller.load(out / "bc_model.zip")
    assert ctrl.obs_stats is not None
    SB3Controller.load(out)  # the fine-tuned model


@pytest.mark.parametrize(
    "hp, words",
    [
        (["guide=lqr"], "guide"),
        (["guide=pid", "bc_steps=0"], "bc_steps"),
        (["guide=pid", "bc_noise=-1"], "bc_noise"),
    ],
)
def test_bad_guide_keys(hp, words):
    from agents.training import resolve_config

    with pytest.raises(ConfigError, match=words):
        resolve_config("ppo", hyperparams=hp)


def test_guide_needs_ppo():
    from agents.training import resolve_config

    with pytest.raises(ConfigError, match="ppo only"):
        resolve_config("sac", hyperparams=["guide=pid"])
