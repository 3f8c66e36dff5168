"""SB3 models as plain SB3 and rl-zoo3 users meet them (issue 16 items 1-3, 7; issue 14 item 5).

- the shipped policy loads with ``PPO.load`` (``custom_objects``, no pickle) and flies
  ``flexrocket/FlexRocketResidual-v0`` exactly as ``SB3Controller`` flies FlexRocket-v0;
- loading a model never runs code from it: a crafted ``.zip`` and ``.pkl`` whose unpickling
  would write a marker file are not executed by ``flexrocket evaluate``;
- the zoo's ``policy_kwargs`` strings are parsed without ``eval`` (whitelist);
- ``reward_threshold`` in the specs, defaults in every ``--help``, the progress bar of a short run.
"""

from __future__ import annotations

import argparse
import base64
import importlib
import json
import pathlib
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env
from flexrocket_env import ENV_ID, ENV_ID_3D, ENV_ID_RESIDUAL

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

import cloudpickle  # noqa: E402  (an SB3 dependency)
import torch  # noqa: E402
from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from agents.controllers.common import Actuator, task_of  # noqa: E402
from agents.controllers.pid import PIDConfig, PIDController  # noqa: E402
from agents.controllers.residual_env import load_obs_stats, save_obs_stats  # noqa: E402
from agents.controllers.sb3 import (  # noqa: E402
    SB3Controller,
    find_artifacts,
    load_model,
    parse_policy_kwargs,
    read_model_data,
)
from flexrocket_env.cli.evaluate import main as evaluate_main  # noqa: E402
from flexrocket_env.config import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "agents" / "pretrained"
MODEL = PRETRAINED / "flexrocket_v0_torque.zip"
STATS = PRETRAINED / "flexrocket_v0_torque_vecnormalize.npz"


class _Touch:
    """Unpickling this writes ``path`` (a stand-in for code in a hostile file)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.path),))


def _serialized(obj: object) -> dict:
    return {
        ":type:": "<class 'x'>",
        ":serialized:": base64.b64encode(cloudpickle.dumps(obj)).decode(),
    }


def _tiny_model(path: Path) -> Path:
    env = gym.make(ENV_ID, dispersion="off")
    PPO("MlpPolicy", env, n_steps=64, batch_size=64, policy_kwargs={"net_arch": [8]}).save(path)
    return path


# -- the shipped policy with plain SB3 -------------------------------------------------------
def test_shipped_model_holds_no_pickle_and_loads_with_plain_sb3():
    data = read_model_data(MODEL)
    assert not [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]
    with zipfile.ZipFile(MODEL) as z:
        assert not [n for n in z.namelist() if n.endswith(".pkl")]
    assert not list(PRETRAINED.glob("*.pkl"))
    # plain SB3 with the README's custom_objects; the residual env normalises from the .npz
    env = gym.make(
        ENV_ID_RESIDUAL, dispersion="dispersed", obs_stats=str(STATS), max_episode_steps=100
    )
    safe = {
        "policy_class": PPO.policy_aliases["MlpPolicy"],
        "observation_space": env.observation_space,
        "action_space": env.action_space,
    }
    model = PPO.load(MODEL, custom_objects=safe, device="cpu")
    venv = DummyVecEnv([lambda: env])
    venv.seed(3)
    (r_plain,), _ = evaluate_policy(model, venv, n_eval_episodes=1, return_episode_rewards=True)
    # the same episode through SB3Controller (the PID in the controller) on FlexRocket-v0,
    # with evaluate_policy calling its SB3-like predict
    ctrl = SB3Controller.load(MODEL)
    base = DummyVecEnv([lambda: gym.make(ENV_ID, dispersion="dispersed", max_episode_steps=100)])
    base.seed(3)
    (r_ctrl,), (n,) = evaluate_policy(ctrl, base, n_eval_episodes=1, return_episode_rewards=True)
    assert n == 100 and r_plain == r_ctrl  # bit for bit, 100 steps of PID + residual
    # and without custom_objects SB3 refuses loudly (nothing pickled to fall back on)
    with pytest.raises(ValueError, match="not a Gymnasium"):
        PPO.load(MODEL, device="cpu")


def test_stats_npz_round_trip_and_validation(tmp_path):
    s = load_obs_stats(STATS)
    assert s["mean"].shape == (11,) and s["clip_obs"] == 10.0 and s["epsilon"] == 1e-8
    p = save_obs_stats(tmp_path / "s.npz", s["mean"], s["var"], 1e-8, 10.0)
    np.testing.assert_array_equal(load_obs_stats(p)["var"], s["var"])
    with pytest.raises(ConfigError, match="var >= 0"):
        save_obs_stats(tmp_path / "b.npz", s["mean"], -s["var"], 1e-8, 10.0)
    with pytest.raises(ConfigError, match="not a pickle"):
        load_obs_stats(tmp_path / "x.pkl")
    np.save(tmp_path / "o.npy", np.zeros(3))
    (tmp_path / "o.npz").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a readable"):
        load_obs_stats(tmp_path / "o.npz")
    with pytest.raises(ConfigError, match="11"):
        gym.make(
            ENV_ID_RESIDUAL,
            obs_stats=str(save_obs_stats(tmp_path / "3.npz", [0.0] * 3, [1.0] * 3, 1e-8, 10.0)),
        )


def test_residual_env_zero_action_is_the_pid():
    env = gym.make(ENV_ID_RESIDUAL, dispersion="dispersed")
    raw = gym.make(ENV_ID, dispersion="dispersed")
    task = task_of({"dispersion": "dispersed"})
    pid = PIDController(PIDConfig.load(), Actuator.from_task(task), task.dt, 1)
    o1, _ = env.reset(seed=5)
    o2, _ = raw.reset(seed=5)
    pid.reset()
    for _ in range(150):
        np.testing.assert_array_equal(o1, o2)  # no obs_stats: the raw observation
        a = pid.act(o2[None])[0]
        o1, r1, *_ = env.step(np.zeros(1, np.float32))
        o2, r2, *_ = raw.step(a)
        assert r1 == r2
    for bad, match in (
        ({"residual_scale_deg": 0}, "residual_scale_deg"),
        ({"observation_mode": "full_state"}, "sensors"),
    ):
        with pytest.raises(ConfigError, match=match):
            gym.make(ENV_ID_RESIDUAL, **bad)


def test_reward_threshold_in_the_specs():
    for env_id in (ENV_ID, ENV_ID_3D, ENV_ID_RESIDUAL):
        assert gym.spec(env_id).reward_threshold == flexrocket_env.REWARD_THRESHOLD == 3300.0


# -- no code from files ----------------------------------------------------------------------
def test_crafted_zip_and_pickle_do_not_run(tmp_path, capsys):
    marker = tmp_path / "ran"
    src = _tiny_model(tmp_path / "m.zip")
    with zipfile.ZipFile(src) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    data = json.loads(entries["data"])
    data["observation_space"][":serialized:"] = _serialized(_Touch(marker))[":serialized:"]
    data["lr_schedule"] = _serialized(_Touch(marker))
    data["evil"] = _serialized(_Touch(marker))
    entries["data"] = json.dumps(data).encode()
    crafted = tmp_path / "crafted" / "bad.zip"
    crafted.parent.mkdir()
    with zipfile.ZipFile(crafted, "w") as z:
        for n, b in entries.items():
            z.writestr(n, b)
    # the crafted file is live: plain PPO.load runs it (then fails on the space it built)
    with pytest.raises(ValueError):
        PPO.load(crafted, device="cpu")
    assert marker.exists()
    marker.unlink()

    with pytest.warns(UserWarning, match="evil"):
        rc = evaluate_main(
            ["--controller", str(crafted), "--episodes", "1", "--quiet", "--dispersion", "off"]
        )
    assert rc == 0 and not marker.exists()

    # a pickle beside it: refused without --trust-pickle, never opened
    (crafted.parent / "bad_vecnormalize.pkl").write_bytes(cloudpickle.dumps(_Touch(marker)))
    capsys.readouterr()
    assert evaluate_main(["--controller", str(crafted), "--episodes", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--trust-pickle" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not marker.exists()


def test_any_sb3_zip_loads_and_missing_stats_are_loud(tmp_path):
    src = _tiny_model(tmp_path / "plain.zip")  # a plain SB3 model, nothing beside it
    with pytest.warns(UserWarning, match="raw observations"):
        ctrl = SB3Controller.load(src)
    assert type(ctrl.model) is PPO
    obs = np.zeros((1, 11), np.float32)
    a, state = ctrl.predict(obs[0])
    assert a.shape == (1,) and state is None
    # config says VecNormalize, statistics missing: an error
    (tmp_path / "plain_config.yaml").write_text("algo: ppo\nhyperparams: {normalize: true}\n")
    with pytest.raises(ConfigError, match="no statistics"):
        SB3Controller.load(src)
    # the algorithm from the file alone, or --algo
    sac = tmp_path / "s.zip"
    SAC("MlpPolicy", gym.make(ENV_ID), learning_starts=0, policy_kwargs={"net_arch": [8]}).save(sac)
    assert type(load_model(sac)) is SAC
    with pytest.raises(ConfigError, match="--algo"):
        load_model(sac, algo="dqn")
    art = find_artifacts(MODEL)
    assert (art.stats_npz, art.stats_pkl) == (STATS, None)
    with pytest.raises(FileNotFoundError, match="no such model"):
        SB3Controller.load(tmp_path / "missing.zip")


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        (
            "dict(activation_fn=nn.Tanh, net_arch=[64, 64], log_std_init=-3.5)",
            {"activation_fn": torch.nn.Tanh, "net_arch": [64, 64], "log_std_init": -3.5},
        ),
        (
            "dict(net_arch=dict(pi=[32], vf=[32]), activation_fn=th.nn.ReLU)",
            {"net_arch": {"pi": [32], "vf": [32]}, "activation_fn": torch.nn.ReLU},
        ),
        ("{'net_arch': [8], 'ortho_init': False}", {"net_arch": [8], "ortho_init": False}),
    ],
)
def test_policy_kwargs_strings_parse_without_eval(text, expect):
    assert parse_policy_kwargs(text) == expect


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('true')",
        "dict(activation_fn=os.system)",
        "dict(activation_fn=nn.Module)",
        "dict(a=(lambda: 1)())",
        "dict(net_arch=[64] * 2)",
        "dict(**x)",
    ],
)
def test_policy_kwargs_strings_outside_the_whitelist_are_errors(text):
    with pytest.raises(ConfigError, match="policy_kwargs"):
        parse_policy_kwargs(text)


# -- configs in the zoo's format -------------------------------------------------------------
def test_shipped_configs_are_zoo_format_and_train_reads_them():
    import yaml

    from agents.training import resolve_config

    for f in sorted((ROOT / "configs" / "sb3").glob("*.yml")):
        if f.name == "pipeline.yml":
            continue
        data = yaml.safe_load(f.read_text())  # as the zoo reads it
        assert "default" not in data, f  # complete blocks: the zoo does not merge
        for env_id, block in data.items():
            assert {"n_timesteps", "policy", "n_envs"} <= set(block), (f, env_id)
            assert isinstance(block["policy_kwargs"], str), (f, env_id)  # the zoo's form
            parse_policy_kwargs(block["policy_kwargs"])
            cfg = resolve_config(f.stem, env_id=env_id, command="test")
            assert cfg.hyperparams["n_timesteps"] == block["n_timesteps"]
            assert cfg.hyperparams["vec_env"] == "native"


@pytest.mark.slow
def test_zoo_accepts_the_shipped_configs(tmp_path, monkeypatch):
    """rl-zoo3's own preprocessing and model construction (no training) for every block."""
    pytest.importorskip("rl_zoo3")
    from rl_zoo3.exp_manager import ExperimentManager

    monkeypatch.chdir(tmp_path)
    for f in sorted((ROOT / "configs" / "sb3").glob("*.yml")):
        if f.name == "pipeline.yml":
            continue
        import yaml

        for env_id in yaml.safe_load(f.read_text()):
            args = argparse.Namespace(env=env_id, algo=f.stem)
            em = ExperimentManager(
                args,
                f.stem,
                env_id,
                str(tmp_path / "logs"),
                n_timesteps=64,
                eval_freq=-1,
                hyperparams={"n_envs": 1},
                config=str(f),
                seed=0,
                device="cpu",
                verbose=0,
            )
            model, _ = em.setup_experiment()
            assert model.get_env().num_envs == 1
            assert model.get_vec_normalize_env() is not None


# -- small things ----------------------------------------------------------------------------
def test_every_help_shows_the_defaults():
    for name in (
        "bench",
        "design",
        "modes",
        "montecarlo",
        "reproduce",
        "simulate",
        "train",
        "evaluate",
    ):
        ap = importlib.import_module(f"flexrocket_env.cli.{name}").build_parser()
        fmt = ap._get_formatter()
        for a in ap._actions:
            d = a.default
            if not a.option_strings or d is None or d is False or d == [] or d is argparse.SUPPRESS:
                continue
            text = fmt._expand_help(a) if a.help else ""
            assert "default" in text, (name, a.option_strings, text)


def test_progress_bar_stops_at_n_timesteps(capsys):
    pytest.importorskip("tqdm")
    pytest.importorskip("rich")
    from agents.training import _ProgressBar

    env = DummyVecEnv([lambda: gym.make(ENV_ID, dispersion="off")] * 2)
    model = PPO(
        "MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, policy_kwargs={"net_arch": [8]}
    )
    bar = _ProgressBar(100)
    model.learn(100, callback=bar)
    assert model.num_timesteps == 128 and bar.pbar.n == 100 and bar.pbar.total == 100
    assert "flew 128 env steps (n_timesteps 100" in capsys.readouterr().err


ZOO_RUNS = [
    ("ppo", ENV_ID_RESIDUAL, ["n_envs:2", "n_steps:512", "batch_size:256"]),
    ("sac", ENV_ID, ["n_envs:1", "learning_starts:256", "buffer_size:4096"]),
    ("td3", ENV_ID, ["n_envs:1", "learning_starts:256", "buffer_size:4096"]),
]


@pytest.mark.slow
@pytest.mark.parametrize(("algo", "env_id", "params"), ZOO_RUNS)
def test_zoo_train_and_enjoy_with_the_shipped_config(tmp_path, algo, env_id, params):
    """``python -m rl_zoo3.train`` (2,048 steps) with the shipped file unchanged, then
    ``rl_zoo3.enjoy --no-render`` and ``flexrocket evaluate`` on the zoo run folder (its
    vecnormalize.pkl only with --trust-pickle)."""
    import subprocess
    import sys

    pytest.importorskip("rl_zoo3")
    pytest.importorskip("requests")
    conf = ROOT / "configs" / "sb3" / f"{algo}.yml"
    base = ["--algo", algo, "--env", env_id, "--gym-packages", "flexrocket_env"]
    train = [sys.executable, "-m", "rl_zoo3.train", *base, "-conf", str(conf), "-n", "2048"]
    train += ["--eval-freq", "-1", "--seed", "0", "-f", "logs", "-params", *params]
    out = subprocess.run(train, cwd=tmp_path, capture_output=True, text=True, timeout=3600)
    assert out.returncode == 0, out.stderr[-2000:]
    (run,) = (tmp_path / "logs" / algo).iterdir()
    enjoy = [sys.executable, "-m", "rl_zoo3.enjoy", *base, "-f", "logs", "--no-render"]
    out = subprocess.run([*enjoy, "-n", "200"], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    # flexrocket evaluate takes the zoo folder: a loud error without --trust-pickle
    ev = ["--controller", str(run), "--episodes", "1", "--quiet", "--dispersion", "off"]
    assert evaluate_main(ev) == 2
    assert evaluate_main([*ev, "--trust-pickle"]) == 0


@pytest.mark.slow  # about 15 s alone, a minute on a loaded machine (a whole eval episode)
def test_train_on_the_residual_env_id(tmp_path):
    """``flexrocket train --env flexrocket/FlexRocketResidual-v0``: the PID inside the env on the
    native vector env; a run shorter than eval_freq still ends with an evaluation and a
    best_model.zip (with safe statistics), and the controller flies PID + residual."""
    from flexrocket_env.cli.train import main as train_main

    out = tmp_path / "r"
    hp = ["n_steps=64", "batch_size=64", "n_epochs=1", "n_eval_episodes=1"]
    hp += ["policy_kwargs.net_arch=[8]", "checkpoint_freq=1000000"]
    argv = ["--algo", "ppo", "--env", ENV_ID_RESIDUAL, "--timesteps", "128", "--n-envs", "2"]
    argv += ["--out", str(out), "--no-progress-bar", "--hyperparams", *hp]
    assert train_main(argv) == 0
    for f in ("model.zip", "vecnormalize.npz", "best_model.zip", "best_vecnormalize.npz"):
        assert (out / f).is_file(), f
    ev = np.load(out / "eval" / "evaluations.npz")
    assert ev["timesteps"].tolist() == [128]  # eval_freq is 100,000 for this id
    ctrl = SB3Controller.load(out / "best_model.zip")
    assert ctrl.pid is not None and ctrl.name.endswith("+pid")
    # the residual env with the run's statistics flies the controller's actions
    env = gym.make(ENV_ID_RESIDUAL, **_run_env_kwargs(out), obs_stats=str(out / "vecnormalize.npz"))
    raw = gym.make(ENV_ID, **{k: v for k, v in _run_env_kwargs(out).items() if "residual" not in k})
    c2 = SB3Controller.load(out)
    o1, _ = env.reset(seed=2)
    o2, _ = raw.reset(seed=2)
    c2.reset()
    for _ in range(50):
        a1, _ = c2.model.predict(o1, deterministic=True)
        o1, r1, *_ = env.step(a1)
        o2, r2, *_ = raw.step(c2.act(o2[None])[0])
        assert r1 == r2


def _run_env_kwargs(run: Path) -> dict:
    import yaml

    return yaml.safe_load((run / "config.yaml").read_text())["env_kwargs"]
