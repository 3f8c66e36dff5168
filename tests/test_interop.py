"""The envs under torchrl and skrl, the tensor-based RL libraries (issue 16 item 4).

Skipped when the ``interop`` extra (torchrl, tensordict, skrl) is not installed.  torchrl's
``GymEnv`` builds the env by id, passing ``frameskip`` and dropping it on the ``TypeError``
an unknown keyword raises; ``check_env_specs`` steps the env and compares every tensor with
its declared spec.  torchrl takes a Gymnasium vector env with ``SAME_STEP`` or ``DISABLED``
autoreset only (it rejects ``NEXT_STEP``), and its info reader needs numeric info.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env  # noqa: F401  (registers the envs)
from flexrocket_env import ENV_ID, ENV_ID_3D

torch = pytest.importorskip("torch")
torchrl_envs = pytest.importorskip("torchrl.envs")
torchrl_utils = pytest.importorskip("torchrl.envs.utils")

#: episodes that end within a few steps (a tight attitude limit) and a short time limit
FAST = {"attitude_error_limit_deg": 0.5, "max_episode_steps": 25}


def _vector(mode: str, env_id: str = ENV_ID, n: int = 3) -> gym.vector.VectorEnv:
    return gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode,
        numeric_info=True, **FAST,
    )  # fmt: skip


@pytest.mark.parametrize("env_id", [ENV_ID, ENV_ID_3D])
def test_torchrl_gym_env_by_id(env_id):
    env = torchrl_envs.GymEnv(env_id, dispersion="off")
    torchrl_utils.check_env_specs(env, seed=0)
    m = 1 if env_id == ENV_ID else 2
    td = env.rollout(5, auto_reset=True)
    assert td["action"].shape == (5, m) and td["next", "reward"].shape == (5, 1)
    # the frames match the plain env's (torchrl adds nothing to the dynamics)
    plain = gym.make(env_id, dispersion="off")
    plain.reset(seed=0)
    env.set_seed(0)
    td = env.rollout(3, policy=lambda obs: torch.zeros(m), auto_reset=True)
    for k in range(3):
        obs, r, *_ = plain.step(np.zeros(m, np.float32))
        np.testing.assert_allclose(td["next", "observation"][k].numpy(), obs, rtol=0, atol=0)
        assert float(td["next", "reward"][k]) == pytest.approx(r, rel=1e-6)


@pytest.mark.parametrize("mode", ["SameStep", "Disabled"])
def test_torchrl_vector_env(mode):
    """The native vector env under ``GymWrapper``: specs hold, and episodes end and restart
    inside one 60-step rollout (3 rockets, all-zero actions: the tight limit ends them)."""
    env = torchrl_envs.GymWrapper(_vector(mode))
    assert env.batch_size == torch.Size([3])
    torchrl_utils.check_env_specs(env, seed=0)
    td = env.rollout(60, break_when_any_done=False)
    done = td["next", "done"].squeeze(-1)
    # every rocket ended at least twice in 60 steps (25-step limit): it was restarted, and
    # with DISABLED only torchrl's partial reset can do that (a step of an ended rocket raises)
    assert td.batch_size == torch.Size([3, 60]) and (done.sum(dim=1) >= 2).all()
    if mode == "SameStep":  # info is read into the tensordict, as numbers
        k = torch.nonzero(done[0]).flatten()[0].item()
        # torchrl puts the ended step (final_obs/final_info) in "next" and the new episode's
        # first observation and reset info in the next step's root
        assert float(td["next", "time_s"][0, k]) == pytest.approx(0.02 * (k + 1))
        assert float(td["time_s"][0, k + 1]) == 0.0
        assert td["next", "termination_code"].dtype == torch.int64


def test_torchrl_rejects_next_step():
    """Why the keywords exist: torchrl needs them (this pins the reason, not a bug of ours)."""
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", **FAST)
    with pytest.raises(RuntimeError, match="SAME_STEP or DISABLED"):
        torchrl_envs.GymWrapper(venv)


def test_skrl_wrap_env_single_and_vector():
    wrappers = pytest.importorskip("skrl.envs.wrappers.torch")
    env = wrappers.wrap_env(gym.make(ENV_ID, dispersion="off"), wrapper="gymnasium")
    obs, _ = env.reset()
    assert env.num_envs == 1 and obs.shape == (1, 11) and obs.dtype == torch.float32
    obs, r, te, tr, info = env.step(torch.zeros((1, 1)))
    assert r.shape == te.shape == tr.shape == (1, 1) and not bool(te)
    venv = wrappers.wrap_env(_vector("SameStep", n=4), wrapper="gymnasium")
    obs, _ = venv.reset()
    assert venv.num_envs == 4 and obs.shape == (4, 11)
    ends = 0
    for _ in range(30):
        obs, r, te, tr, info = venv.step(torch.zeros((4, 1)))
        ends += int((te | tr).sum())
        assert obs.shape == (4, 11) and r.shape == (4, 1) and torch.isfinite(r).all()
    assert ends >= 4  # every rocket ended at least once and was restarted
