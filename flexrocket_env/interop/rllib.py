"""The envs under Ray RLlib (``pip install -e ".[rllib]"``; ray is imported only when called).

RLlib builds its envs in every env runner (a separate process) from a name registered with
``ray.tune.registry.register_env``: :func:`register` does that for a flexrocket env id, and
:func:`ppo_config` is a documented PPO starting point (the hyperparameters of
``configs/sb3/ppo.yml``'s defaults: 64-64 tanh MLP, lr 3e-4, gamma 0.99, GAE lambda 0.95,
clip 0.2, 10 epochs) with 2 env runners::

    from flexrocket_env.interop.rllib import ppo_config

    algo = ppo_config({"dispersion": "nominal"}).build_algo()
    result = algo.train()  # one iteration: sample on the runners, update on the learner
    algo.stop()

Choose RLlib over ``flexrocket train`` (SB3) when sampling must spread over many cores or
machines of a Ray cluster (``num_env_runners``, ``num_envs_per_env_runner``); for one
machine, ``flexrocket train`` with the native vector env is simpler and ships the evaluation,
checkpoints and the PID residual.  RLlib normalises nothing by default (SB3's recipe uses
``VecNormalize``): the observations are already scaled to about +-1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from .. import ENV_ID, ENV_ID_3D

__all__ = ["RLLIB_NAMES", "env_creator", "register", "ppo_config"]

#: RLlib env name of each flexrocket env id (:func:`register`)
RLLIB_NAMES = {ENV_ID: "flexrocket-v0", ENV_ID_3D: "flexrocket3d-v0"}


def env_creator(env_config: Mapping[str, Any], env_id: str = ENV_ID) -> gym.Env:
    """The single env ``env_id`` with the keywords ``env_config`` (RLlib's ``EnvContext``,
    a mapping of env keywords; its ``worker_index`` and ``vector_index`` are attributes, not
    keys).  Every keyword is validated by the env, as in ``gymnasium.make``."""
    return gym.make(env_id, **dict(env_config))


def register(env_id: str = ENV_ID) -> str:
    """Register ``env_id`` with RLlib (``ray.tune.registry.register_env``) and return the
    name to pass to ``AlgorithmConfig.environment``.  Idempotent."""
    if env_id not in RLLIB_NAMES:
        raise ValueError(f"env_id: must be one of {list(RLLIB_NAMES)}, got {env_id!r}")
    from ray.tune.registry import register_env  # optional dependency: the rllib extra

    name = RLLIB_NAMES[env_id]
    register_env(name, lambda cfg: env_creator(cfg, env_id))
    return name


def ppo_config(
    env_config: Mapping[str, Any] | None = None,
    *,
    env_id: str = ENV_ID,
    num_env_runners: int = 2,
    rollout_fragment_length: int = 1024,
    minibatch_size: int = 256,
    num_epochs: int = 10,
) -> Any:
    """A ``ray.rllib.algorithms.ppo.PPOConfig`` for ``env_id`` with ``env_config`` keywords.

    Parameters
    ----------
    env_config : the env keywords (e.g. ``{"dispersion": "nominal"}``); None: the defaults.
    num_env_runners : sampling processes (2); each steps one env.
    rollout_fragment_length : env steps per runner per iteration (1024, SB3's ``n_steps``);
        the train batch is ``num_env_runners * rollout_fragment_length`` (at least 1 runner).
    minibatch_size, num_epochs : the SGD minibatch (256) and passes over the batch (10).

    ``.build_algo()`` on the result starts Ray if it is not running (``ray.init()``; pass
    your own ``ray.init(num_cpus=...)`` first to bound it).
    """
    for name, v, lo in (
        ("num_env_runners", num_env_runners, 0),
        ("rollout_fragment_length", rollout_fragment_length, 1),
        ("minibatch_size", minibatch_size, 1),
        ("num_epochs", num_epochs, 1),
    ):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ValueError(f"{name}: must be a whole number >= {lo}, got {v!r}")
    from ray.rllib.algorithms.ppo import PPOConfig  # optional dependency: the rllib extra
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    cfg = dict(env_config or {})
    gym.make(env_id, **cfg).close()  # validate the keywords here, not in a runner process
    batch = max(num_env_runners, 1) * rollout_fragment_length
    return (
        PPOConfig()
        .environment(register(env_id), env_config=cfg)
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=1,
            rollout_fragment_length=rollout_fragment_length,
        )
        .training(
            lr=3e-4,
            gamma=0.99,
            lambda_=0.95,
            clip_param=0.2,
            entropy_coeff=0.0,
            train_batch_size_per_learner=batch,
            minibatch_size=min(minibatch_size, batch),
            num_epochs=num_epochs,
        )
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[64, 64], fcnet_activation="tanh"))
    )
