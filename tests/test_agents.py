"""Classical baselines: configs, the PID's state handling, LQR closed forms, margins, flight."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

control = pytest.importorskip("control")

import flexrocket_env  # noqa: E402,F401
from agents import margins as M  # noqa: E402
from agents.controllers.base import ZeroController  # noqa: E402
from agents.controllers.common import Actuator  # noqa: E402
from agents.controllers.lqr import LQRConfig, LQRController, lqr_scalar_closed_form  # noqa: E402
from agents.controllers.pid import PIDConfig, PIDController  # noqa: E402
from flexrocket_env import linear as lin  # noqa: E402
from flexrocket_env.dynamics.params import ConfigError  # noqa: E402
from flexrocket_env.envs.task import make_task  # noqa: E402

ENV_ID = "flexrocket/FlexRocket-v0"


def _obs(err=0.0, gyro=0.0, s=0.5):
    o = np.zeros(11, np.float32)
    o[0] = 1.0
    o[1] = gyro / 0.1
    o[9] = err / 0.1
    o[10] = 1.0 - s
    return o


@pytest.fixture(scope="module")
def pid_angle():
    return PIDController(PIDConfig.load(), Actuator.from_task(make_task(action_mode="angle")), 0.02)


# -- configs ------------------------------------------------------------------------------
def test_builtin_configs_load():
    cfg = PIDConfig.load()
    assert len(cfg.kp) == len(cfg.schedule_burn_fraction)
    assert LQRConfig.load().bending_modes == 1


@pytest.mark.parametrize(
    "cls, kw, match",
    [
        (PIDConfig, {"kq": 1.0}, "kq: unknown key"),
        (PIDConfig, {"filter_hz": 30.0}, r"filter_hz: 30.0 is out of range, allowed \(0.0, 24.0\]"),
        (PIDConfig, {"kp": (1.0,)}, "kp: needs one value per breakpoint"),
        (PIDConfig, {"filter_type": "bessel"}, "filter_type: must be one of"),
        (LQRConfig, {"max_nozzle_deg": 0.0}, "max_nozzle_deg"),
        (LQRConfig, {"weights": 1}, "weights: unknown key"),
    ],
)
def test_bad_config_is_a_clear_error(cls, kw, match):
    with pytest.raises(ConfigError, match=match):
        cls.load(**kw)


def test_yaml_path_errors_name_the_file(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("kp: [1.0, 1.0]\nbogus: 3\n")
    with pytest.raises(ConfigError, match=r"mine.yaml: bogus: unknown key"):
        PIDConfig.load(str(f))


# -- PID state handling -------------------------------------------------------------------
def test_pid_act_and_reset(pid_angle):
    """act() returns a float32 (N, 1) batch in [-1, 1]; reset() clears the integrator and
    filters, so a reset controller repeats its first action (the Controller protocol)."""
    c = pid_angle
    c.reset()
    a0 = c.act(_obs(err=0.02)[None])
    assert a0.shape == (1, 1) and a0.dtype == np.float32 and -1.0 <= a0[0, 0] < 0.0
    for _ in range(20):
        a = c.act(_obs(err=0.02)[None])
    assert a[0, 0] < a0[0, 0]  # the integrator wound up (more negative command on a positive error)
    c.reset()
    np.testing.assert_array_equal(c.act(_obs(err=0.02)[None]), a0)
    z = ZeroController(2, n=3).act(np.zeros((3, 17), np.float32))
    assert z.shape == (3, 2) and z.dtype == np.float32 and not z.any()


@pytest.mark.parametrize("dt", [0.0, -0.02, math.nan, math.inf, 2.0, "0.02", True])
def test_pid_rejects_bad_dt(dt):
    with pytest.raises(ConfigError, match="dt"):
        PIDController(PIDConfig.load(), Actuator.from_task(make_task()), dt)


def test_pid_integrator_clamps_and_resets(pid_angle):
    c = pid_angle
    c.reset()
    for _ in range(5000):  # a persistent error for 100 s, command not saturated
        c.act(_obs(err=0.05)[None])
    assert abs(c.xi[0]) <= math.radians(c.config.integrator_limit_deg) + 1e-12
    assert c.xi[0] != 0.0
    c.reset()
    assert c.xi[0] == 0.0
    # after reset, the first action equals that of a fresh controller
    fresh = PIDController(c.config, c.actuator, c.dt)
    assert np.array_equal(c.act(_obs(err=0.01)[None]), fresh.act(_obs(err=0.01)[None]))


def test_pid_anti_windup_under_saturation():
    cfg = PIDConfig.load(integrator_limit_deg=30.0)
    c = PIDController(cfg, Actuator.from_task(make_task(action_mode="angle")), 0.02)
    for _ in range(2000):
        a = c.act(_obs(err=0.5)[None])  # kp e alone saturates the 6 deg nozzle
    assert a[0, 0] == pytest.approx(-1.0)
    assert c.xi[0] == 0.0  # conditional integration: no wind-up while saturated


def test_pid_gains_are_scheduled():
    cfg = PIDConfig.load()
    kp0, _, _ = cfg.gains(0.0)
    kp1, _, _ = cfg.gains(1.0)
    assert kp0 == cfg.kp[0] and kp1 == cfg.kp[-1] and kp1 < kp0


def test_bending_filter_attenuates_mode_two():
    from agents.controllers.pid import bending_filter

    F = bending_filter(PIDConfig.load(), 0.02)
    for f_hz in (17.8, 21.0, 24.0):  # mode 2 over the burn (aliased near Nyquist at burnout)
        assert abs(F(np.exp(2j * np.pi * f_hz * 0.02))) < 0.3
    assert abs(F(1.0)) == pytest.approx(1.0)
    assert abs(F(-1.0)) < 1e-9  # Tustin: zero at Nyquist (mode 2 aliases there)


# -- LQR ----------------------------------------------------------------------------------
@pytest.mark.parametrize("a, b, q, r", [(1.5, 7.0, 4.0, 0.5), (-0.3, 2.0, 1.0, 3.0)])
def test_scalar_lqr_matches_closed_form_riccati(a, b, q, r):
    K, S, E = control.lqr([[a]], [[b]], [[q]], [[r]])
    k, p = lqr_scalar_closed_form(a, b, q, r)
    assert S[0, 0] == pytest.approx(p, rel=1e-10)
    assert K[0, 0] == pytest.approx(k, rel=1e-10)
    assert E[0].real == pytest.approx(-math.sqrt(a * a + b * b * q / r), rel=1e-10)


def test_scalar_dlqr_matches_closed_form_riccati():
    a, b, q, r = 1.1, 0.5, 2.0, 1.0
    K, S, _ = control.dlqr([[a]], [[b]], [[q]], [[r]])
    # p = a^2 p - a^2 b^2 p^2 / (r + b^2 p) + q  ->  b^2 p^2 + (r - a^2 r - q b^2) p - q r = 0
    c1 = r - a * a * r - q * b * b
    p = (-c1 + math.sqrt(c1 * c1 + 4 * b * b * q * r)) / (2 * b * b)
    assert S[0, 0] == pytest.approx(p, rel=1e-9)
    assert K[0, 0] == pytest.approx(a * b * p / (r + b * b * p), rel=1e-9)


def test_lqr_needs_full_state():
    with pytest.raises(ConfigError, match="full_state"):
        LQRController(LQRConfig.load(), Actuator.from_task(make_task()), 0.02)


# -- margins at the frozen times -----------------------------------------------------------
@pytest.fixture(scope="module")
def nominal():
    return lin.nominal_trajectory()


@pytest.mark.parametrize("mode", ["angle", "torque"])
@pytest.mark.parametrize("when", ["lift-off", "max-q", "burnout"])
@pytest.mark.parametrize("bending", [False, True])
def test_pid_margins_meet_classical_targets(nominal, mode, when, bending):
    t = {"lift-off": 0.5, "max-q": nominal.max_q_time, "burnout": 69.9}[when]
    ctrl = PIDController(PIDConfig.load(), Actuator.from_task(make_task(action_mode=mode)), 0.02)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        L, sysc = M.pid_return_ratio(ctrl, t, bending, nominal)
        m = M.margins(L, t, "x", sysc)
    assert m.closed_loop_stable
    assert m.pm_deg >= 30.0
    assert not m.gm_low_db < 6.0 and m.gm_high_db >= 6.0
    if bending:
        assert m.bending_peak_db <= -6.0  # gain-stabilised
    assert m.meets_targets


@pytest.mark.parametrize("mode", ["angle", "torque"])
@pytest.mark.parametrize("when", ["lift-off", "max-q", "burnout"])
def test_lqr_margins_and_documented_bending_exception(nominal, mode, when):
    env = gym.make(ENV_ID, action_mode=mode, observation_mode="full_state")
    c = LQRController.from_env(env)
    t = {"lift-off": 0.5, "max-q": nominal.max_q_time, "burnout": 69.9}[when]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rigid = M.margins(*M.lqr_return_ratio(c, t, False, nominal)[:1], t, "rigid")
        L, sysc = M.lqr_return_ratio(c, t, True, nominal)
        flex = M.margins(L, t, "bending", sysc)
    assert rigid.meets_targets
    assert flex.closed_loop_stable and flex.pm_deg >= 30.0 and flex.gm_low_db >= 6.0
    # documented exception: the LQR feeds back mode 1 (phase-stabilised, actively damped),
    # so its loop gain near the mode is not below -6 dB (pinned: angle mode -9..0 dB,
    # torque mode 0..12 dB, where the free hinge leaves the mode less damped)
    lo, hi = (-9.0, 0.0) if mode == "angle" else (0.0, 12.0)
    assert lo < flex.bending_peak_db < hi


# -- flight ---------------------------------------------------------------------------------
def _fly(env, ctrl, seed):
    obs, info = env.reset(seed=seed)
    ctrl.reset()
    while True:
        obs, r, te, tr, info = env.step(ctrl.act(obs[None])[0])
        if te or tr:
            return info


@pytest.mark.parametrize("mode", ["angle", "torque"])
def test_pid_flies_a_dispersed_episode(mode):
    env = gym.make(ENV_ID, action_mode=mode, dispersion="dispersed")
    info = _fly(env, PIDController.from_env(env), 3)
    assert info["termination_reason"] == "burnout"


@pytest.mark.slow  # ~20-30 s: 56 margin evaluations
def test_design_script_writes_plots_and_margins(tmp_path):
    from flexrocket_env.cli import design

    assert design.main(["--out", str(tmp_path), "--times", "3"]) == 0
    for name in (
        "rigid_pitch.png",
        "bending_migration.png",
        "gyro_pole_zero.png",
        "nichols.png",
        "bode.png",
        "margins.csv",
        "margins.md",
    ):
        assert (tmp_path / name).stat().st_size > 200
    import csv

    with open(tmp_path / "margins.csv") as fh:
        rows = list(csv.DictReader(fh))
    pid = [r for r in rows if r["controller"] == "pid"]
    assert {r["time"] for r in pid} >= {"lift-off", "max-q", "burnout"}
    assert all(r["meets_targets"] == "True" for r in pid)


def test_lqr_flies_a_nominal_episode():
    env = gym.make(ENV_ID, action_mode="torque", observation_mode="full_state")
    info = _fly(env, LQRController.from_env(env), 0)
    assert info["termination_reason"] == "burnout"


def test_lqr_is_designed_for_the_envs_own_pitch_program():
    """from_env forwards every task field: a 60 deg final pitch gives a 60 deg nominal."""
    import gymnasium as gym

    from agents.controllers.lqr import LQRController

    env = gym.make("flexrocket/FlexRocket-v0", observation_mode="full_state", pitch_final_deg=60.0)
    ctrl = LQRController.from_env(env)
    assert ctrl.nominal.task.pitch_final_deg == 60.0
    assert abs(np.degrees(ctrl.nominal.y[-1, 2]) - 60.0) < 0.5
