"""``flexrocket train``: VecEnv adapter, configs, train/save/reload, resume, errors."""

from __future__ import annotations

import pickle
import shutil
import sys

import gymnasium as gym
import numpy as np
import pytest
import yaml

import flexrocket_env  # noqa: F401  (registers the env)

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

from agents.controllers.base import check_controller  # noqa: E402
from agents.controllers.sb3 import SB3Controller, find_artifacts  # noqa: E402
from agents.training import resolve_config  # noqa: E402
from agents.vec_adapter import make_native_vec_env  # noqa: E402
from flexrocket_env.cli.train import main  # noqa: E402
from flexrocket_env.config import ConfigError  # noqa: E402

ENV_ID = "flexrocket/FlexRocket-v0"

#: a tiny, fast PPO: 2 envs x 250 steps per rollout (the plain policy: the package recipe's
#: PID residual is tested in tests/test_residual.py)
PPO_FAST = [
    "residual=null",
    "n_steps=250",
    "batch_size=250",
    "n_epochs=2",
    "eval_freq=1000",
    "n_eval_episodes=2",
    "checkpoint_freq=500",
    "policy_kwargs.net_arch=[16,16]",
]
SAC_FAST = [
    "learning_starts=400",
    "batch_size=64",
    "buffer_size=20000",
    "eval_freq=1000",
    "n_eval_episodes=1",
    "checkpoint_freq=1000",
    "policy_kwargs.net_arch=[16,16]",
]


def _train(tmp_path, name, algo, steps, hp, *extra):
    out = tmp_path / name
    argv = ["--algo", algo, "--timesteps", str(steps), "--n-envs", "2", "--seed", "3"]
    argv += ["--out", str(out), "--no-progress-bar", "--hyperparams", *hp, *extra]
    assert main(argv) == 0
    return out


def _episode(ctrl: SB3Controller, seed: int, **env_kwargs):
    env = gym.make(ENV_ID, **env_kwargs)
    obs, info = env.reset(seed=seed)
    ctrl.reset()
    n, ret = 0, 0.0
    while True:
        a = ctrl.act(obs[None])[0]
        assert a.shape == (1,) and a.dtype == np.float32 and -1.0 <= a[0] <= 1.0
        obs, r, te, tr, info = env.step(a)
        n, ret = n + 1, ret + r
        if te or tr:
            return n, ret, info


def _check_episode(ctrl: SB3Controller, seed: int, **env_kwargs) -> None:
    """An evaluation episode of a loaded policy: replayed exactly (deterministic policy,
    seeded env), ended for a stated reason at the time its step count gives, its return
    within the bounds the reward terms allow (at most w_tracking = 1 per step plus the
    success bonus, at least -(0.5 + 0.5 + 0.05) 10^2 per step)."""
    n, ret, info = _episode(ctrl, seed, **env_kwargs)
    assert _episode(ctrl, seed, **env_kwargs)[:2] == (n, ret)
    reason = info["termination_reason"]
    assert reason in (
        "burnout",
        "bending_moment_limit",
        "aero_load_limit",
        "attitude_error_limit",
        "ground_impact",
        "diverged",
        "",
    )
    if reason != "diverged":
        assert info["time_s"] == pytest.approx(0.02 * n, abs=1e-9)
    assert -105.0 * n <= ret <= n + (100.0 if info["is_success"] else 0.0)


def test_adapter_is_single_envs_with_same_step_reset():
    """Sub-env i of the adapter seeded s is a single env reset with seed s + i; done envs
    are reset in the same step with terminal_observation and TimeLimit.truncated in infos."""
    kw = {"dispersion": "dispersed", "max_episode_steps": 150, "action_mode": "angle"}
    venv = make_native_vec_env(ENV_ID, 3, kw)
    venv.seed(5)
    obs = venv.reset()
    singles = [gym.make(ENV_ID, **kw) for _ in range(3)]
    ref = np.array([e.reset(seed=5 + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(obs, ref)
    rng = np.random.default_rng(0)
    n_term = n_trunc = 0
    for _ in range(400):
        a = rng.uniform(0.2, 1.0, (3, 1)).astype(np.float32)
        # sub-env 0 flies a PD on the pitch error to the time limit, the others tumble
        a[0] = np.clip((-0.1 * obs[0, 9] + 0.03 * obs[0, 1]) / np.radians(6.0), -1, 1)
        obs, rew, dones, infos = venv.step(a)
        for i, env in enumerate(singles):
            s, r, te, tr, info = env.step(a[i])
            assert dones[i] == (te or tr)
            assert rew[i] == np.float32(r)
            if te or tr:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], s)
                assert infos[i]["TimeLimit.truncated"] == (tr and not te)
                assert infos[i]["is_success"] == info["is_success"]
                assert infos[i]["termination_reason"] == info["termination_reason"]
                n_term += te
                n_trunc += tr and not te
                s, _ = env.reset()
            else:
                assert infos[i] == {}
            np.testing.assert_array_equal(obs[i], s)
    assert n_term > 0 and n_trunc > 0


def test_vector_env_partial_reset():
    """``reset(options={"reset_mask": m})`` (used by the adapter) resets only the masked rows."""
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="without a mask first"):
        venv.reset(options={"reset_mask": np.array([True, False, False])})
    obs0, _ = venv.reset(seed=0)
    for _ in range(5):
        obs, *_ = venv.step(np.zeros((3, 1), np.float32))
    mask = np.array([False, True, False])
    obs2, info = venv.reset(options={"reset_mask": mask})
    np.testing.assert_array_equal(obs2[~mask], obs[~mask])
    assert info["time_s"][1] == 0.0 and info["time_s"][0] > 0.0
    obs3, _ = venv.reset(seed=[None, 1, None], options={"reset_mask": mask})
    np.testing.assert_array_equal(obs3[1], obs0[1])  # seed 1 is sub-env 1's seed 0 + 1
    for bad in ([False, True, False], np.zeros(3, bool), np.ones(2, bool)):
        with pytest.raises(ValueError, match="reset_mask"):
            venv.reset(options={"reset_mask": bad})


def _check_throughput(run, steps: int, outer_s: float) -> dict:
    """throughput.json: the steps flown, a wall time inside the call's own, rate = their ratio."""
    import json

    t = json.loads((run / "throughput.json").read_text())
    assert t["env_steps"] == steps
    assert 0.0 < t["wall_s"] < outer_s
    assert t["env_steps_per_s"] == pytest.approx(steps / t["wall_s"], rel=1e-12)
    # CPU seconds of this process over the loop: positive, and the rate per CPU-second
    assert 0.0 < t["cpu_s"] and t["env_steps_per_cpu_s"] == pytest.approx(steps / t["cpu_s"])
    assert t["load_average_1min_start"] is None or t["load_average_1min_start"] >= 0.0
    return t


def test_ppo_train_save_reload_evaluate(tmp_path, capsys):
    import time

    t0 = time.perf_counter()
    run = _train(tmp_path, "ppo", "ppo", 2000, PPO_FAST)
    t = _check_throughput(run, 2000, time.perf_counter() - t0)
    assert (t["learner"], t["algo"], t["n_envs"]) == ("sb3", "ppo", 2)
    assert f"throughput: {t['env_steps_per_s']:.0f} env steps/s" in capsys.readouterr().err
    for f in ("model.zip", "vecnormalize.pkl", "vecnormalize.npz", "config.yaml"):
        assert (run / f).is_file(), f
    for f in ("eval/evaluations.npz", "best_model.zip", "best_vecnormalize.npz"):
        assert (run / f).is_file(), f
    assert not list(run.glob(".*"))  # atomic writes leave no temporaries
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["algo"] == "ppo" and cfg["seed"] == 3
    assert cfg["hyperparams"]["n_timesteps"] == 2000
    assert cfg["hyperparams"]["policy_kwargs"]["net_arch"] == [16, 16]
    assert cfg["env_kwargs"]["action_mode"] == "torque"
    assert cfg["commands"][0].startswith("flexrocket train --algo ppo")
    assert {"torch", "stable_baselines3", "gymnasium", "numpy"} <= set(cfg["versions"])

    ctrl = SB3Controller.load(run, env=gym.make(ENV_ID))
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    check_controller(lambda n: SB3Controller.load(run, n=n), venv.reset(seed=4)[0])
    assert ctrl.model.num_timesteps == 2000
    with open(run / "vecnormalize.pkl", "rb") as f:  # written by this test's run
        vn = pickle.load(f)
    assert vn.obs_rms.count > 2000  # the .npz holds the training statistics
    np.testing.assert_array_equal(ctrl.obs_stats["mean"], vn.obs_rms.mean)
    np.testing.assert_array_equal(ctrl.obs_stats["var"], vn.obs_rms.var)
    _check_episode(ctrl, seed=0)
    # deterministic, and the observation is normalised with the saved statistics
    env = gym.make(ENV_ID)
    obs, info = env.reset(seed=1)
    np.testing.assert_array_equal(ctrl.act(obs[None]), ctrl.act(obs[None]))
    norm = vn.normalize_obs(obs)
    raw_act, _ = ctrl.model.predict(norm.astype(np.float32), deterministic=True)
    np.testing.assert_allclose(ctrl.act(obs[None])[0], np.clip(raw_act, -1, 1))

    # a model .zip with the pretrained naming: STEM.zip, STEM_vecnormalize.npz/.pkl,
    # STEM_config.yaml
    pre = tmp_path / "pretrained"
    pre.mkdir()
    shutil.copy(run / "model.zip", pre / "m.zip")
    shutil.copy(run / "vecnormalize.npz", pre / "m_vecnormalize.npz")
    shutil.copy(run / "vecnormalize.pkl", pre / "m_vecnormalize.pkl")
    shutil.copy(run / "config.yaml", pre / "m_config.yaml")
    art = find_artifacts(pre / "m.zip")
    assert (art.stats_npz, art.stats_pkl, art.config) == (
        pre / "m_vecnormalize.npz",
        pre / "m_vecnormalize.pkl",
        pre / "m_config.yaml",
    )
    ctrl2 = SB3Controller.load(pre / "m.zip")
    np.testing.assert_array_equal(ctrl2.act(obs[None]), ctrl.act(obs[None]))
    (pre / "m_vecnormalize.npz").unlink()  # the pickle alone: only when trusted
    with pytest.raises(ValueError, match="trust-pickle"):
        SB3Controller.load(pre / "m.zip")
    ctrl3 = SB3Controller.load(pre / "m.zip", trust_pickle=True)
    np.testing.assert_array_equal(ctrl3.act(obs[None]), ctrl.act(obs[None]))
    with pytest.raises(ValueError, match="action_mode"):
        SB3Controller.load(run, env=gym.make(ENV_ID, action_mode="angle"))


@pytest.mark.slow  # JAX compiles the PPO update: ~45 s on the loaded 2-core machine
def test_sbx_learner_trains_and_saves_an_sb3_model(tmp_path):
    """learner=sbx: JAX PPO; model.zip is an SB3 torch PPO with the SBX weights, flown safely."""
    pytest.importorskip("sbx")
    import time

    from agents.sbx_learner import to_sb3_ppo

    t0 = time.perf_counter()
    run = _train(tmp_path, "sbx", "ppo", 1000, [*PPO_FAST, "learner=sbx"])
    t = _check_throughput(run, 1000, time.perf_counter() - t0)
    assert t["learner"] == "sbx"
    ctrl = SB3Controller.load(run)  # no pickle: the safe loader
    assert type(ctrl.model).__name__ == "PPO" and ctrl.model.num_timesteps == 1000
    best = SB3Controller.load(run / "best_model.zip")  # converted too (the SB3 torch PPO)
    assert type(best.model).__module__.startswith("stable_baselines3")
    _check_episode(ctrl, seed=0, dispersion="off")
    # the converted policy's mean is SBX's deterministic action, to float32 rounding
    import sbx

    ck = sorted((run / "checkpoints").glob("rl_model_1000_steps.zip"))[0]
    jm = sbx.PPO.load(ck, device="cpu")  # written by this test's run
    obs = np.random.default_rng(0).normal(size=(5, len(ctrl.obs_stats["mean"])))
    obs = obs.astype(np.float32)
    a_jax, _ = jm.predict(obs, deterministic=True)
    a_torch, _ = ctrl.model.predict(obs, deterministic=True)
    np.testing.assert_allclose(a_torch, a_jax, rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="layers"):
        to_sb3_ppo(
            jm,
            ctrl.model.get_env() or make_native_vec_env(ENV_ID, 1),
            {"policy_kwargs": {"net_arch": [16]}},
        )


def test_sac_train_save_reload_evaluate(tmp_path):
    run = _train(tmp_path, "sac", "sac", 2000, SAC_FAST)
    ctrl = SB3Controller.load(run / "model.zip")
    assert type(ctrl.model).__name__ == "SAC" and ctrl.model.num_timesteps == 2000
    ckpts = sorted(p.name for p in (run / "checkpoints").iterdir())
    assert "rl_model_replay_buffer_2000_steps.pkl" in ckpts
    _check_episode(ctrl, seed=0, dispersion="off")


def test_resume_continues_steps_and_logs(tmp_path):
    """Interrupt simulated by a run of N steps; --resume to 2N continues counter and logs."""
    run = _train(tmp_path, "ppo", "ppo", 1000, PPO_FAST)
    ev1 = np.load(run / "eval" / "evaluations.npz")["timesteps"].tolist()
    assert ev1 == [1000]
    argv = ["--resume", str(run), "--timesteps", "2000", "--no-progress-bar", "--trust-pickle"]
    assert main(argv) == 0
    ctrl = SB3Controller.load(run)
    assert ctrl.model.num_timesteps == 2000
    ev2 = np.load(run / "eval" / "evaluations.npz")["timesteps"].tolist()
    assert ev2 == [1000, 2000]  # the eval log goes on, the first segment kept
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["hyperparams"]["n_timesteps"] == 2000
    assert len(cfg["commands"]) == 2 and "--resume" in cfg["commands"][1]
    tb = run / "tb"
    if tb.is_dir():  # TensorBoard installed: one run folder, continued
        assert [p.name for p in tb.iterdir()] == ["PPO_1"]
        assert len(list((tb / "PPO_1").iterdir())) == 2
    steps = sorted(int(p.stem.split("_")[2]) for p in (run / "checkpoints").glob("rl_model_*.zip"))
    assert steps == [500, 1000, 1500, 2000]


def test_resume_sac_restores_replay_buffer(tmp_path, monkeypatch):
    run = _train(tmp_path, "sac", "sac", 1000, SAC_FAST)
    from stable_baselines3 import SAC

    loaded = {}
    orig = SAC.load_replay_buffer

    def spy(self, path, **kw):
        orig(self, path, **kw)
        loaded["size"] = self.replay_buffer.size()

    monkeypatch.setattr(SAC, "load_replay_buffer", spy)
    assert (
        main(["--resume", str(run), "--timesteps", "1200", "--no-progress-bar", "--trust-pickle"])
        == 0
    )
    assert loaded["size"] == 500  # 1000 steps / 2 envs
    assert SB3Controller.load(run).model.num_timesteps == 1200


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--algo", "a2c"], ["a2c", "ppo", "sac", "td3"]),
        (["--algo", "ppo", "--hyperparams", "n_stepz=8"], ["n_stepz", "n_steps", "allowed"]),
        (["--algo", "ppo", "--hyperparams", "policy_kwargs.netarch=[8]"], ["netarch"]),
        (["--algo", "ppo", "--hyperparams", "vec_env=ray"], ["vec_env", "native", "subproc"]),
        (["--algo", "sac", "--env-kwargs", "action_mod=torque"], ["action_mod", "allowed"]),
        (["--algo", "ppo", "--env-kwargs", "control_hz=0"], ["control_hz"]),
        (["--algo", "ppo", "--n-envs", "0"], ["--n-envs", "[1, 1024]"]),
        ([], ["--algo"]),
    ],
)
def test_bad_config_is_a_clear_error(argv, words, tmp_path, capsys):
    assert main([*argv, "--out", str(tmp_path / "r"), "--no-progress-bar"]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err
    assert not (tmp_path / "r").exists()


def test_curriculum_stages_and_eval_on_the_task(tmp_path, capsys):
    stages = "[{until: 500, env_kwargs: {tracking_scale_deg: 10}}, {until: 1000, env_kwargs: {}}]"
    hp = [*PPO_FAST, "learning_rate=3e-4", f"curriculum={stages}"]
    run = _train(tmp_path, "cur", "ppo", 1500, hp)
    err = capsys.readouterr().err
    assert "stage to 500 steps" in err and "'tracking_scale_deg': 10" in err
    assert "stage to 1500 steps" in err
    assert SB3Controller.load(run).model.num_timesteps == 1500
    ev = np.load(run / "eval" / "evaluations.npz")["timesteps"].tolist()
    assert ev == [1000, 1500]  # the eval log runs across stages; a final eval at the end
    # resuming inside a stage uses that stage's env kwargs
    (run / "model.zip").unlink()
    for p in (run / "checkpoints").glob("*_1[05]00_steps.*"):
        p.unlink()
    assert main(["--resume", str(run), "--no-progress-bar", "--trust-pickle"]) == 0
    err = capsys.readouterr().err
    assert "at 500 steps" in err and "stage to 1000 steps" in err


@pytest.mark.parametrize(
    "hp, words",
    [
        (["curriculum=[{until: 0}]"], ["curriculum[0].until", "> 0"]),
        (["curriculum=[{until: 9, kwargs: {}}]"], ["curriculum[0]", "until", "env_kwargs"]),
        (["curriculum=[{until: 9, env_kwargs: {w_succes: 1}}]"], ["w_succes", "allowed"]),
        (["curriculum=[{until: 9}]", "learning_rate=lin_1e-3"], ["lin_X", "curriculum"]),
    ],
)
def test_bad_curriculum(hp, words, tmp_path, capsys):
    argv = ["--algo", "ppo", "--out", str(tmp_path / "r"), "--hyperparams", *hp]
    assert main(argv) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err


def test_bad_key_in_config_file(tmp_path):
    f = tmp_path / "ppo.yml"
    f.write_text(f"{ENV_ID}:\n  learnin_rate: 1.0e-3\n")
    with pytest.raises(ConfigError, match=r"ppo.yml: learnin_rate: unknown.*learning_rate"):
        resolve_config("ppo", config=f)
    f.write_text("default:\n  n_steps: 64\n")
    assert resolve_config("ppo", config=f).hyperparams["n_steps"] == 64


def test_out_must_be_new_and_resume_takes_only_timesteps(tmp_path, capsys):
    run = _train(tmp_path, "ppo", "ppo", 500, PPO_FAST)
    argv = ["--algo", "ppo", "--out", str(run), "--no-progress-bar"]
    assert main(argv) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["--resume", str(run), "--algo", "sac"]) == 2
    assert "only --timesteps" in capsys.readouterr().err


def test_cli_dispatch_and_package_configs():
    from flexrocket_env import cli

    assert cli.SUBCOMMANDS["train"] == "flexrocket_env.cli.train:main"
    for algo in ("ppo", "sac", "td3"):  # the shipped configs validate
        cfg = resolve_config(algo)
        assert cfg.env_kwargs["action_mode"] == "torque"


def test_help_runs(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0 and "--resume" in capsys.readouterr().out


@pytest.mark.slow
def test_ppo_learns_to_reach_burnout(tmp_path):
    """About a minute: the shipped PPO recipe (a PID residual) flies the task to burnout."""
    hp = ["eval_freq=100000", "n_eval_episodes=4", "checkpoint_freq=100000"]
    argv = ["--algo", "ppo", "--timesteps", "200000", "--seed", "0"]
    assert (
        main([*argv, "--out", str(tmp_path / "r"), "--no-progress-bar", "--hyperparams", *hp]) == 0
    )
    d = np.load(tmp_path / "r" / "eval" / "evaluations.npz")
    assert d["successes"][-1].mean() >= 0.75, d["successes"]


@pytest.mark.slow
def test_pretrained_policy_reaches_burnout():
    """The shipped policy flies nominal episodes to burnout (agents/pretrained)."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "agents" / "pretrained"
    model = path / "flexrocket_v0_torque.zip"
    if not model.is_file():
        pytest.skip(f"no pretrained model at {model}")
    ctrl = SB3Controller.load(model, env=gym.make(ENV_ID))
    wins = [_episode(ctrl, seed=100 + s)[2]["is_success"] for s in range(5)]
    assert sum(wins) >= 4, wins


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-v"]))


def test_throughput_recipes_share_the_shipped_recipe():
    """configs/sb3/throughput/ppo_1024x8.yml is ppo.yml's recipe on another layout: the same
    samples per update, minibatch (dividing the rollout: the fused SBX update phase applies)
    and every learning key; both evaluate once, at the end of their steps."""
    from flexrocket_env import ENV_ID_RESIDUAL
    from flexrocket_env.config import builtin_config_dir

    d = builtin_config_dir("sb3") / "throughput"
    base, fast = (
        resolve_config("ppo", env_id=ENV_ID_RESIDUAL, config=str(d / f)).hyperparams
        for f in ("ppo.yml", "ppo_1024x8.yml")
    )
    differ = {k for k in base.keys() | fast.keys() if base.get(k) != fast.get(k)}
    assert differ == {"n_envs", "n_steps"}
    assert (fast["n_envs"], fast["n_steps"]) == (1024, 8) and fast["learner"] == "sbx"
    assert fast["n_envs"] * fast["n_steps"] == base["n_envs"] * base["n_steps"] == 8192
    assert 8192 % fast["batch_size"] == 0
    for hp in (base, fast):  # only the final evaluation
        assert hp["eval_freq"] > hp["n_timesteps"] and hp["learner"] == "sbx"
