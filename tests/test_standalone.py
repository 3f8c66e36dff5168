"""The shipped stand-alone autopilot (issue 17 item 1): no PID inside, safe to load, flies.

``agents/pretrained/flexrocket_v0_torque_standalone.zip`` is a linear SB3 PPO policy
(``net_arch=[]``) over the last 4 sensors observations, its own last 3 actions and the frames
times the burn-fraction entry (an ARX law with a gain schedule), fitted by least squares to a
PID teacher (:mod:`agents.distillation` ``--fit lstsq``).  The 100-episode figures are a
command in the README, not a unit test (minutes of CPU).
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
    assert cfg["env_id"] == ENV_ID and "residual" not in hp and hp["frame_stack"] == 4
    assert hp["action_stack"] == 3 and hp["frame_padding"] == "first"
    assert hp["frame_products"] == "time_to_burnout_fraction"
    env = gym.make(ENV_ID)  # first: numba's kernel cache is read with pickle
    for mod in (pickle, cloudpickle):
        monkeypatch.setattr(mod, "loads", _no_unpickling)
        monkeypatch.setattr(mod, "load", _no_unpickling)
    ctrl = SB3Controller.load(MODEL, env=env)
    assert ctrl.pid is None and ctrl.residual_filter is None  # the network flies alone
    assert ctrl.model.observation_space.shape == (4 * 11 + 3 + 4 * 11,)
    assert ctrl.model.policy.net_arch == []  # linear: the action head is the network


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


def test_standalone_flies_like_its_teacher():
    """The ARX fit flies an unseen dispersed episode as its PID teacher does (pitch RMS
    within 5 %, peak root moment within 5 %), and its teacher tracks better than the PID."""
    from agents.controllers.pid import PIDConfig, PIDController
    from agents.evaluation import episode_results

    teacher_cfg = MODEL.with_name(MODEL.stem + "_teacher.yaml")
    cfg = yaml.safe_load(MODEL.with_name(MODEL.stem + "_config.yaml").read_text())
    assert cfg["hyperparams"]["distillation"]["teacher_config"].endswith(teacher_cfg.name)
    kw = {"action_mode": "torque", "dispersion": "dispersed"}

    def fly(make):
        venv = gym.make_vec(ENV_ID, num_envs=1, vectorization_mode="vector_entry_point", **kw)
        (ep,) = episode_results(venv, make(venv), [456])
        venv.close()
        return ep

    sa = fly(lambda v: SB3Controller.load(MODEL, env=v))
    te = fly(lambda v: PIDController.from_env(v, PIDConfig.load(str(teacher_cfg))))
    pid = fly(lambda v: PIDController.from_env(v))
    assert sa.success and te.success and pid.success
    assert abs(sa.pitch_rms_deg / te.pitch_rms_deg - 1) < 0.05
    assert abs(sa.max_bending_frac / te.max_bending_frac - 1) < 0.05
    assert te.pitch_rms_deg < pid.pitch_rms_deg


def test_first_padding_and_products_match_the_training_inputs():
    """``frame_padding: first`` and ``frame_products``: the controller's input rows are the
    distillation's (:func:`agents.distillation.student_inputs`), the layout frames, actions,
    frames times the newest entry; a reset pads again; bad values are errors."""
    from stable_baselines3 import PPO

    from agents.controllers.sb3 import SpacesEnv
    from agents.distillation import student_inputs

    k, j = 2, 1
    box = gym.spaces.Box(-np.inf, np.inf, (2 * k * 11 + j,), np.float32)
    model = PPO("MlpPolicy", SpacesEnv(box, gym.spaces.Box(-1, 1, (1,), np.float32)), device="cpu")
    hp = {"frame_stack": k, "action_stack": j, "frame_padding": "first"}
    hp["frame_products"] = "time_to_burnout_fraction"
    ctrl = SB3Controller(model, None, {"hyperparams": hp}, n=2)
    seen = []
    predict = model.predict
    model.predict = lambda x, deterministic: (seen.append(x.copy()), predict(x, deterministic))[1]
    frames, acts = FrameStack(2, k, 11, "first"), FrameStack(2, j, 1)
    rng = np.random.default_rng(0)
    for step in range(3):
        if step == 2:
            ctrl.reset(np.array([True, False]))
            frames.reset(np.array([True, False]))
            acts.reset(np.array([True, False]))
        obs = rng.standard_normal((2, 11)).astype(np.float32)
        a = ctrl.act(obs)
        want = student_inputs(frames, acts, obs, 10)
        acts.push(a)
        assert np.array_equal(np.stack(seen[-2:]), want), step
        if step in (0, 2):  # padding: the first frame repeated, the products of both frames
            assert np.array_equal(want[0, :11], obs[0]) and np.array_equal(want[0, 11:22], obs[0])
            assert np.allclose(want[0, 23:34], obs[0] * obs[0, 10])
    with pytest.raises(ConfigError, match="frame_padding"):
        SB3Controller(model, None, {"hyperparams": {"frame_padding": "last"}})
    with pytest.raises(ConfigError, match="frame_products"):
        SB3Controller(model, None, {"hyperparams": {"frame_products": "time"}})
    with pytest.raises(ConfigError, match="frame_products"):
        DistillConfig(frame_products="time")
    with pytest.raises(ConfigError, match="net_arch"):
        DistillConfig(fit="lstsq")  # the default net_arch is not linear
    with pytest.raises(ConfigError, match="fit"):
        DistillConfig(fit="sgd", net_arch=())


def test_lstsq_fit_recovers_a_linear_law():
    """``_lstsq`` sets the linear head to the least-squares law over the fitted rows: exact
    on noiseless data, and rows left out (an episode's start) do not pull it."""
    from stable_baselines3 import PPO

    from agents.controllers.sb3 import SpacesEnv
    from agents.distillation import _lstsq, _mean

    rng = np.random.default_rng(1)
    x = rng.standard_normal((400, 5)).astype(np.float32)
    w, b = np.array([0.5, -1.0, 0.25, 0.0, 2.0]), -0.3
    y = (x.astype(np.float64) @ w + b).astype(np.float32)[:, None]
    y[:10] += 5.0  # outliers in rows left out
    box = gym.spaces.Box(-np.inf, np.inf, (5,), np.float32)
    space = gym.spaces.Box(-1, 1, (1,), np.float32)
    model = PPO("MlpPolicy", SpacesEnv(box, space), policy_kwargs={"net_arch": []}, device="cpu")
    rows = np.arange(400) >= 10
    import torch

    nmse = _lstsq(model.policy, torch.as_tensor(x), torch.as_tensor(y), rows, 0.0)
    assert nmse < 1e-10
    assert np.allclose(model.policy.action_net.weight.detach().numpy()[0], w, atol=1e-5)
    assert abs(float(model.policy.action_net.bias.detach()[0]) - b) < 1e-5
    pred = _mean(model.policy, torch.as_tensor(x[:3])).detach().numpy()[:, 0]
    assert np.allclose(pred, x[:3] @ w + b, atol=1e-5)
    # the learning curve: fits on the first m of 8 "episodes", error on the last 2, held out
    from agents.distillation import sample_curve

    noisy = y + 0.01 * rng.standard_normal(y.shape).astype(np.float32)
    rocket = np.arange(400) // 50
    curve = sample_curve(x, noisy, rows, rocket, DistillConfig(n_envs=8, fit="lstsq", net_arch=()))
    assert [c["episodes"] for c in curve] == [1, 2, 4, 6]
    err = [c["heldout_nmse"] for c in curve]
    assert err[-1] < err[0] and err[-1] < 1e-4


def test_ars_step_and_the_search_mask():
    """The shared ARS step moves along the best directions' score differences; the stand-alone
    search moves only the named sensors entries' weights (every frame's and products')."""
    from agents.ars import ars_step
    from agents.standalone_search import Inputs, SearchConfig, search_mask

    deltas = np.eye(3)
    rp, rm = np.array([1.0, 0.0, 3.0]), np.array([0.0, 0.5, 1.0])
    step = ars_step(rp, rm, deltas, 2)  # top: directions 2 and 0 (best scores 3 and 1)
    sigma = np.std([3.0, 1.0, 1.0, 0.0])
    assert np.allclose(step, [1.0 / (2 * sigma), 0.0, 2.0 / (2 * sigma)])
    m = search_mask(Inputs(4, 3, "first", "time_to_burnout_fraction"), ["pitch_error_measured"])
    assert m.size == 4 * 11 + 3 + 4 * 11 + 1 and m.sum() == 8
    assert np.flatnonzero(m).tolist() == [9, 20, 31, 42, 56, 67, 78, 89]
    assert search_mask(Inputs(2, 0, "zeros", None), []).all()
    with pytest.raises(ConfigError, match="frame_products"):
        SearchConfig(init=str(MODEL), channels=("pitch",))
    with pytest.raises(ConfigError, match="init"):
        SearchConfig(init="missing.zip")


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
        DistillConfig(net_arch=(0,))


def test_action_stack_feeds_the_policy_its_own_last_actions():
    """``action_stack: j``: the input is the stacked frames, then the last j actions the
    controller returned (oldest first, zeros after a reset); bad values are errors."""
    from stable_baselines3 import PPO

    from agents.controllers.sb3 import SpacesEnv

    box = gym.spaces.Box(-np.inf, np.inf, (2 * 11 + 2,), np.float32)
    model = PPO("MlpPolicy", SpacesEnv(box, gym.spaces.Box(-1, 1, (1,), np.float32)), device="cpu")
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
