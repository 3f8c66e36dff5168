"""Every registered controller follows the batch-first protocol, checked by behaviour
(:func:`agents.controllers.base.check_controller`), and the registry builds them by name."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("control")

import flexrocket_env  # noqa: E402,F401
from agents.controllers.base import ZeroController, check_controller  # noqa: E402
from agents.controllers.registry import REGISTRY, make_controller  # noqa: E402
from agents.rollout import rollout  # noqa: E402
from flexrocket_env import ENV_ID, ENV_ID_3D, ENV_ID_3D_V1, ENV_ID_3D_V2, ENV_ID_V1  # noqa: E402
from flexrocket_env.dynamics.params import ConfigError  # noqa: E402


def _obs(env_id: str, kw: dict, n: int, steps: int = 40) -> np.ndarray:
    """A batch of observations of n dispersed rockets after a few random steps."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    obs, _ = venv.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = rng.uniform(-0.2, 0.2, (n, venv.single_action_space.shape[0])).astype(np.float32)
        obs, *_ = venv.step(a)
    venv.close()
    return obs


CASES = [
    ("pid", ENV_ID, "torque"),
    ("pid", ENV_ID, "angle"),
    ("pid", ENV_ID_3D, "torque"),
    ("lqr", ENV_ID, "torque"),
    ("lqr", ENV_ID, "angle"),
    ("lqr", ENV_ID_3D, "torque"),
    ("zero", ENV_ID_3D, "torque"),
]


@pytest.mark.parametrize("name, env_id, mode", CASES)
def test_registered_controllers_follow_the_protocol(name, env_id, mode):
    base = {"dispersion": "dispersed", "action_mode": mode}
    _, kw, _ = make_controller(name, base, {}, env_id)
    obs = _obs(env_id, kw, 3)

    def make(n):
        return make_controller(name, base, {}, env_id, n=n)[0]

    check_controller(make, obs)
    m = 2 if env_id == ENV_ID_3D else 1
    assert make(3).act(obs).shape == (3, m)


def test_check_controller_catches_coupled_rows_and_a_bad_reset():
    """The checker fails a controller whose rows share state or whose reset ignores the mask."""

    class Coupled(ZeroController):
        def act(self, obs):
            return np.full((len(obs), 1), np.tanh(np.sum(obs)), np.float32)

    class ResetsAll:
        def __init__(self, n):
            self.n, self.k = n, np.zeros(n)

        def reset(self, mask=None):
            self.k[:] = 0.0  # ignores the mask

        def act(self, obs):
            self.k += 1.0
            return (0.1 * self.k).astype(np.float32).reshape(-1, 1)

    obs = _obs(ENV_ID, {}, 2, steps=0)
    with pytest.raises(AssertionError, match="together differ from alone"):
        check_controller(lambda n: Coupled(1, n), obs)
    with pytest.raises(AssertionError, match="reset\\(mask\\)"):
        check_controller(ResetsAll, obs)


def test_registry_names_and_errors():
    assert list(REGISTRY) == ["pid", "lqr", "zero", "pid_lr"]
    _, kw, cfg = make_controller("lqr", {"observation_mode": "sensors"}, {})
    assert kw["observation_mode"] == "full_state" and cfg["type"] == "lqr"
    assert REGISTRY["lqr"].envs == (ENV_ID, ENV_ID_3D, ENV_ID_V1, ENV_ID_3D_V1, ENV_ID_3D_V2)
    with pytest.raises(ConfigError, match="must be pid, lqr, zero, pid_lr or the path"):
        make_controller("bogus", {}, {})
    with pytest.raises(ConfigError, match="env_id"):
        make_controller("pid", {}, {}, "CartPole-v1")


def test_rollout_flies_a_vector_env_like_single_envs():
    """One loop for both: a 3-rocket vector env rollout gives each single env's episode."""
    kw = {"dispersion": "dispersed", "max_episode_steps": 300}
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    ctrl, _, _ = make_controller("pid", kw, {}, n=3)
    ep = rollout(venv, ctrl, [5, 6, 7])
    env = gym.make(ENV_ID, dispersion="dispersed", max_episode_steps=300)
    one, _, _ = make_controller("pid", kw, {})
    for i, s in enumerate((5, 6, 7)):
        e1 = rollout(env, one, s)
        assert e1.steps[0] == ep.steps[i] and e1.returns[0] == ep.returns[i]
        assert e1.reason[0] == ep.reason[i] and e1.success[0] == ep.success[i]
    assert set(ep.reason) <= {"time_limit", "burnout"} and (ep.steps == 300).all()
