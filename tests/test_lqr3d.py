"""The two-axis LQR of FlexRocket3D-v0 (agents.controllers.lqr3d) and the 3-D margins
(agents.margins): design by name, the mirror symmetry of the gains, per-axis and MIMO
margins, flights, ``flexrocket design --env`` and ``evaluate --controller lqr`` on 3-D."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

control = pytest.importorskip("control")

import flexrocket_env  # noqa: E402, F401
from agents import margins as M  # noqa: E402
from agents.controllers.lqr import LQRConfig  # noqa: E402
from agents.controllers.lqr3d import LQR3DController, design_state_names3d  # noqa: E402
from agents.controllers.pid3d import PID3DController  # noqa: E402
from agents.controllers.registry import make_controller  # noqa: E402
from agents.rollout import rollout  # noqa: E402
from flexrocket_env import ENV_ID_3D  # noqa: E402
from flexrocket_env.dynamics.params import ConfigError  # noqa: E402
from flexrocket_env.linear3d import nominal_trajectory  # noqa: E402

#: the reflection y1 <-> z1 on one plane's design states (rotations and the command change
#: sign, translations and the modal deflections of the other plane's axis do not: the
#: yaw-plane gain is the pitch-plane gain times these signs)
MIRROR = np.array([1, -1, 1, 1, 1, -1, -1])


@pytest.fixture(scope="module")
def nominal():
    return nominal_trajectory()


@pytest.fixture(scope="module", params=["angle", pytest.param("torque", marks=pytest.mark.slow)])
def ctrls(request):
    mode = request.param
    env = gym.make(ENV_ID_3D, action_mode=mode, observation_mode="full_state")
    lqr = LQR3DController.from_env(env)
    pid = PID3DController.from_env(gym.make(ENV_ID_3D, action_mode=mode))
    return mode, lqr, pid


def test_design_states_by_name_and_mirror_symmetric_gains(ctrls):
    mode, lqr, _ = ctrls
    names = design_state_names3d(1)
    assert lqr.design_names == names
    assert names[:2] == ("theta1_rad", "u2_mps") and names[7:9] == ("yaw_rad", "u3_mps")
    assert lqr.gains.shape == (lqr.times.size, 2, 16)
    h = len(names) // 2
    for t in (0.5, 34.0, 69.9):
        k = lqr.gain_at(t)
        # the planes decouple in the model (in-plane nominal), so in the gain
        assert np.abs(k[0, h : 2 * h]).max() < 1e-9 * np.abs(k).max()
        assert np.abs(k[1, :h]).max() < 1e-9 * np.abs(k).max()
        # the yaw gain is the mirrored pitch gain; gravity (pitch plane only) is the one
        # asymmetry: < 0.6 % on the (tiny) lateral-velocity gain, < 0.03 % elsewhere
        mirrored = k[0, :h] * MIRROR
        np.testing.assert_allclose(k[1, h : 2 * h], mirrored, rtol=3e-4, atol=1e-4)
        assert k[1, h + 1] == pytest.approx(mirrored[1], rel=6e-3)
        assert k[1, -1] == pytest.approx(k[0, -2], rel=1e-4)
    assert lqr.gain_at(np.array([10.0, 20.0])).shape == (2, 2, 16)


def test_lqr3d_checks_its_inputs():
    env = gym.make(ENV_ID_3D)
    with pytest.raises(ConfigError, match="observation_mode"):
        LQR3DController.from_env(env)
    env = gym.make(ENV_ID_3D, observation_mode="full_state")
    c = LQR3DController.from_env(env, LQRConfig.load())
    with pytest.raises(ValueError, match="obs"):
        c.act(np.zeros((1, 5), dtype=np.float32))
    # the protocol (rows together = rows alone, reset by mask): tests/test_controllers.py


def _toy_loop(dt=0.02):
    """A coupled, stable 2 x 2 discrete loop (zoh of a fixed random continuous system)."""
    rng = np.random.default_rng(3)
    A = -np.diag([1.0, 2.0, 5.0, 0.5]) + 0.3 * rng.normal(size=(4, 4))
    B, C = rng.normal(size=(4, 2)), rng.normal(size=(2, 4))
    return control.c2d(control.ss(A, B, C, np.zeros((2, 2))), dt)


def test_axis_loop_and_disk_margins_against_closed_forms():
    L = _toy_loop()
    z = np.exp(1j * np.array([0.3, 2.0, 9.0]) * L.dt)
    Lf = L(z)
    for i, j in ((0, 1), (1, 0)):
        want = Lf[i, i] - Lf[i, j] * Lf[j, i] / (1.0 + Lf[j, j])  # loop i, loop j closed
        np.testing.assert_allclose(M.axis_loop(L, i)(z).reshape(-1), want, rtol=1e-8)
    dm = M.disk_margins(L, 0.0)
    # control.disk_margins (SISO) equals the balanced formula 2 / max |S - T| by hand
    omega = np.geomspace(0.1, 0.999 * math.pi / L.dt, 2000)
    for i in (0, 1):
        s = 1.0 / (1.0 + M.axis_loop(L, i)(np.exp(1j * omega * L.dt)).reshape(-1))
        assert dm.loop_alpha[i] == pytest.approx(2.0 / np.max(np.abs(2 * s - 1)), rel=1e-9)
    # the unstructured two-loop value bounds each loop's own margin from below
    assert 0.0 < dm.alpha <= min(dm.loop_alpha) + 1e-12
    a = dm.alpha
    assert dm.gm_db == pytest.approx(20 * math.log10((1 + a / 2) / (1 - a / 2)))
    assert dm.pm_deg == pytest.approx(math.degrees(2 * math.atan(a / 2)))


def test_margins_on_both_axes_at_max_q(ctrls, nominal):
    mode, lqr, pid = ctrls
    t = nominal.max_q_time
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = {}
        for name, c, fn in (("pid", pid, M.pid3d_return_ratio), ("lqr", lqr, M.lqr3d_return_ratio)):
            L, sysc = fn(c, t, nominal)
            assert L.ninputs == L.noutputs == 2
            axes = [M.margins(M.axis_loop(L, ax), t, "bending", sysc) for ax in (0, 1)]
            got[name] = (axes, M.disk_margins(L, t))
    print(f"\n{mode} max-q: " + "; ".join(
        f"{n}: gm_low {a[0].gm_low_db:.2f} dB, pm {a[0].pm_deg:.1f} deg, disk {d.alpha:.3f}"
        for n, (a, d) in got.items()))  # fmt: skip
    for axes, dm in got.values():
        p, y = axes
        assert p.closed_loop_stable and y.closed_loop_stable
        # both axes alike (the mirror), the planes uncoupled: MIMO = per-loop disk margin
        assert y.gm_low_db == pytest.approx(p.gm_low_db, abs=0.05)
        assert y.pm_deg == pytest.approx(p.pm_deg, abs=0.1)
        assert dm.alpha == pytest.approx(min(dm.loop_alpha), rel=1e-3)
        assert p.gm_low_db > 6.0 and p.pm_deg > 30.0
    # the PID's pitch loop is the planar design's (configs/baselines/pid.yaml: >= 8.4 dB
    # lower at max-q, >= 36 deg in angle mode): its margins carry over to the 3-D vehicle
    (pa, _), pdm = got["pid"]
    assert pa.meets_targets and pdm.alpha > 0.6


def test_lqr3d_flies_dispersed_episodes():
    ctrl, kw, cfg = make_controller("lqr", {"dispersion": "dispersed"}, env_id=ENV_ID_3D, n=4)
    assert isinstance(ctrl, LQR3DController) and cfg["type"] == "lqr"
    assert kw["observation_mode"] == "full_state"
    venv = gym.make_vec(ENV_ID_3D, num_envs=4, vectorization_mode="vector_entry_point", **kw)
    ep = rollout(venv, ctrl, seed=11)
    assert ep.success.all(), ep.reason


@pytest.mark.slow
def test_design_cli_writes_the_3d_margins(tmp_path, capsys):
    from flexrocket_env.cli.design import main

    assert main(["--env", ENV_ID_3D, "--out", str(tmp_path), "--times", "2"]) == 0
    rows = (tmp_path / "margins_3d.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert head[:5] == ["controller", "action_mode", "time", "t_s", "axis"]
    assert "mimo_disk_alpha" in head and len(rows) == 1 + 2 * 2 * 7 * 2
    assert (tmp_path / "bending_migration_3d.png").stat().st_size > 10_000
    assert "| pid | torque | max-q |" in capsys.readouterr().out


@pytest.mark.slow
def test_lqr3d_succeeds_on_95_percent_of_100_dispersed_episodes():
    """The issue's bar, in the native vector env (100 rockets, seeds 0-99)."""
    ctrl, kw, _ = make_controller("lqr", {"dispersion": "dispersed"}, env_id=ENV_ID_3D, n=100)
    venv = gym.make_vec(ENV_ID_3D, num_envs=100, vectorization_mode="vector_entry_point", **kw)
    ep = rollout(venv, ctrl, seed=0)
    print(f"\n3-D LQR, 100 dispersed episodes: success {ep.success.mean():.0%}")
    assert ep.success.mean() >= 0.95
