"""The PID autopilot's edges against its module docstring, number by number (issue 19).

Written against the survivors of ``python tests/mutation.py --job agents``: the row-count
checks and their messages, the anti-windup test at the exact saturation limit and in the held
branch whose command falls back inside the limit, the torque-mode filter the constructor
builds, the filter restarted once (not every step) against an independent ``lfilter``, and
the row count ``from_env`` takes from a single and a vector env.  Every expected number is
computed here from the documented law, never by calling the code under test.

Since the law moved onto an array-ops namespace (``common.ArrayOps``, for the torch closed
loop of ``flexrocket tune``): every array operation of a control step goes through the
controller's ``ops`` in the documented order (the sensors read, the gain interpolation, the
clips, the anti-windup selection, the torque-mode servo's clip) with numpy's numbers; on torch
tensors (``torchdyn.closed_loop.TORCH_OPS``) the same law gives the numpy actions, shape
(N, 1), in both modes; and ``pid_lr`` (whose ``attitude_offset`` is the load relief) adds its
offset to the pitch error before the PID.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import signal

import flexrocket_env  # noqa: F401  (registers the env ids)
from agents.controllers import Actuator, PIDConfig, PIDController
from agents.controllers.common import NUMPY_OPS
from agents.controllers.observations import sensors
from agents.controllers.pid import bending_filter
from agents.controllers.pid_lr import PIDLRConfig, PIDLRController
from flexrocket_env.envs.task import make_task, make_task_v1

ENV = "flexrocket/FlexRocket-v0"
G0 = 9.80665
LIM = math.radians(6.0)  # the default gimbal limit


def _obs(s: float, e: float = 0.0, gyro: float = 0.0, att: float = math.pi / 2) -> np.ndarray:
    """One sensors observation (scales of flex_rocket_v0.py: attitude pi/2, rates 0.1 rad/s,
    pitch error 0.1 rad, obs 10 = 1 - burn fraction)."""
    o = np.zeros(11, np.float32)
    o[0], o[1], o[9], o[10] = att / (math.pi / 2), gyro / 0.1, e / 0.1, 1.0 - s
    return o


def _flat(**kw) -> PIDConfig:
    """Constant gains (no schedule), no filter: cmd = -(kp e + xi) exactly."""
    return PIDConfig.load(
        schedule_burn_fraction=(0.0, 1.0),
        kp=(kw.get("kp", 1.0),) * 2,
        ki=(kw.get("ki", 2.0),) * 2,
        kd=(0.0, 0.0),
        filter_type="none",
        filter_attitude=False,
        integrator_limit_deg=30.0,
    )


def _angle() -> Actuator:
    return Actuator.from_task(make_task(action_mode="angle"))


@pytest.mark.parametrize("n", [0, -1, 1.5, True])
def test_row_count_must_be_a_whole_number_of_one_or_more(n):
    with pytest.raises(ValueError, match=r"^n: the number of rows must be a whole number >= 1, "):
        PIDController(PIDConfig.load(), _angle(), 0.02, n)


@pytest.mark.parametrize("n", [1, 2, 3.0])
def test_row_counts_of_one_and_more_are_accepted(n):
    c = PIDController(PIDConfig.load(), _angle(), 0.02, n)
    assert c.n == int(n) and type(c.n) is int
    assert c.xi.shape == c.last_cmd.shape == (int(n),)
    assert c.act(np.stack([_obs(0.3, e=0.01)] * int(n))).shape == (int(n), 1)


def test_a_batch_of_the_wrong_size_is_an_error_naming_both_counts():
    c = PIDController(PIDConfig.load(), _angle(), 0.02, 2)
    with pytest.raises(ValueError, match=r"^obs: 2 rows expected, got 3$"):
        c.command(np.stack([_obs(0.3)] * 3))
    c1 = PIDController(PIDConfig.load(), _angle(), 0.02, 1)
    with pytest.raises(ValueError, match=r"^obs: 1 rows expected, got 2$"):
        c1.command(np.stack([_obs(0.3)] * 2))


def test_full_state_observation_is_refused():
    act = Actuator.from_task(make_task(observation_mode="full_state"))
    with pytest.raises(ValueError, match=r"^observation_mode: the PID autopilot reads the sen"):
        PIDController(PIDConfig.load(), act, 0.02)


def _xi_hitting(e: float, dt: float, kp: float, ki: float, target: float) -> float:
    """An integrator state xi0 for which -kp e - (xi0 + ki e dt) == target exactly."""
    xi0 = -kp * e - target - ki * e * dt
    for _ in range(200):
        cmd = (-kp * e + 0.0 * 0.0 + 0.0 * 0.0) - (xi0 + ki * e * dt)
        if cmd == target:
            return xi0
        xi0 = np.nextafter(xi0, np.inf if cmd > target else -np.inf)
    raise AssertionError("no integrator state hits the limit exactly")


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_command_exactly_at_the_limit_integrates(sign):
    """hold = (cmd > lim and xi decreases) or (cmd < -lim and xi increases): strict, so a
    command landing exactly on the limit is not saturated and xi takes its step."""
    dt, kp, ki = 0.02, 1.0, 2.0
    e = -0.01 * sign  # drives the command towards +lim (sign +1) or -lim (sign -1)
    c = PIDController(_flat(kp=kp, ki=ki), _angle(), dt)
    xi0 = _xi_hitting(float(np.float32(e / 0.1)) * 0.1, dt, kp, ki, sign * LIM)
    c.reset()
    c.xi[:] = xi0
    cmd = c.command(_obs(0.5, e=e)[None])
    e32 = float(np.float32(e / 0.1)) * 0.1
    assert cmd[0] == sign * LIM
    assert c.xi[0] == xi0 + ki * e32 * dt != xi0  # integrated, not held


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_held_step_falls_back_to_the_unsaturated_command(sign):
    """When the integration step alone would push the command past the stop, the step is
    held and the command is recomputed with the old xi: -(kp e + xi_old), inside the limit."""
    dt, kp, ki = 0.02, 1.0, 20.0
    e = -0.05 * sign
    e32 = float(np.float32(e / 0.1)) * 0.1
    # old command 0.9 lim, the step ki e dt adds 0.02 sign (> 0.1 lim): past the stop
    xi0 = -kp * e32 - 0.9 * sign * LIM
    c = PIDController(_flat(kp=kp, ki=ki), _angle(), dt)
    c.reset()
    c.xi[:] = xi0
    assert abs(-kp * e32 - (xi0 + ki * e32 * dt)) > LIM  # the step would saturate
    cmd = c.command(_obs(0.5, e=e)[None])
    assert c.xi[0] == xi0  # held
    assert cmd[0] == pytest.approx(-kp * e32 - xi0, rel=1e-12)
    assert cmd[0] == pytest.approx(0.9 * sign * LIM, rel=1e-9)
    assert c.last_cmd[0] == cmd[0]


def test_torque_mode_controller_uses_the_torque_mode_filter():
    """The constructor designs the filter of its actuator's mode: in torque mode at
    torque_mode_filter_hz / _zeta (2nd-order low-pass: |H| = 1 / (2 zeta) at the corner)."""
    cfg = PIDConfig.load()
    act = Actuator.from_task(make_task(action_mode="torque"))
    c = PIDController(cfg, act, 0.02)
    z = np.exp(2j * math.pi * cfg.torque_mode_filter_hz * 0.02)
    assert abs(c.filter_tf(z)) == pytest.approx(1 / (2 * cfg.torque_mode_filter_zeta), rel=1e-6)
    assert abs(c.accel_tf(z)) == pytest.approx(1 / (2 * cfg.torque_mode_filter_zeta), rel=1e-6)
    za = np.exp(2j * math.pi * cfg.filter_hz * 0.02)
    a = PIDController(cfg, _angle(), 0.02)
    assert abs(a.filter_tf(za)) == pytest.approx(1 / (2 * cfg.filter_zeta), rel=1e-6)


def test_gyro_filter_restarts_once_then_filters():
    """kd F(z) gyro alone (kp = ki = 0): the filter starts at rest on the first sample
    (steady state, output = input) and then filters: the command sequence is kd times
    scipy's lfilter of the gyro samples from that initial state."""
    cfg = PIDConfig.load(
        schedule_burn_fraction=(0.0, 1.0), kp=(0.0, 0.0), ki=(0.0, 0.0), kd=(0.5, 0.5),
        filter_attitude=False,
    )  # fmt: skip
    dt = 0.02
    c = PIDController(cfg, _angle(), dt)
    tf = bending_filter(cfg, dt, "angle")
    b, a = np.ravel(tf.num[0][0]), np.ravel(tf.den[0][0])
    rng = np.random.default_rng(3)
    g = np.float32(rng.uniform(-0.1, 0.1, 40) / 0.1) * 0.1  # as the controller reads them
    g = g.astype(np.float64)
    g[0] = 0.05
    zi = signal.lfilter_zi(b, a) * g[0]
    want, _ = signal.lfilter(b, a, g, zi=zi)
    c.reset()
    got = [c.command(_obs(0.4, gyro=float(x))[None])[0] for x in g]
    np.testing.assert_allclose(got, 0.5 * want, rtol=1e-5, atol=1e-9)  # float32 obs
    assert np.max(np.abs(0.5 * want[1:] - 0.5 * g[1:])) > 1e-3  # it really filters


def test_from_env_takes_one_row_for_a_single_env_and_one_per_sub_env():
    env = gym.make(ENV)
    assert PIDController.from_env(env).n == 1
    venv = gym.make_vec(ENV, num_envs=3, vectorization_mode="vector_entry_point")
    c = PIDController.from_env(venv)
    assert c.n == 3 and c.xi.shape == (3,)
    venv.close()


# -- the law on an array-ops namespace -------------------------------------------------------
class _Recording:
    """numpy's ArrayOps, logging the name of every call (a different object than NUMPY_OPS,
    so the sensors read takes the generic path)."""

    def __init__(self) -> None:
        self.log: list[str] = []

    def _rec(name):
        def f(self, *a):
            self.log.append(name)
            return getattr(NUMPY_OPS, name)(*a)

        return f

    as_float64 = _rec("as_float64")
    as_float32 = _rec("as_float32")
    clip = _rec("clip")
    where = _rec("where")
    interp = _rec("interp")


def _sensor_batch(n: int = 3, seed: int = 0) -> np.ndarray:
    """n sensors observations at burn fractions 0.2 .. 0.6, errors large enough to saturate
    one row."""
    rng = np.random.default_rng(seed)
    o = rng.uniform(-0.8, 0.8, (n, 11)).astype(np.float32)
    o[:, 9] = np.linspace(-0.5, 3.0, n)  # pitch error 0.1 rad per unit: one row saturates
    o[:, 10] = np.linspace(0.8, 0.4, n)  # 1 - burn fraction
    return o


def _pair(mode: str, ops):
    act = Actuator.from_task(make_task(action_mode=mode))
    cfg = PIDConfig.load()
    return PIDController(cfg, act, act.dt, 3), PIDController(cfg, act, act.dt, 3, ops=ops)


@pytest.mark.parametrize("mode", ["angle", "torque"])
def test_every_array_operation_goes_through_ops(mode):
    rec = _Recording()
    ref, c = _pair(mode, rec)
    for k in range(3):
        obs = _sensor_batch(seed=k)
        rec.log.clear()
        a = c.act(obs)
        np.testing.assert_array_equal(a, ref.act(obs))
        assert a.dtype == np.float32 and a.shape == (3, 1)
        law = ["as_float64", "interp", "interp", "interp", "clip", "where", "where", "clip"]
        out = ["as_float64", "clip", "as_float64"] + (["clip"] if mode == "torque" else [])
        assert rec.log == law + out + ["as_float32"], rec.log
    np.testing.assert_array_equal(c.xi, ref.xi)
    np.testing.assert_array_equal(c.last_cmd, ref.last_cmd)


@pytest.mark.parametrize("mode", ["angle", "torque"])
def test_the_law_on_torch_tensors_gives_the_numpy_actions(mode):
    torch = pytest.importorskip("torch")
    from flexrocket_env.torchdyn.closed_loop import TORCH_OPS

    ref, c = _pair(mode, TORCH_OPS)
    ref.act(_sensor_batch(seed=9))  # the first step (it starts the filters) is numpy only
    c.xi = torch.as_tensor(ref.xi.copy())
    for f in ("gyro_filter", "accel_filter", "attitude_filter"):
        for s in ("s1", "s2"):
            setattr(getattr(c, f), s, torch.as_tensor(getattr(getattr(ref, f), s).copy()))
    c._first[:] = False
    for k in range(4):
        obs = _sensor_batch(seed=k)
        a = c.act(torch.as_tensor(obs))
        want = ref.act(obs)
        assert tuple(a.shape) == (3, 1)
        np.testing.assert_allclose(a.numpy(), want, rtol=1e-6, atol=0)  # float32 both
        np.testing.assert_allclose(c.xi.numpy(), ref.xi, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(c.last_cmd.numpy(), ref.last_cmd, rtol=1e-12, atol=1e-15)
    assert np.abs(ref.last_cmd).max() == pytest.approx(ref.limit_rad)  # one row saturated


def test_pid_lr_adds_its_offset_to_the_pitch_error():
    """Flat gains, no filters, no constant relief: cmd = -(kp e' + xi), xi += ki e' dt with
    e' = e + off, off = attitude_offset(...) of a twin controller fed the same sensors."""
    kp, ki = 0.8, 0.3
    cfg = PIDLRConfig.load(
        schedule_burn_fraction=(0.0, 1.0), kp=(kp, kp), ki=(ki, ki), kd=(0.0, 0.0),
        filter_type="none", filter_attitude=False, load_relief_gain=0.0,
        integrator_limit_deg=30.0,
    )  # fmt: skip
    task = make_task_v1(dispersion="off", action_mode="angle")
    act = Actuator.from_task(task)
    c, twin = PIDLRController(cfg, act, task.dt, 2), PIDLRController(cfg, act, task.dt, 2)
    first = np.ones(2, dtype=bool)
    xi = np.zeros(2)
    rng = np.random.default_rng(4)
    offs = []
    for _ in range(30):
        obs = np.zeros((2, 11), np.float32)
        obs[:, 2] = rng.uniform(-0.3, 0.3, 2)  # lateral accelerometer, g per unit
        obs[:, 6] = rng.uniform(-0.2, 0.2, 2)  # nozzle angle
        obs[:, 9] = rng.uniform(-0.05, 0.05, 2)  # pitch error
        obs[:, 10] = 1.0 - np.array([0.45, 0.5])  # burn fractions where k_lr > 0
        o = sensors(obs, act)
        off = twin.attitude_offset(o, o["burn_fraction"], None, first)
        first[:] = False
        e = o["pitch_error_measured"] + off
        xi = np.clip(xi + ki * e * task.dt, -math.radians(30.0), math.radians(30.0))
        want = np.clip(-kp * e - xi, -c.limit_rad, c.limit_rad)
        np.testing.assert_allclose(c.command(obs), want, rtol=1e-12, atol=1e-15)
        offs.append(off)
    assert np.abs(offs).max() > 1e-3  # the relief is active, not zero
