"""The env under Ray RLlib: one PPO training iteration on a local Ray (issue 16 item 5).

Skipped without the ``rllib`` extra.  Slow (about 1-2 min: Ray start, two env-runner
processes that each import the project and compile the step kernel, one iteration).
"""

from __future__ import annotations

import math

import pytest

from flexrocket_env import ENV_ID, ENV_ID_3D
from flexrocket_env.interop import rllib as fr_rllib

FAST = {"attitude_error_limit_deg": 0.5}  # episodes end in about 20 steps


def test_register_and_config_without_ray_work():
    """The names and the keyword checks need no Ray."""
    assert fr_rllib.RLLIB_NAMES[ENV_ID_3D] == "flexrocket3d-v0"
    env = fr_rllib.env_creator({"dispersion": "off"})
    assert env.spec.id == ENV_ID and env.unwrapped.task.dispersion == "off"
    with pytest.raises(ValueError, match="env_id: must be one of"):
        fr_rllib.register("CartPole-v1")
    with pytest.raises(ValueError, match="num_env_runners: must be a whole number >= 0"):
        fr_rllib.ppo_config(num_env_runners=-1)


@pytest.mark.slow
def test_ppo_one_iteration_on_local_ray():
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
    ray.init(num_cpus=3, include_dashboard=False, log_to_driver=False)
    try:
        config = fr_rllib.ppo_config(
            FAST, num_env_runners=2, rollout_fragment_length=100, minibatch_size=100,
            num_epochs=1,
        )  # fmt: skip
        assert config.num_env_runners == 2 and config.env == "flexrocket-v0"
        algo = config.build_algo()
        try:
            result = algo.train()
        finally:
            algo.stop()
    finally:
        ray.shutdown()
    runners = result["env_runners"]
    assert result["training_iteration"] == 1
    assert runners["num_env_steps_sampled_lifetime"] == 200  # 2 runners x 100 steps
    assert runners["num_episodes"] >= 4  # the tight limit ends episodes within ~20 steps
    assert 1 <= runners["episode_len_mean"] < 100
    assert math.isfinite(runners["episode_return_mean"])
    loss = result["learners"]["default_policy"]["total_loss"]
    assert math.isfinite(float(loss))
