"""Declared layouts (flexrocket_env.records): indices, pack/unpack, views, scales, tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexrocket_env import records as R
from flexrocket_env.records import Field, Record


def test_indices_follow_the_declaration_order_and_sizes() -> None:
    rec = Record("demo", (Field("a"), Field("b", 3), Field("c", lambda mu: mu), Field("d")))
    assert rec.at.a == 0 and rec.at.b == 1
    assert rec.at.c == 4 and not hasattr(rec.at, "d")  # d: its position depends on mu
    assert rec.blocks.c == (4, 0, 0) and rec.blocks.d == (4, 1, 0)
    assert rec.index("d", mu=5) == 9 and rec.size(5) == 10
    assert rec.slice("b") == slice(1, 4)
    assert rec.item_names(2) == ("a", "b1", "b2", "b3", "c1", "c2", "d")
    with pytest.raises(TypeError, match="depends on mu"):
        len(rec)


def test_quadratic_block_sizes() -> None:
    rec = Record("q", (Field("m", lambda mu: mu * mu), Field("t")))
    assert rec.blocks.t == (0, 0, 1) and rec.size(3) == 10
    with pytest.raises(ValueError, match="quadratic"):
        Record("bad", (Field("m", lambda mu: mu**3),))


def test_bad_declarations_raise_naming_the_field() -> None:
    with pytest.raises(ValueError, match="duplicate field names \\['a'\\]"):
        Record("dup", (Field("a"), Field("a")))
    with pytest.raises(ValueError, match="identifier"):
        Field("not a name")
    with pytest.raises(ValueError, match="scale of 'x'"):
        Field("x", scale=-1.0)
    with pytest.raises(KeyError, match="no field 'nope'"):
        R.INFO.index("nope")


def test_pack_unpack_view_round_trip() -> None:
    mu = 2
    y = R.STATE.pack(mu, theta1_rad=1.5, q=[0.1, -0.2], theta2_rate_radps=0.3)
    assert y.shape == (8 + 2 * mu,)
    d = R.STATE.unpack(y, mu)
    assert d["theta1_rad"] == 1.5 and d["x_m"] == 0.0
    np.testing.assert_array_equal(d["q"], [0.1, -0.2])
    v = R.STATE.view(y, mu)
    v.u1_mps = 7.0
    v["q_rate"] = [1.0, 2.0]
    assert y[R.STATE.at.u1_mps] == 7.0 and v.theta2_rate_radps == 0.3
    np.testing.assert_array_equal(y[R.STATE.slice("q_rate", mu)], [1.0, 2.0])
    batch = np.stack([y, 2 * y])
    np.testing.assert_array_equal(R.STATE.get(batch, "theta1_rad", mu), [1.5, 3.0])
    assert R.STATE.as_dict(y, mu)["q2_m"] == -0.2
    with pytest.raises(ValueError, match="length 12"):
        R.STATE.unpack(np.zeros(5), mu)


def test_unscale_uses_the_declared_scales() -> None:
    sym = {"theta2_limit_rad": 0.1, "rate_limit_radps": 0.3, "burn_time_s": 70.0}
    obs = np.ones(len(R.SENSORS), dtype=np.float32)
    u = R.SENSORS.unscale(obs, symbols=sym)
    assert u["attitude_at_sensor"] == pytest.approx(0.5 * math.pi)
    assert u["lateral_accelerometer"] == pytest.approx(9.80665)
    assert u["nozzle_angle"] == pytest.approx(0.1) and u["time_to_burnout_fraction"] == 70.0
    with pytest.raises(KeyError, match="theta2_limit_rad"):
        R.SENSORS.scales()


def test_the_3d_records_extend_the_planar_ones() -> None:
    # one name, one meaning, one index in both envs
    for a, b in ((R.INFO, R.INFO_3D), (R.SENSORS, R.SENSORS_3D), (R.TASK, R.TASK_3D)):
        assert b.names[: len(a.names)] == a.names
        assert all(b.index(n) == a.index(n) for n in a.names)
    assert len(R.SENSORS) == 11 and len(R.SENSORS_3D) == 17
    assert R.PARAMS.names[:27] == R.PARAMS_3D.names[:27]
    assert R.STATE.size(2) == 12 and R.STATE_3D.size(4) == 25
    assert R.FULL_STATE.size(2) == R.STATE.size(2) + 3
    assert R.FULL_STATE_3D.size(4) == 21 + 2 * 4


def test_every_reward_weight_is_a_task_constant() -> None:
    for f in R.REWARDS.fields:
        assert f.weight in R.TASK.names
    assert R.END_REASONS[R.ENDS.at.success] == "burnout" and R.END_REASONS[R.ENDS.at.none] == ""


def test_an_added_reward_term_and_observation_entry_follow_everywhere() -> None:
    """Adding a term or an entry is one declaration: indices, names, weights, tables follow."""
    extra = Field("reward_smooth", doc="-w (rate / limit)^2", weight="w_smooth")
    rewards = Record("rewards", R.REWARDS.fields + (extra,))
    task = Record("task", R.TASK.fields + (Field(extra.weight),))
    assert rewards.names[-1] == "reward_smooth" and rewards.at.reward_smooth == len(R.REWARDS)
    assert task.at.w_smooth == len(R.TASK)
    assert "| 5 | `reward_smooth` | -w (rate / limit)^2 | `w_smooth` |" in rewards.table(
        ("num", "name", "doc", "weight")
    )
    entry = Field("nose_deflection", unit="m", scale=0.5, doc="elastic nose deflection")
    sensors = R.SENSORS.extend("sensors", (entry,))
    assert sensors.at.nose_deflection == 11 and len(sensors) == 12
    assert sensors.scales(symbols=dict.fromkeys(("theta2_limit_rad", "rate_limit_radps",
                                                 "burn_time_s"), 1.0))[11] == 0.5  # fmt: skip
    assert sensors.table(("num", "doc")).splitlines()[-1] == "| 11 | elastic nose deflection |"


def test_env_docstring_tables_are_the_declared_ones() -> None:
    """The observation tables of the env docstrings are the declarations' tables."""
    from flexrocket_env.envs.flex_rocket3d_v0 import FlexRocket3DEnv
    from flexrocket_env.envs.flex_rocket_v0 import FlexRocketEnv

    def dedent(doc: str) -> str:
        return "\n".join(line.strip() for line in doc.splitlines())

    heads = {"doc": "Observation"}
    planar = R.SENSORS.table(("num", "doc", "scale", "typical", "unit"), heads)
    assert planar in dedent(FlexRocketEnv.__doc__ or "")
    # the 3-D env's rows of its own entries (0-10 are the planar ones, grouped in its table)
    rows = R.SENSORS_3D.table(("num", "doc", "scale", "unit"), heads).splitlines()
    own = "\n".join(rows[2 + len(R.SENSORS) :])
    assert own in dedent(FlexRocket3DEnv.__doc__ or "")
    # the reward of both docstrings is the sum of the declared terms, in their order
    total = " + ".join(R.REWARDS.names)
    flat = " ".join(dedent(FlexRocketEnv.__doc__ or "").replace("*", "").split())
    assert f"reward = {total}" in flat


@pytest.mark.parametrize("env_id", ["flexrocket/FlexRocket-v0", "flexrocket/FlexRocket3D-v0"])
def test_the_kernels_scale_observations_by_the_declared_scales(env_id: str) -> None:
    """unscale(obs) by the declarations gives back the physical values of info and state."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401

    env = gym.make(env_id, dispersion="off")
    obs, info = env.reset(seed=0)
    a = np.full(env.action_space.shape, 0.2, dtype=np.float32)
    for _ in range(30):
        obs, _, te, _, info = env.step(a)
        if te:  # stepping on after the end raises ResetNeeded
            break
    core = env.unwrapped.core
    u = core.obs_record.unscale(obs, core.mu, core.constants)
    tol = dict(rel=1e-6, abs=1e-6)
    assert u["altitude"] == pytest.approx(info["altitude_m"], **tol)
    assert u["speed"] == pytest.approx(info["speed_mps"], **tol)
    assert u["dynamic_pressure"] == pytest.approx(info["qbar_Pa"], **tol)
    assert u["nozzle_angle"] == pytest.approx(info["theta2_rad"], **tol)
    assert u["nozzle_rate"] == pytest.approx(info["theta2_rate_radps"], **tol)
    assert u["pitch_reference"] == pytest.approx(info["pitch_ref_rad"], **tol)
    tb = core.constants["burn_time_s"]
    assert u["time_to_burnout_fraction"] == pytest.approx(tb - info["time_s"], **tol)
    np.testing.assert_allclose(obs * core.obs_scales, [u[n] for n in core.obs_record.names])
    # the full state observation unscales to the state, by name
    env = gym.make(env_id, dispersion="off", observation_mode="full_state")
    obs, info = env.reset(seed=0)
    for _ in range(30):
        obs, _, te, _, info = env.step(a)
        if te:  # stepping on after the end raises ResetNeeded
            break
    core = env.unwrapped.core
    u = core.obs_record.unscale(obs, core.mu, core.constants)
    y = core.model.model.state.unpack(core.Y[0], core.mu)
    np.testing.assert_allclose(u["q"], y["q"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(u["theta2"], y["theta2_rad"], rtol=1e-6, atol=1e-9)
    assert u["pitch_error"] == pytest.approx(info["pitch_error_rad"], rel=1e-5, abs=1e-7)
