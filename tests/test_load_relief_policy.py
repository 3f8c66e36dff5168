"""The shipped load-relief policy (issue 17 item 2): a residual on ``pid_lr``, on FlexRocket-v1.

``agents/pretrained/flexrocket_v1_severe_load_relief.zip`` is an SB3 PPO policy whose output
is added to the nozzle command of the PID with load relief (``residual: pid_lr``), trained on
the ``severe`` design wind.  The 100-episode figures against pid, pid_lr and lqr are a
generated README block (``python tests/readme_figures.py load-relief``, slow), not a unit
test.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import flexrocket_env  # noqa: F401  (registers the envs)

pytest.importorskip("stable_baselines3")

import cloudpickle  # noqa: E402  (an SB3 dependency)

from agents.controllers.pid_lr import PIDLRController  # noqa: E402
from agents.controllers.residual import ResidualPIDVecEnv, make_pid  # noqa: E402
from agents.controllers.sb3 import SB3Controller, read_model_data  # noqa: E402
from agents.load_relief import ARSConfig, LinearResidual, save_policy  # noqa: E402
from agents.rollout import rollout  # noqa: E402
from agents.training import make_vec_env, resolve_config  # noqa: E402
from flexrocket_env.config import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "agents" / "pretrained" / "flexrocket_v1_severe_load_relief.zip"
V1 = "flexrocket/FlexRocket-v1"
KW = {"action_mode": "torque", "dispersion": "severe", "max_episode_steps": 60}


def _no_unpickling(*args, **kwargs):
    raise AssertionError("something was unpickled")


def test_zero_residual_on_pid_lr_is_pid_lr():
    """A zero residual flies exactly the batched pid_lr on v1 (same-step resets included)."""
    venv = ResidualPIDVecEnv(make_vec_env(V1, 2, KW, seed=7), KW, 1.0, 1.0, "pid_lr", V1)
    assert isinstance(venv.pid, PIDLRController)
    ref = make_vec_env(V1, 2, KW, seed=7)
    base = make_pid(KW, 2, "pid_lr", V1)
    obs, obs_ref = venv.reset(), ref.reset()
    n_done = 0
    for _ in range(130):  # > 2 episodes of 60 steps per sub-env
        a = base.act(obs_ref)
        obs, r, d, _ = venv.step(np.zeros((2, 1), np.float32))
        obs_ref, r_ref, d_ref, _ = ref.step(a)
        np.testing.assert_array_equal(obs, obs_ref)
        np.testing.assert_array_equal(r, r_ref)
        if d_ref.any():
            base.reset(d_ref)
            n_done += int(d_ref.sum())
    assert n_done == 4


def test_residual_base_and_env_are_validated():
    with pytest.raises(ConfigError, match="residual: must be one of"):
        make_pid(KW, 1, "lqr", V1)
    with pytest.raises(ConfigError, match="planar env"):
        make_pid(KW, 1, "pid_lr", "flexrocket/FlexRocket3D-v0")
    with pytest.raises(ConfigError, match="residual: must be one of"):
        resolve_config("ppo", hyperparams=["residual=lqr"])
    with pytest.raises(ConfigError, match="planar env"):
        resolve_config("ppo", env_id="flexrocket/FlexRocket3D-v0", hyperparams=["residual=pid"])
    with pytest.raises(ConfigError, match="n_top"):
        ARSConfig(n_delta=2, n_top=3)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("iterations", 0, r"iterations: must be a whole number in \[1, 1000\], got 0"),
        ("seed", 1.5, r"seed: must be a whole number in \[0, 2147483648\], got 1.5"),
        ("delta_std", 0.0, r"delta_std: must be a number in \(0.0, 1.0\], got 0.0"),
        ("learning_rate", True, r"learning_rate: must be a number in \(0.0, 10.0\], got True"),
        ("w_pitch", -1.0, r"w_pitch: must be a finite number >= 0, got -1.0"),
        ("load_weight", float("inf"), r"load_weight: must be a finite number >= 0, got inf"),
        ("base", "lqr", r"base: must be pid or pid_lr, got 'lqr'"),
    ],
)
def test_search_config_fields_are_checked(field, value, message):
    """agents.ars.check_search: one ConfigError naming the field and its range."""
    with pytest.raises(ConfigError, match=message):
        ARSConfig(**{field: value})


def test_saved_linear_policy_flies_as_searched(tmp_path):
    """The searched parameters written as an SB3 zip (net_arch=[]) fly the actions of the
    search's own batch controller (float32 head: 1e-6 of full torque)."""
    cfg = ARSConfig()
    rng = np.random.default_rng(0)
    stats = {"mean": rng.normal(size=11), "var": rng.uniform(0.5, 2, 11)}
    stats |= {"epsilon": 1e-8, "clip_obs": 10.0}
    theta = 0.3 * rng.normal(size=12)
    path = save_policy(theta, stats, cfg, [], tmp_path / "lr", "test")
    venv = gym.make_vec(V1, num_envs=2, vectorization_mode="vector_entry_point", **KW)
    ctrl = SB3Controller.load(path, env=venv, n=2)
    ref = LinearResidual(cfg, np.repeat(theta[None], 2, axis=0), stats)
    obs, _ = venv.reset(seed=[3, 4])
    ctrl.reset()
    ref.reset()
    for _ in range(40):
        a, b = ctrl.act(obs), ref.act(obs)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)
        obs, *_ = venv.step(b)
    assert np.abs(ctrl.policy_action(obs)).max() > 0.05  # a non-trivial residual


def test_shipped_policy_is_safe_names_its_base_and_flies(monkeypatch):
    """No pickle in the files, the config names pid_lr and the v1 severe task, and two
    rockets from one unseen seed fly the same first 60 steps (the controller acts row by
    row), with the residual on: the actions differ from pid_lr's."""
    data = read_model_data(MODEL)
    assert not [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    with zipfile.ZipFile(MODEL) as z:
        assert not [n for n in z.namelist() if n.endswith(".pkl")]
    cfg = yaml.safe_load(MODEL.with_name(MODEL.stem + "_config.yaml").read_text())
    hp = cfg["hyperparams"]
    assert cfg["env_id"] == V1 and hp["residual"] == "pid_lr"
    assert hp["env_kwargs"]["dispersion"] == "severe" and cfg["seed"] >= 1000
    venv = gym.make_vec(V1, num_envs=2, vectorization_mode="vector_entry_point", **KW)
    for mod in (pickle, cloudpickle):
        monkeypatch.setattr(mod, "loads", _no_unpickling)
        monkeypatch.setattr(mod, "load", _no_unpickling)
    ctrl = SB3Controller.load(MODEL, env=venv, n=2)
    monkeypatch.undo()
    assert isinstance(ctrl.pid, PIDLRController) and ctrl.name.endswith("+pid_lr")
    ep = rollout(venv, ctrl, seed=[123, 123])
    assert ep.returns[0] == ep.returns[1] and ep.steps.tolist() == [60, 60]
    obs, _ = venv.reset(seed=[5, 5])
    ctrl.reset()
    base = make_pid(KW, 2, "pid_lr", V1)
    res = ctrl.policy_action(obs)
    assert np.all(np.abs(res) > 0) and np.all(np.abs(res) < 1)  # a residual, not saturated
    np.testing.assert_allclose(ctrl.act(obs), base.act(obs), atol=0.05)
