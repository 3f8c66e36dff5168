"""The shipped stand-alone autopilot (issue 17 item 1): no PID inside, safe to load, flies.

``agents/pretrained/flexrocket_v0_torque_standalone.zip`` is an SB3 PPO MLP over the last 16
sensors observations, distilled from the shipped residual policy by DAgger
(:mod:`agents.distillation`).  The 100-episode figures are a command in the README, not a
unit test (minutes of CPU).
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

from agents.controllers.sb3 import SB3Controller, read_model_data  # noqa: E402
from agents.distillation import DistillConfig, FrameStack  # noqa: E402
from agents.rollout import rollout  # noqa: E402
from flexrocket_env.config import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "agents" / "pretrained" / "flexrocket_v0_torque_standalone.zip"
ENV_ID = "flexrocket/FlexRocket-v0"


def _no_unpickling(*args, **kwargs):
    raise AssertionError("something was unpickled")


def test_standalone_holds_no_pickle_and_no_pid(monkeypatch):
    data = read_model_data(MODEL)
    assert not [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    with zipfile.ZipFile(MODEL) as z:
        assert not [n for n in z.namelist() if n.endswith(".pkl")]
    cfg = yaml.safe_load(MODEL.with_name(MODEL.stem + "_config.yaml").read_text())
    hp = cfg["hyperparams"]
    assert cfg["env_id"] == ENV_ID and "residual" not in hp and hp["frame_stack"] == 16
    env = gym.make(ENV_ID)  # first: numba's kernel cache is read with pickle
    for mod in (pickle, cloudpickle):
        monkeypatch.setattr(mod, "loads", _no_unpickling)
        monkeypatch.setattr(mod, "load", _no_unpickling)
    ctrl = SB3Controller.load(MODEL, env=env)
    assert ctrl.pid is None and ctrl.residual_filter is None  # the network flies alone
    assert ctrl.model.observation_space.shape == (16 * 11,)


def test_standalone_flies_an_unseen_episode_deterministically():
    """One dispersed episode from a seed outside the training's, flown by two rockets side
    by side (the controller acts row by row): the same flight, reaching burnout."""
    venv = gym.make_vec(
        ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", dispersion="dispersed"
    )
    ctrl = SB3Controller.load(MODEL, env=venv, n=2)
    ep = rollout(venv, ctrl, seed=[123, 123])
    assert ep.returns[0] == ep.returns[1] and ep.steps.tolist() == [3500, 3500]
    assert ep.success.all()
    assert DistillConfig().seed > 123 + 10**6  # the training's seeds start far above


def test_frame_stack_matches_the_controller_and_bad_configs_are_errors():
    fs = FrameStack(2, 3, 2)
    x1 = fs.push(np.ones((2, 2), np.float32))
    assert x1.tolist() == [[0, 0, 0, 0, 1, 1]] * 2  # oldest first, zeros before the first
    x2 = fs.push(2 * np.ones((2, 2), np.float32))
    assert x2[0].tolist() == [0, 0, 1, 1, 2, 2]
    fs.reset(np.array([True, False]))
    assert fs.buf[0].sum() == 0 and fs.buf[1].sum() == 6
    with pytest.raises(ConfigError, match="frame_stack"):
        DistillConfig(frame_stack=0)
    with pytest.raises(ConfigError, match="net_arch"):
        DistillConfig(net_arch=())


def test_action_stack_feeds_the_policy_its_own_last_actions():
    """``action_stack: j``: the input is the stacked frames, then the last j actions the
    controller returned (oldest first, zeros after a reset); bad values are errors."""
    from stable_baselines3 import PPO

    from agents.distillation import _Spaces

    box = gym.spaces.Box(-np.inf, np.inf, (2 * 11 + 2,), np.float32)
    model = PPO("MlpPolicy", _Spaces(box, gym.spaces.Box(-1, 1, (1,), np.float32)), device="cpu")
    cfg = {"hyperparams": {"frame_stack": 2, "action_stack": 2}}
    ctrl = SB3Controller(model, None, cfg, n=2)
    seen = []
    predict = model.predict
    model.predict = lambda x, deterministic: (seen.append(x.copy()), predict(x, deterministic))[1]
    obs = np.ones((2, 11), np.float32)
    a1 = ctrl.act(obs)
    a2 = ctrl.act(2 * obs)
    assert seen[0][-2:].tolist() == [0, 0] and seen[2][-2:].tolist() == [0, a1[0, 0]]
    assert seen[2][:22].tolist() == [1] * 11 + [2] * 11
    ctrl.act(obs)
    assert seen[4][-2:].tolist() == [a1[0, 0], a2[0, 0]]
    ctrl.reset(np.array([True, False]))
    ctrl.act(obs)
    assert seen[6][-2:].tolist() == [0, 0] and seen[7][-2:].tolist() != [0, 0]
    with pytest.raises(ConfigError, match="action_stack"):
        SB3Controller(model, None, {"hyperparams": {"action_stack": -1}})
    with pytest.raises(ConfigError, match="action_stack"):
        DistillConfig(action_stack=65)
    with pytest.raises(ConfigError, match="teacher"):
        DistillConfig(teacher="lqr")
    with pytest.raises(ConfigError, match="teacher_config"):
        DistillConfig(teacher_config="pid")
