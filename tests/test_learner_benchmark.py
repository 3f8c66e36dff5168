"""agents.learner_benchmark and the README learner table: arguments, table, measurement."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from agents import learner_benchmark as lb
from agents.training import throughput

ROOT = Path(__file__).resolve().parents[1]


def _measurement() -> dict:
    tp = throughput(3_014_656, 150.0, 60.0) | {"load_average_1min": 3.5}
    tp["load_average_1min_start"] = 2.0
    ev = {"success_rate": 1.0, "pitch_rms_deg": 0.1, "mean_bending_frac": 0.2, "episodes": 100}
    ev |= {"mean_qalpha_Pa_rad": 1.0, "mean_return": 3500.0}
    return {
        "evaluation": {"episodes": 100, "seed": lb.EVAL_SEED, "pid": ev | {"pitch_rms_deg": 0.137}},
        "learners": [{"learner": "sbx", "throughput": tp, "train_call_s": 170.0, "evaluation": ev}],
    }


def test_throughput_per_cpu_second():
    t = throughput(1000, 2.0, 0.5)
    assert (t["env_steps_per_s"], t["cpu_s"], t["env_steps_per_cpu_s"]) == (500.0, 0.5, 2000.0)
    assert "cpu_s" not in throughput(1000, 2.0)
    with pytest.raises(ValueError, match="cpu_s"):
        throughput(1000, 2.0, -1.0)


def test_markdown_table_states_rates_load_and_the_pid():
    md = lb.markdown(_measurement())
    lines = md.splitlines()
    assert len(lines) == 4 and lines[1] == "|---|---|---|---|---|---|"
    # 3,014,656 steps in 150 s wall and 60 CPU-seconds; load 2.0 at the start, 3.5 at the end
    assert "| SBX PPO (JAX, 1 thread) | 20,098 (50,244) | 3,014,656 steps in 150 s |" in md
    assert "| 170 s | 2.0-3.5 | 100 / 100, 0.100 deg, 0.200 |" in md
    assert lines[3] == "| PID (reference) | | | | | 100 / 100, 0.137 deg, 0.200 |"


@pytest.mark.parametrize(
    "args, msg",
    [
        (["--timesteps", "0"], "--timesteps: must be a whole number >= 1, got 0"),
        (["--episodes", "0"], "--episodes: must be a whole number >= 1, got 0"),
        (["--seed", "-1"], "--seed: must be a whole number >= 0, got -1"),
        (["--config", "nope.yml"], "--config nope.yml: no such file"),
    ],
)
def test_bad_arguments_are_one_line_errors(tmp_path, capsys, args, msg):
    assert lb.main(["--out", str(tmp_path / "runs"), *args]) == 2
    assert capsys.readouterr().err.strip() == f"learner_benchmark: error: {msg}"
    assert not (tmp_path / "runs").exists()


def test_nothing_overwritten(tmp_path, capsys):
    assert lb.main(["--out", str(tmp_path)]) == 2
    assert "exists" in capsys.readouterr().err
    j = tmp_path / "m.json"
    j.write_text("{}")
    assert lb.main(["--out", str(tmp_path / "r"), "--json", str(j)]) == 2
    assert "--force" in capsys.readouterr().err and j.read_text() == "{}"


def test_training_eval_reads_the_last_and_best_evaluation(tmp_path):
    (tmp_path / "eval").mkdir()
    res = np.array([[3000.0, 3100.0], [3300.0, 3200.0], [3200.0, 3200.0]])
    np.savez(
        tmp_path / "eval" / "evaluations.npz",
        timesteps=np.array([10, 20, 30]),
        results=res,
        ep_lengths=np.full((3, 2), 3500),
        successes=np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 1.0]]),
    )
    e = lb.training_eval(tmp_path)
    assert e["episodes"] == 2
    assert e["best"] == {"steps": 20, "return": 3250.0, "success_rate": 1.0}
    assert e["last"] == {"steps": 30, "return": 3200.0, "success_rate": 1.0}


def test_readme_learner_block_renders_the_committed_measurement():
    sys.path.insert(0, str(ROOT))
    from tests import readme_figures as rf

    data = json.loads((rf.MEASUREMENTS / "learners.json").read_text())
    text = rf.render_learners([], "")
    for r in data["learners"]:
        tp = r["throughput"]
        assert f"{tp['env_steps_per_s']:,.0f}" in text
        assert f"{tp['env_steps_per_cpu_s']:,.0f}" in text
    assert data["command"] in text and rf.BLOCKS["learners"].measured is False


@pytest.mark.slow  # imports JAX and compiles the PPO update (10-20 s on the loaded machine)
def test_sbx_ppo_update_compiles_once(caplog):
    """learner=sbx's PPO keeps the learning rate float32 in the optimiser state, so the jitted
    update phase is compiled once (sbx.PPO's own update: twice, for a weak and a strong
    float32 rate)."""
    pytest.importorskip("sbx")
    import logging

    import gymnasium as gym
    import jax
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.sbx_learner import algo_class, sbx_policy_kwargs

    cls = algo_class("ppo")
    env = DummyVecEnv([lambda: gym.make("Pendulum-v1")])
    pk = sbx_policy_kwargs({"net_arch": [8]})
    # n_steps 7: a batch shape no other test compiles
    model = cls("MlpPolicy", env, n_steps=7, batch_size=7, n_epochs=2, policy_kwargs=pk, seed=0)
    with caplog.at_level(logging.WARNING), jax.log_compiles(True):
        model.learn(total_timesteps=21)  # three rollouts, three update phases of 2 updates
    # the update phase is one jitted call (agents.sbx_learner._fused_train)
    compiles = [r for r in caplog.records if "Compiling jit(all_updates)" in r.getMessage()]
    assert len(compiles) == 1
    lr = model.policy.actor_state.opt_state[1].hyperparams["learning_rate"]
    assert lr.dtype == np.float32 and not lr.weak_type
    assert float(lr) == pytest.approx(3e-4)  # SB3's default, unchanged


@pytest.mark.slow  # imports JAX and compiles both update phases (20-40 s on the loaded machine)
def test_sbx_fused_update_phase_is_sbx_ppo_train():
    """learner=sbx's update phase (one jitted lax.scan over the minibatches) moves the
    weights as sbx.PPO.train's Python loop does, from the same rollout and numpy seed (the
    same minibatch permutations), and logs the same mean KL and clip fraction."""
    pytest.importorskip("sbx")
    import copy

    import gymnasium as gym
    import jax
    import sbx
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.sbx_learner import algo_class, sbx_policy_kwargs

    env = DummyVecEnv([lambda: gym.make("Pendulum-v1") for _ in range(4)])
    pk = sbx_policy_kwargs({"net_arch": [16]})
    model = algo_class("ppo")(
        "MlpPolicy", env, n_steps=24, batch_size=32, n_epochs=3, policy_kwargs=pk, seed=1
    )
    model._setup_learn(96, None)
    cb = CallbackList([])
    cb.init_callback(model)
    model.collect_rollouts(model.env, cb, model.rollout_buffer, model.n_steps)
    rb = model.rollout_buffer
    saved = {k: copy.deepcopy(v) for k, v in vars(rb).items() if isinstance(v, np.ndarray)}
    start = (model.policy.actor_state, model.policy.vf_state, rb.generator_ready)
    out = {}
    for name, phase in (("sbx", lambda: sbx.PPO.train(model)), ("fused", model.train)):
        vars(rb).update(copy.deepcopy(saved))
        model.policy.actor_state, model.policy.vf_state, rb.generator_ready = start
        np.random.seed(11)  # noqa: NPY002 - the generator SB3's buffer draws from
        phase()
        leaves = jax.tree_util.tree_leaves(
            (model.policy.actor_state.params, model.policy.vf_state.params)
        )
        logged = dict(model.logger.name_to_value)
        out[name] = ([np.asarray(x) for x in leaves], logged)
    before = jax.tree_util.tree_leaves((start[0].params, start[1].params))
    moved = max(float(np.abs(a - np.asarray(b)).max()) for a, b in zip(out["sbx"][0], before))
    assert moved > 1e-4  # 9 Adam steps changed the weights
    for a, b in zip(out["sbx"][0], out["fused"][0]):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-6)
    for k in ("train/clip_fraction", "train/value_loss"):
        assert out["fused"][1][k] == pytest.approx(out["sbx"][1][k], rel=1e-4, abs=1e-8)
    # the KL estimate (ratio - 1) - log(ratio) of ratios near 1 cancels in float32: the
    # operations fused differently agree to a few digits of it
    assert out["fused"][1]["train/approx_kl"] == pytest.approx(
        out["sbx"][1]["train/approx_kl"], rel=2e-2
    )
    assert model._n_updates == 6  # two phases of 3 epochs on one model
    # a minibatch that does not divide the rollout: SBX's own loop (its truncated batch)
    model.batch_size = 40
    vars(rb).update(copy.deepcopy(saved))
    rb.generator_ready = False
    from agents import sbx_learner

    assert sbx_learner._fused_train(model) is False
