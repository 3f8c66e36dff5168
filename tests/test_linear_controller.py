"""``PIDController.linear_controller``: the frozen-gain small-signal law the design study's
margins are computed from (agents/margins.py), checked against the controller it linearises.

The PID law is linear in its inputs while nothing saturates, so its frozen-time small-signal
model is exact there: from a nominal start (zero inputs, filters at rest) the outputs of
``command`` at a fixed burn fraction equal the zero-state response of
``linear_controller(s)`` to the same input sequence, sample for sample.  Those responses are
computed here with a plain numpy state recursion (x+ = A x + B u, y = C x + D u), the
structure (order, sample time, labels) against the documented law, and the gain schedule at
and between the breakpoints of ``configs/baselines/pid.yaml``.  These are the fast tests
that guard ``linear_controller`` in the mutation job (``tests/mutation.py --job agents``).
"""

from __future__ import annotations

import math

import control
import gymnasium as gym
import numpy as np
import pytest

import flexrocket_env  # noqa: F401  (registers the envs)
from agents.controllers import Actuator, PIDConfig, PIDController
from flexrocket_env.records import SENSORS

ENV = "flexrocket/FlexRocket-v0"
#: inputs of the small-signal law, in order
INPUTS = ["attitude_rad", "gyro_radps", "accel_mps2"]
#: the sensors entries they come from, and the pitch error (e = ref - att, ref = 0 here)
ATT, GYRO, ACCEL = (SENSORS.index(n) for n in ("attitude_at_sensor", "rate_gyro_at_sensor",
                                                "lateral_accelerometer"))  # fmt: skip
ERR, TTB = SENSORS.index("pitch_error_measured"), SENSORS.index("time_to_burnout_fraction")
SCALE_ATT, SCALE_GYRO, SCALE_ACCEL, SCALE_ERR = math.pi / 2, 0.1, 9.80665, 0.1


@pytest.fixture(scope="module")
def actuators() -> dict[str, Actuator]:
    return {
        m: Actuator.from_task(gym.make(ENV, action_mode=m).unwrapped.task)
        for m in ("angle", "torque")
    }


class ScheduledRelief(PIDController):
    """A PID whose accelerometer gain depends on the burn fraction (the ``load_relief(s)``
    hook the base class documents), so that the schedule argument is observable."""

    def load_relief(self, s):
        return 0.002 + 0.004 * np.asarray(s)


def _inputs(k: int, seed: int) -> np.ndarray:
    """(k, 3) small deviations (rad, rad/s, m/s^2), the first row zero (the nominal start
    the filters are reset to), then a step and random samples."""
    rng = np.random.default_rng(seed)
    u = np.zeros((k, 3))
    u[1:] = rng.normal(0.0, 1.0, (k - 1, 3)) * [2e-3, 1e-2, 0.3]
    u[1:6] += [1e-3, -5e-3, 0.2]  # a step on every input for a few samples
    return u


def _obs(u: np.ndarray, s: float) -> np.ndarray:
    """Scaled (k, 11) sensors observations carrying the deviations ``u`` at burn fraction s."""
    o = np.zeros((len(u), len(SENSORS)), np.float32)
    o[:, ATT] = u[:, 0] / SCALE_ATT
    o[:, GYRO] = u[:, 1] / SCALE_GYRO
    o[:, ACCEL] = u[:, 2] / SCALE_ACCEL
    o[:, ERR] = -u[:, 0] / SCALE_ERR  # pitch error = reference (0) - attitude
    o[:, TTB] = 1.0 - s
    return o


def _read_back(o: np.ndarray) -> np.ndarray:
    """The deviations the controller reads from the float32 observation (rad, rad/s, m/s^2)."""
    o = o.astype(np.float64)
    return np.column_stack([o[:, ATT] * SCALE_ATT, o[:, GYRO] * SCALE_GYRO,
                            o[:, ACCEL] * SCALE_ACCEL])  # fmt: skip


def _zero_state_response(sys, u: np.ndarray) -> np.ndarray:
    """y_k of x_{k+1} = A x_k + B u_k, y_k = C x_k + D u_k from x_0 = 0 (numpy only)."""
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    x = np.zeros(A.shape[0])
    y = np.empty(len(u))
    for k, uk in enumerate(u):
        y[k] = (C @ x + D @ uk)[0]
        x = A @ x + B @ uk
    return y


def _command_run(ctrl: PIDController, obs: np.ndarray) -> np.ndarray:
    ctrl.reset()
    return np.array([ctrl.command(o[None])[0] for o in obs])


CASES = {
    # the built-in PID: low-pass on gyro, accelerometer and attitude, integrator on
    "builtin": ({}, "angle", PIDController),
    # notch filter, attitude unfiltered, a constant load-relief gain on the accelerometer
    "notch_lr": (
        {"filter_type": "notch", "filter_attitude": False, "load_relief_gain": 0.004},
        "angle",
        PIDController,
    ),
    # no integral action (a pure PD: the PI block is the static gain kp)
    "pd": ({"ki": [0.0] * 7, "load_relief_gain": -0.003}, "angle", PIDController),
    # torque mode: the lower torque-mode filter; a burn-fraction dependent relief gain
    "torque_sched": ({"filter_type": "lowpass"}, "torque", ScheduledRelief),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("s", [0.0, 0.3, 0.42, 0.925, 1.0])
def test_linear_controller_is_the_small_signal_pid_law(actuators, case, s):
    """Outputs of ``command`` (rad) at a fixed burn fraction s, from a nominal start, equal the
    zero-state response of ``linear_controller(s)`` to the same inputs, to float32 input
    rounding (1e-6 of the largest command); s at breakpoints (0, 0.3, 1) and between."""
    over, mode, cls = CASES[case]
    cfg = PIDConfig.load(**over)
    act = actuators[mode]
    ctrl = cls(cfg, act, act.dt, 1)
    s32 = 1.0 - float(np.float32(1.0 - s))  # the burn fraction as the controller reads it
    obs = _obs(_inputs(60, seed=int(1000 * s) + len(case)), s)
    u = _read_back(obs)
    y_cmd = _command_run(ctrl, obs)
    assert np.abs(y_cmd).max() < 0.5 * act.theta2_limit_rad  # the law stays unsaturated
    assert np.abs(ctrl.xi).max() < ctrl.integrator_limit_rad  # ... and unclamped
    lin = ctrl.linear_controller(s32)
    y_lin = _zero_state_response(lin, u)
    scale = np.abs(y_cmd).max()
    assert scale > 1e-4  # the inputs move the command
    np.testing.assert_allclose(y_lin, y_cmd, rtol=0, atol=1e-6 * scale)


def _filter_order(cfg: PIDConfig, mode: str) -> int:
    """States of the bending filter (a biquad, or a unit gain when ``none``)."""
    return 0 if cfg.filter_type == "none" else 2


@pytest.mark.parametrize("case", sorted(CASES))
def test_linear_controller_structure(actuators, case):
    """A discrete system at the control interval, inputs (attitude, gyro, accelerometer),
    output the nozzle command; order = PI (1 with an integrator, 0 without) + the filter on
    the attitude (if filtered) + the gyro's filter + the accelerometer's (2 each; none when
    the relief gain is 0: a zero transfer function has no states)."""
    over, mode, cls = CASES[case]
    cfg = PIDConfig.load(**over)
    act = actuators[mode]
    lin = cls(cfg, act, act.dt, 1).linear_controller(0.5)
    assert lin.dt == act.dt
    assert list(lin.input_labels) == INPUTS
    assert list(lin.output_labels) == ["theta2_cmd_rad"]
    assert lin.name == "pid"  # the name python-control reports the system under
    nf = _filter_order(cfg, mode)
    n_pi = 1 if max(cfg.ki) > 0 else 0
    n_acc = nf if cfg.load_relief_gain != 0 or cls is ScheduledRelief else 0
    assert lin.nstates == n_pi + (nf if cfg.filter_attitude else 0) + nf + n_acc
    # the integrator: one pole at z = 1 exactly when ki > 0, none otherwise
    poles = np.linalg.eigvals(np.asarray(lin.A)) if lin.nstates else np.array([])
    assert int(np.sum(np.abs(poles - 1.0) < 1e-9)) == n_pi


@pytest.mark.parametrize("s", [0.0, 0.15, 0.2, 0.5, 0.61, 1.0])
def test_linear_controller_gain_schedule_at_and_between_breakpoints(actuators, s):
    """Filters off, no integrator: the law is static, D = [kp(s), kd(s), k_lr] with kp, kd
    interpolated linearly from the pid.yaml table (written out here), held at the ends;
    with the integrator its response to a unit attitude step is kp + k ki dt at sample k."""
    xs = [0.0, 0.15, 0.3, 0.5, 0.7, 0.85, 1.0]
    kp_t = [1.0, 0.918, 0.831, 0.715, 0.6, 0.515, 0.434]
    ki_t = [0.2, 0.184, 0.166, 0.143, 0.12, 0.103, 0.087]
    kd_t = [0.6, 0.551, 0.498, 0.429, 0.36, 0.309, 0.26]
    i = max(j for j in range(len(xs)) if xs[j] <= s)
    if i == len(xs) - 1:
        kp, ki, kd = kp_t[-1], ki_t[-1], kd_t[-1]
    else:
        w = (s - xs[i]) / (xs[i + 1] - xs[i])
        kp, ki, kd = ((1 - w) * t[i] + w * t[i + 1] for t in (kp_t, ki_t, kd_t))
    act = actuators["angle"]
    static = PIDConfig.load(filter_type="none", ki=[0.0] * 7, load_relief_gain=0.0025)
    lin = PIDController(static, act, act.dt, 1).linear_controller(s)
    assert lin.nstates == 0
    np.testing.assert_allclose(np.asarray(lin.D), [[kp, kd, 0.0025]], rtol=1e-12)
    pi_cfg = PIDConfig.load(filter_type="none")
    pi = PIDController(pi_cfg, act, act.dt, 1).linear_controller(s)
    step = np.zeros((8, 3))
    step[:, 0] = 1.0
    k = np.arange(8)
    np.testing.assert_allclose(
        _zero_state_response(pi, step), kp + (k + 1) * ki * act.dt, rtol=1e-12
    )


def test_linear_controller_frequency_response_against_python_control(actuators):
    """The built-in law's attitude, gyro and accelerometer channels at a few frequencies
    against python-control's own tf algebra of the documented law:
    H_att = (kp + ki dt z/(z-1)) F, H_gyro = kd F, H_accel = k_lr F, F the discretised
    2nd-order low-pass (Tustin, prewarped: unit gain at DC, -90 deg at the filter frequency)."""
    act = actuators["angle"]
    cfg = PIDConfig.load(load_relief_gain=0.004)
    ctrl = PIDController(cfg, act, act.dt, 1)
    s = 0.4
    kp, ki, kd = cfg.gains(s)
    dt = act.dt
    # F by hand: the continuous prototype wf^2 / (p^2 + 2 zeta wf p + wf^2), prewarped Tustin
    wf = 2 * math.pi * cfg.filter_hz
    F = control.sample_system(
        control.tf([wf**2], [1.0, 2 * cfg.filter_zeta * wf, wf**2]),
        dt,
        method="bilinear",
        prewarp_frequency=wf,
    )
    z = control.tf([1.0, 0.0], [1.0], dt)
    want = [(kp + ki * dt * z / (z - 1)) * F, kd * F, 0.004 * F]
    lin = ctrl.linear_controller(s)
    for w in (0.3, 2.0, 2 * math.pi * cfg.filter_hz, 100.0):
        zz = np.exp(1j * w * dt)
        got = np.asarray(lin(zz)).reshape(-1)
        exp = np.array([complex(np.asarray(h(zz)).reshape(-1)[0]) for h in want])
        np.testing.assert_allclose(got, exp, rtol=1e-9)
    # the filter itself: unit DC gain and -90 deg at its frequency (prewarped)
    assert abs(complex(np.asarray(F(1.0)).reshape(-1)[0]) - 1.0) < 1e-12
    fz = complex(np.asarray(F(np.exp(1j * wf * dt))).reshape(-1)[0])
    assert math.degrees(np.angle(fz)) == pytest.approx(-90.0, abs=1e-6)


def test_linear_controller_ignores_the_controller_state(actuators):
    """The frozen-gain model depends on s only: after flying (integrator, filters moved) and
    a partial reset, the model at s is the one of a fresh controller."""
    act = actuators["angle"]
    cfg = PIDConfig.load(load_relief_gain=0.002)
    fresh = PIDController(cfg, act, act.dt, 2).linear_controller(0.6)
    used = PIDController(cfg, act, act.dt, 2)
    o = np.vstack([_obs(_inputs(20, 3), 0.6)[:, None, :].repeat(2, axis=1)])
    for row in o:
        used.command(row)
    used.reset(np.array([True, False]))
    again = used.linear_controller(0.6)
    for m in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(np.asarray(getattr(again, m)), np.asarray(getattr(fresh, m)))
