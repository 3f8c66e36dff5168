"""Gradient tuning through the torch closed loop (issue 18 item 3).

- The torch closed loop (``torchdyn.closed_loop.rollout`` with the project's PID on torch
  tensors) equals the numba env flown by the numpy PID: same dispersed episode (the env's
  own draws and noise), same gains, same start -> same states and reward terms to 1e-9
  relative, in angle and torque mode.
- Its pieces equal the env's JIT functions (wind, servo, the PID's interpolation).
- The gradient of a window's cost with respect to the gains equals central differences of
  the same cost, and a tiny tuning run lowers the cost by a stated amount.
- ``flexrocket tune`` checks its flags before any work and writes a PID config that
  ``flexrocket evaluate`` flies.
"""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch (the 'diff' extra) not installed")

import flexrocket_env  # noqa: E402, F401
from agents.controllers.common import NUMPY_OPS, Actuator  # noqa: E402
from agents.controllers.pid import PIDConfig, PIDController  # noqa: E402
from agents.controllers.registry import make_controller  # noqa: E402
from flexrocket_env.cli import tune as cli_tune  # noqa: E402
from flexrocket_env.envs import _kernels as K  # noqa: E402
from flexrocket_env.experiments import gradtune as gt  # noqa: E402
from flexrocket_env.records import EPISODE, REWARDS, TASK  # noqa: E402
from flexrocket_env.torchdyn import closed_loop as cl  # noqa: E402

SEEDS = [5, 6]
PID = PIDConfig.load()


@pytest.fixture(autouse=True)
def _one_torch_thread():
    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(saved)


def numba_flight(mode: str, t0: float, n_steps: int):
    """The numba env flown by the numpy PID from 0 to t0 (the start), then n_steps more:
    (start, controller state, C, actuator, states (n_steps, N, n), terms (n_steps, N, nr))."""
    kw = {"action_mode": mode, "dispersion": "dispersed", "observation_mode": "sensors"}
    venv = gym.make_vec(
        "flexrocket/FlexRocket-v0",
        num_envs=len(SEEDS),
        vectorization_mode="vector_entry_point",
        **kw,
    )
    act = Actuator.from_task(venv.task)
    ctrl = PIDController(PID, act, act.dt, len(SEEDS))
    obs, _ = venv.reset(seed=SEEDS)
    ctrl.reset()
    for _ in range(round(t0 / act.dt)):
        obs, *_ = venv.step(ctrl.act(obs))
    start, cstate = cl.Start.from_core(venv.core), gt.controller_state(ctrl)
    ys, terms = [], []
    for _ in range(n_steps):
        obs, _r, term, _tr, _ = venv.step(ctrl.act(obs))
        assert not term.any()
        ys.append(venv.core.Y.copy())
        terms.append(venv.core.terms.copy())
    return start, cstate, np.array(venv.core.C), act, np.array(ys), np.array(terms)


@pytest.mark.parametrize(("mode", "n_steps"), [("angle", 25), ("torque", 25)])
def test_torch_closed_loop_equals_the_env(mode: str, n_steps: int) -> None:
    """0.5 s from t = 30 s (near max-q, wind and gust on): the torch loop's states and reward
    terms equal the env's to 1e-9 of each entry's scale over the window."""
    start, cstate, C, act, ys, terms = numba_flight(mode, 30.0, n_steps)
    ctrl = gt.torch_pid(PID, act, act.dt, cstate)
    out = cl.rollout(C, start, ctrl.act, n_steps)
    y = out["y"].detach().numpy()
    scale = np.abs(ys).max(axis=(0, 1))
    rel = np.abs(y - ys[-1]) / scale
    assert rel.max() < 1e-9, rel
    tt = out["terms"].detach().numpy()
    nr = REWARDS.index("reward_success")
    keep = [j for j in range(len(REWARDS)) if j != nr]
    err = np.abs(tt[..., keep] - terms[..., keep]).max()
    assert err < 1e-9 * np.abs(terms[..., keep]).max(), err
    assert bool(out["finite"].all()) and not bool(out["ended"].any())


@pytest.mark.slow
def test_torch_closed_loop_equals_the_env_longer() -> None:
    """Angle mode over 3 s (the torque-mode loop amplifies a last-bit difference by about
    x100 per 0.6 s, a float32 observation rounding then flips: see the README)."""
    start, cstate, C, act, ys, _ = numba_flight("angle", 30.0, 150)
    ctrl = gt.torch_pid(PID, act, act.dt, cstate)
    y = cl.rollout(C, start, ctrl.act, 150)["y"].detach().numpy()
    assert (np.abs(y - ys[-1]) / np.abs(ys).max(axis=(0, 1))).max() < 1e-9


def test_pieces_equal_the_env_functions() -> None:
    """Wind, angle servo and the PID's gain interpolation against the env's / numpy's."""
    rng = np.random.default_rng(3)
    N = 64
    D = np.zeros((N, EPISODE.size(2)))
    dv = EPISODE.view(D, 2)
    dv.wind_peak_mps = rng.uniform(-30, 30, N)
    dv.wind_peak_height_m = rng.uniform(8e3, 14e3, N)
    dv.wind_width_m = np.where(rng.random(N) < 0.2, 0.0, 4e3)
    dv.gust_amplitude_mps = rng.uniform(-15, 15, N)
    dv.gust_start_s = rng.uniform(30, 36, N)
    dv.gust_duration_s = np.where(rng.random(N) < 0.2, 0.0, rng.uniform(2, 4, N))
    h, t = rng.uniform(0, 2e4, N), rng.uniform(28, 40, N)
    w = cl.wind_speed(torch.as_tensor(h), torch.as_tensor(t), torch.as_tensor(D)).numpy()
    ref = np.array([K.wind_speed(h[i], t[i], D[i]) for i in range(N)])
    np.testing.assert_allclose(w, ref, rtol=1e-14, atol=1e-12)
    venv = gym.make_vec("flexrocket/FlexRocket-v0", num_envs=1, action_mode="angle")
    C = np.array(venv.core.C)
    lim = C[TASK.at.theta2_limit_rad]
    th2, th2d, cmd = rng.uniform(-lim, lim, N), rng.uniform(-0.4, 0.4, N), rng.uniform(-lim, lim, N)
    a = cl.servo_accel(*(torch.as_tensor(v) for v in (th2, th2d, cmd)), C).numpy()
    ref = np.array([K._servo_accel(th2[i], th2d[i], cmd[i], C) for i in range(N)])
    np.testing.assert_allclose(a, ref, rtol=1e-14, atol=1e-12)
    s = np.concatenate([rng.uniform(-0.1, 1.1, N), PID.schedule_burn_fraction])
    x = PID.schedule_burn_fraction
    for vals in (PID.kp, PID.ki, PID.kd):
        got = cl.TORCH_OPS.interp(torch.as_tensor(s), x, torch.tensor(vals, dtype=torch.float64))
        np.testing.assert_allclose(got.numpy(), NUMPY_OPS.interp(s, x, vals), rtol=1e-15, atol=0)


def _window(mode: str, n_steps: int):
    start, cstate, C, act, _, _ = numba_flight(mode, 30.0, 0)
    base = [torch.tensor(getattr(PID, k), dtype=torch.float64) for k in ("kp", "ki", "kd")]
    return start, cstate, C, act, base


@pytest.mark.parametrize(
    ("round_obs", "rtol"), [(False, 2e-4), pytest.param(True, 0.1, marks=pytest.mark.slow)]
)
def test_gradient_matches_central_differences(round_obs: bool, rtol: float) -> None:
    """d cost / d log-gain multipliers (torque mode, 0.2-s window at 30 s) by autograd
    against central differences (step 1e-3) of the same cost along a random direction: to
    2e-4 with float64 observations (the differences agree to 3e-5 at 1e-3 but scatter by
    3e-4 at 1e-4 and 1e-5: the cost has kinks, |tau|, |alpha|, the clamps and the
    anti-windup switch); with the env's float32 observations the cost is also a staircase
    at the rounding level: the differences scatter by about 5 % (steps 3e-4 to 3e-3), and
    the autograd gradient (through the rounding as an identity, equal to the float64 loop's
    to 3e-6) matches them to 10 %."""
    start, cstate, C, act, base = _window("torque", 0)
    n = 10

    def cost(theta: torch.Tensor, backward: bool = False) -> float:
        g = tuple(b * torch.exp(theta[i]) for i, b in enumerate(base))
        c, _ = gt.window_cost(C, start, cstate, PID, act, g, n, 0, backward, round_obs)
        return c

    theta = torch.zeros(3, len(base[0]), dtype=torch.float64, requires_grad=True)
    cost(theta, backward=True)
    grad = theta.grad.detach().clone()
    # only breakpoints 0.3 and 0.5 carry the window (burn fraction 0.43)
    assert float(grad[:, [2, 3]].abs().min()) > 0.0
    assert float(grad[:, [0, 1, 4, 5, 6]].abs().max()) == 0.0
    v = torch.as_tensor(np.random.default_rng(0).normal(size=theta.shape))
    eps = 1e-3
    with torch.no_grad():
        fd = (cost(eps * v) - cost(-eps * v)) / (2 * eps)
    ad = float((grad * v).sum())
    assert abs(ad - fd) <= rtol * abs(ad), (ad, fd)


def test_tune_lowers_the_cost_and_the_registry_flies_it(tmp_path, capsys) -> None:
    """A tiny run (2 episodes, one 0.2-s window at 30 s, 2 Adam steps): the window cost
    (minus the mean reward-term sum per step, -0.940479) falls by more than 3e-5 (measured:
    6.0e-5, to -0.940538; seeded, so reproducible), the
    tuned config is a PID config that the registry builds (what ``flexrocket evaluate
    --controller pid --pid-config FILE`` flies)."""
    out = tmp_path / "tune"
    argv = ["--action-mode", "angle", "--episodes", "2", "--window-starts", "30"]
    argv += [
        "--window",
        "0.2",
        "--iterations",
        "2",
        "--lr",
        "0.2",
        "--no-margins",
        "--out",
        str(out),
    ]
    assert cli_tune.main(argv) == 0
    res = json.loads((out / "tune.json").read_text())
    print("tiny run: cost", res["cost_before"], "->", res["cost_after"])
    assert res["cost_before"] - res["cost_after"] > 3e-5, res
    assert math.isclose(res["history"][0]["cost"], res["cost_before"])
    tuned = PIDConfig.load(str(out / "pid_tuned.yaml"))
    assert tuned.kp != PID.kp and tuned.kp[0] == PID.kp[0]  # untouched breakpoint kept
    # a non-empty --out is refused without --force
    assert cli_tune.main([*argv, "--iterations", "0"]) == 2
    assert "--force" in capsys.readouterr().err
    kw = {"action_mode": "angle", "dispersion": "dispersed"}
    ctrl, _, cfg = make_controller("pid", kw, {"pid": str(out / "pid_tuned.yaml")}, n=2)
    assert tuple(cfg["kp"]) == tuned.kp
    assert ctrl.act(np.zeros((2, 11), np.float32)).shape == (2, 1)


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (["--episodes", "0"], "--episodes"),
        (["--window-starts", "20,70"], "--window-starts"),
        (["--window-starts", "x"], "--window-starts"),
        (["--window", "0"], "--window"),
        (["--lr", "0"], "--lr"),
        (["--lr", "nan"], "--lr"),
        (["--action-mode", "rate"], "--action-mode"),
        (["--dispersion", "severe"], "--dispersion"),
        (["--pid-config", "no_such.yaml"], "--pid-config"),
        (["--iterations", "-1"], "--iterations"),
    ],
)
def test_cli_refuses_bad_flags(tmp_path, capsys, argv: list[str], flag: str) -> None:
    assert cli_tune.main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert flag in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


def test_tune_config_validation() -> None:
    with pytest.raises(ValueError, match="window_starts_s"):
        gt.TuneConfig(window_starts_s=(30.0, 20.0))
    with pytest.raises(ValueError, match="episodes"):
        gt.TuneConfig(episodes=0)
