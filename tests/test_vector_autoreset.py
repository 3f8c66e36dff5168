"""The native vector envs' autoreset modes and numeric info against Gymnasium's own
``SyncVectorEnv`` of the single env (issue 16 item 4).

Same seeds and actions, so every observation, reward, termination, truncation and info entry
must be equal (bit for bit: both run the same kernel on the same draws); with ``SAME_STEP`` also
``final_obs``/``final_info``, and with ``DISABLED`` the partial resets through ``reset_mask``.
A tight attitude limit (0.5 deg) and ``max_episode_steps=25`` end episodes by termination
and by truncation, at different steps in the three sub-envs, within the 60 steps.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import flexrocket_env  # noqa: F401  (registers the envs)
from agents.rollout import rollout
from flexrocket_env import ENV_ID, ENV_ID_3D
from flexrocket_env.dynamics.params import ConfigError, UnknownKeywordError
from flexrocket_env.records import END_REASONS

N, STEPS, LIMIT = 3, 60, 25
KW = {"attitude_error_limit_deg": 0.5}


def _pair(mode: AutoresetMode, env_id: str = ENV_ID, **kw):
    kw = {**KW, **kw}
    native = gym.make_vec(
        env_id,
        num_envs=N,
        vectorization_mode="vector_entry_point",
        max_episode_steps=LIMIT,
        autoreset_mode=mode,
        **kw,
    )
    sync = SyncVectorEnv(
        [lambda: gym.make(env_id, max_episode_steps=LIMIT, **kw)] * N, autoreset_mode=mode
    )
    return native, sync


def _assert_infos_equal(a: dict, b: dict, where: str) -> None:
    """Same keys and masks; equal values where the mask is set (recursing into dicts)."""
    assert set(a) == set(b), (where, set(a) ^ set(b))
    for k in a:
        if k.startswith("_"):
            np.testing.assert_array_equal(a[k], b[k], err_msg=f"{where}: {k}")
        elif isinstance(a[k], dict):
            _assert_infos_equal(a[k], b[k], f"{where}.{k}")
        else:
            m = a["_" + k]
            for i in np.flatnonzero(m):
                np.testing.assert_array_equal(a[k][i], b[k][i], err_msg=f"{where}: {k}[{i}]")


def _actions(rng: np.random.Generator, m: int = 1) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (N, m)).astype(np.float32)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_autoreset_matches_sync_vector_env(mode):
    native, sync = _pair(mode)
    assert native.metadata["autoreset_mode"] == mode == native.unwrapped.autoreset_mode
    o1, i1 = native.reset(seed=7)
    o2, i2 = sync.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    _assert_infos_equal(i1, i2, "reset")
    rng = np.random.default_rng(0)
    ends = terms = truncs = 0
    for t in range(STEPS):
        a = _actions(rng)
        s1, s2 = native.step(a), sync.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated"), s1[:4], s2[:4]):
            np.testing.assert_array_equal(x, y, err_msg=f"step {t}: {name}")
        _assert_infos_equal(s1[4], s2[4], f"step {t}")
        terms += int(s1[2].sum())
        truncs += int(s1[3].sum())
        if mode == AutoresetMode.SAME_STEP and (s1[2] | s1[3]).any():
            ends += 1
            info = s1[4]
            done = s1[2] | s1[3]
            np.testing.assert_array_equal(info["_final_obs"], done)
            assert info["time_s"][done].max() == 0.0  # the returned rows are new episodes
            assert (info["final_info"]["time_s"][done] > 0.0).all()
            assert all(info["final_obs"][i] is None for i in np.flatnonzero(~done))
    assert terms >= 2 and truncs >= 1  # both kinds of end were exercised
    assert mode == AutoresetMode.NEXT_STEP or ends >= 2


def test_disabled_needs_reset_mask():
    native, sync = _pair(AutoresetMode.DISABLED)
    rng = np.random.default_rng(1)
    native.reset(seed=3)
    sync.reset(seed=3)
    restarts = 0
    for t in range(STEPS):
        a = _actions(rng)
        s1, s2 = native.step(a), sync.step(a)
        for x, y in zip(s1[:4], s2[:4]):
            np.testing.assert_array_equal(x, y, err_msg=f"step {t}")
        _assert_infos_equal(s1[4], s2[4], f"step {t}")
        done = s1[2] | s1[3]
        if done.any():
            if restarts == 0:  # stepping an ended sub-env without a reset is an error
                with pytest.raises(ValueError, match=r"reset_mask"):
                    native.step(a)
            restarts += 1
            r1 = native.reset(options={"reset_mask": done})
            r2 = sync.reset(options={"reset_mask": done})
            np.testing.assert_array_equal(r1[0], r2[0])
            _assert_infos_equal(r1[1], r2[1], f"reset {t}")
    assert restarts >= 2


@pytest.mark.parametrize("env_id", [ENV_ID, ENV_ID_3D])
def test_numeric_info_single_and_vector(env_id):
    """``numeric_info=True``: no strings in info, the end code named by ``END_REASONS``; the
    rest of info and the whole flight unchanged."""
    m = 1 if env_id == ENV_ID else 2
    native, sync = _pair(AutoresetMode.NEXT_STEP, env_id, numeric_info=True)
    plain = gym.make_vec(
        env_id, num_envs=N, vectorization_mode="vector_entry_point", max_episode_steps=LIMIT,
        **KW,
    )  # fmt: skip
    infos = [e.reset(seed=5)[1] for e in (native, sync, plain)]
    rng = np.random.default_rng(2)
    codes = set()
    for t in range(40):
        a = _actions(rng, m)
        (o1, *_, i1), (o2, *_, i2), (o3, *_, i3) = (e.step(a) for e in (native, sync, plain))
        np.testing.assert_array_equal(o1, o3)
        _assert_infos_equal(i1, i2, f"step {t}")
        assert all(v.dtype != object for k, v in i1.items() if isinstance(v, np.ndarray)), (
            "a non-numeric info entry"
        )
        assert i1["termination_code"].dtype == np.int64
        reasons = np.asarray(END_REASONS, dtype=object)[i1["termination_code"]]
        np.testing.assert_array_equal(reasons, i3["termination_reason"])
        assert set(i1) - {"termination_code", "_termination_code"} == set(i3) - {
            "termination_reason",
            "_termination_reason",
        }
        codes.update(i1["termination_code"].tolist())
    assert len(codes) >= 2  # running and at least one end
    assert "termination_reason" not in infos[0]


def test_bad_autoreset_mode_and_numeric_info_name_the_keyword():
    with pytest.raises(ValueError, match=r"autoreset_mode: must be .*'NextStep'"):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                     autoreset_mode="next")  # fmt: skip
    for bad in ("yes", 1):
        with pytest.raises(ValueError, match="numeric_info: must be True or False"):
            gym.make(ENV_ID, numeric_info=bad)


@pytest.mark.parametrize("env_id", [ENV_ID, ENV_ID_3D])
def test_unknown_keyword_is_a_type_error(env_id):
    """Wrappers probe keywords and catch ``TypeError`` (torchrl drops ``frameskip`` when the
    message says "unexpected keyword argument 'frameskip'"); it is still a ConfigError."""
    for make in (
        lambda: gym.make(env_id, frameskip=1),
        lambda: gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point",
                             frameskip=1),
    ):  # fmt: skip
        with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'") as e:
            make()
        assert isinstance(e.value, ConfigError) and isinstance(e.value, UnknownKeywordError)
        assert "frameskip: unknown keyword argument of" in str(e.value)
        assert "numeric_info" in str(e.value)  # the allowed keywords are listed


class _FullTorque:
    """Full nozzle torque: tumbles past the tight attitude limit within a few steps."""

    observation_mode = "sensors"

    def reset(self, mask=None) -> None:
        pass

    def act(self, obs):
        return np.ones((len(obs), 1), dtype=np.float32)


def test_rollout_reads_the_numeric_end_code():
    """``agents.rollout`` names the end from ``termination_code`` as from the string."""
    eps = []
    for numeric in (False, True):
        venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                            max_episode_steps=LIMIT, numeric_info=numeric, **KW)  # fmt: skip
        eps.append(rollout(venv, _FullTorque(), seed=0))
    assert eps[0].reason.tolist() == eps[1].reason.tolist() == ["attitude_error_limit"] * 2
    np.testing.assert_array_equal(eps[0].steps, eps[1].steps)
    assert eps[0].steps.max() < LIMIT
