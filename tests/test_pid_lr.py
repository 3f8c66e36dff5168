"""The load-relief PID (``pid_lr``) against independent statements: its gain schedule at and
between breakpoints, its alpha estimate against the linear model's trim, the relief's sign
(a wind step turns the vehicle into the wind and lowers alpha), its slow alpha estimate (a gust
is left to the attitude loop, the point of the redesign), and its margins."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from agents.controllers.common import Actuator
from agents.controllers.pid_lr import PIDLRConfig, PIDLRController
from flexrocket_env.dynamics.params import ConfigError
from flexrocket_env.envs.task import make_task_v1
from flexrocket_env.linear import linear_model, nominal_trajectory

CFG = PIDLRConfig.load()


def _ctrl(n: int = 1, **task_kw) -> PIDLRController:
    task = make_task_v1(dispersion="off", **task_kw)
    return PIDLRController(CFG, Actuator.from_task(task), task.dt, n)


def test_schedule_at_and_between_breakpoints() -> None:
    """k_lr, c_alpha, c_delta equal the table at each breakpoint and the straight line
    between two (written out by hand here), and are held outside [0, 1]."""
    x = CFG.relief_burn_fraction
    for i, s in enumerate(x):
        k, ca, cd = CFG.relief(s)
        assert (k, ca, cd) == (
            CFG.load_relief_schedule[i],
            CFG.alpha_accel_schedule[i],
            CFG.nozzle_accel_schedule[i],
        )
    # between s = 0.3 (k 0.225) and 0.4 (k 0.45), a quarter of the way: 0.225 + 0.25 * 0.225
    k, ca, cd = CFG.relief(0.325)
    assert k == pytest.approx(0.28125, rel=1e-12)
    assert ca == pytest.approx(-7.85 + 0.25 * (-11.603 + 7.85), rel=1e-12)
    assert cd == pytest.approx(24.51 + 0.25 * (26.33 - 24.51), rel=1e-12)
    assert CFG.relief(0.0)[0] == 0.0 and CFG.relief(1.0)[0] == 0.0 and CFG.relief(0.55)[0] == 0.45
    with pytest.raises(ConfigError, match="load_relief_schedule: needs one value per"):
        PIDLRConfig.load(load_relief_schedule=[0.0, 0.1])
    with pytest.raises(ConfigError, match="alpha_accel_schedule: must be <= -0.5 where"):
        PIDLRConfig.load(alpha_accel_schedule=[0.0] * len(x))


@pytest.mark.parametrize("s", [0.3, 0.5, 0.7])
def test_trim_coefficients_match_the_linear_model(s: float) -> None:
    """c_alpha and c_delta are the quasi-static specific force per rad of alpha and of
    nozzle: the flexible model with its bending modes statically condensed (q_dot = 0,
    q_ddot = 0) gives them within 1 %."""
    nom = nominal_trajectory()
    m = linear_model(s * 70.0, bending=True, input="angle", nominal=nom)
    st, A = m.state_labels, m.A
    C = dict(zip(m.output_labels, m.C))
    rigid = [st.index(n) for n in ("theta1_rad", "u1_mps", "u2_mps", "theta1_rate_radps")]
    rigid += [st.index("theta2_rad"), st.index("theta2_rate_radps")]
    q = [i for i, n in enumerate(st) if n.startswith("q") and not n.endswith("_rate_mps")]
    qd = [i for i, n in enumerate(st) if n.endswith("_rate_mps")]
    G = -np.linalg.solve(A[np.ix_(qd, q)], A[np.ix_(qd, rigid)])  # static q per rigid state

    def trim(out: str) -> np.ndarray:
        return C[out][rigid] + C[out][q] @ G

    acc, alpha = trim("accel_mps2"), trim("alpha_rad")
    _, ca, cd = CFG.relief(s)
    assert acc[2] / alpha[2] == pytest.approx(ca, rel=1e-2)
    assert acc[4] == pytest.approx(cd, rel=1e-2)


def test_relief_sign_and_steady_state() -> None:
    """A held aerodynamic specific force (wind from one side) makes alpha^ = that force over
    c_alpha once the filters settle, and the relief moves the pitch error by k_lr alpha^:
    the attitude command gives way towards the relative wind.  The nozzle's own thrust part
    is removed: an accelerometer reading that is all thrust (c_delta theta2) gives alpha^ = 0."""
    ctrl = _ctrl()
    s = 0.45
    k, ca, cd = CFG.relief(s)
    alpha = 0.03  # rad
    o = {"lateral_accelerometer": np.array([ca * alpha + cd * 0.01]),
         "nozzle_angle": np.array([0.01])}  # fmt: skip
    first = np.ones(1, dtype=bool)
    for _ in range(400):  # 8 s: both filters settled
        off = ctrl.attitude_offset(o, np.array([s]), None, first)
        first[:] = False
    assert ctrl.alpha_hat[0] == pytest.approx(alpha, rel=1e-6)
    assert off[0] == pytest.approx(k * alpha, rel=1e-6)
    o["lateral_accelerometer"] = np.array([cd * 0.01])
    ctrl.reset()
    first[:] = True
    for _ in range(400):
        off = ctrl.attitude_offset(o, np.array([s]), None, first)
        first[:] = False
    assert abs(ctrl.alpha_hat[0]) < 1e-9 and abs(off[0]) < 1e-9
    # no relief where the schedule is 0
    assert ctrl.attitude_offset(o, np.array([0.05]), None, first)[0] == 0.0


#: the former design (issue 13): k_lr 0.6 around max-q, alpha estimate low-passed at 0.4 Hz
FORMER = {"accel_filter_hz": 0.4, "load_relief_schedule": [0, 0, 0.3, 0.6, 0.6, 0.6, 0.4, 0.2, 0]}


def _wind_responses(wind: np.ndarray, t: float = 33.9) -> dict[str, np.ndarray]:
    """(alpha, attitude, theta2) per control step on the frozen rigid linear model at ``t``
    (angle mode), the loop closed by the PID, pid_lr and the former pid_lr (:data:`FORMER`),
    for the horizontal wind history ``wind`` (m/s per step)."""
    import control

    from agents.controllers.pid import PIDConfig, PIDController

    nom = nominal_trajectory()
    task = make_task_v1(dispersion="off", action_mode="angle")
    act = Actuator.from_task(task)
    sysc = linear_model(t, bending=False, input="angle", nominal=nom)
    names = ["attitude_rad", "gyro_radps", "accel_mps2", "theta2_rad", "alpha_rad"]
    rows = [sysc.output_labels.index(n) for n in names]
    G = control.c2d(control.ss(sysc.A, sysc.B, sysc.C[rows], sysc.D[rows]), task.dt)
    out = {}
    for name, ctrl in (
        ("pid", PIDController(PIDConfig.load(), act, task.dt)),
        ("pid_lr", PIDLRController(CFG, act, task.dt)),
        ("former", PIDLRController(PIDLRConfig.load(**FORMER), act, task.dt)),
    ):
        K = ctrl.linear_controller(t / 70.0)
        k_in = list(getattr(ctrl, "LINEAR_INPUTS", ("attitude_rad", "gyro_radps", "accel_mps2")))
        # closed loop: u = K y (K gives d(cmd) from d(sensors)), wind the second input
        Cy = G.C[[names.index(n) for n in k_in]]
        n, m = G.A.shape[0], K.nstates
        Acl = np.block([[G.A + G.B[:, :1] @ K.D @ Cy, G.B[:, :1] @ K.C], [K.B @ Cy, K.A]])
        assert np.all(np.abs(np.linalg.eigvals(Acl)) < 1.0)
        Bw = np.concatenate([G.B[:, 1], np.zeros(m)])
        Cout = G.C[[names.index("alpha_rad"), 0, names.index("theta2_rad")]]
        x, hist = np.zeros(n + m), []
        for w in wind:
            x = Acl @ x + Bw * w
            hist.append(Cout @ x[:n])
        out[name] = np.array(hist)
    return out


def test_wind_step_turns_the_vehicle_into_the_wind() -> None:
    """On the frozen linear model at max-q with the loop closed (rigid, angle mode), 10 s after
    a wind step (the quasi-steady wind the relief is for) alpha is smaller with the relief than
    with the plain PID, by about the quasi-static 1 / (1 + k_lr), with the attitude giving way
    (the drift/load trade)."""
    out = _wind_responses(np.ones(500))  # 10 s of a 1 m/s wind step
    a0, a1 = out["pid"][-1, 0], out["pid_lr"][-1, 0]
    k = CFG.relief(33.9 / 70.0)[0]
    assert abs(a1) < 0.75 * abs(a0)
    assert abs(a1) > abs(a0) / (1.0 + k) * 0.9  # not more than the quasi-static cut
    # the attitude gives way (turns into the relative wind): the drift/load trade
    d_theta = out["pid_lr"][-1, 1] - out["pid"][-1, 1]
    assert abs(d_theta) > 0.2 * abs(a0)


def test_relief_leaves_the_gust_to_the_attitude_loop() -> None:
    """The redesign's point (configs/baselines/pid_lr.yaml): the v1 peak bending load is
    mostly the nozzle's side force, and a relief that follows a 2-4 s gust must swing the
    nozzle to turn the vehicle.  The alpha estimate's low-pass is at most -15 dB over the gust
    band (0.25-0.5 Hz) and passes the quasi-steady wind (0.02 Hz, within 0.5 dB), where the
    former 0.4 Hz one passed the gust band within 6 dB; on the linear loop at max-q a 3 s
    1-cosine gust moves the nozzle at most 1.5 % further with pid_lr than with the PID, and
    more than 3 % further with the former design."""
    ctrl = _ctrl()
    former = PIDLRController(PIDLRConfig.load(**FORMER), ctrl.actuator, ctrl.dt)

    def gain_db(c: PIDLRController, hz: float) -> float:
        return 20 * np.log10(abs(complex(c.accel_tf(np.exp(2j * np.pi * hz * c.dt)))))

    gust_band = (0.25, 1 / 3, 0.5)
    assert max(gain_db(ctrl, f) for f in gust_band) <= -15.0
    assert gain_db(ctrl, 0.02) >= -0.5
    assert min(gain_db(former, f) for f in gust_band) >= -6.0
    k = np.arange(600) * ctrl.dt  # 12 s
    gust = np.where(k < 3.0, 0.5 * (1.0 - np.cos(2.0 * np.pi * k / 3.0)), 0.0)
    out = _wind_responses(gust)
    nozzle = {name: np.abs(h[:, 2]).max() for name, h in out.items()}
    assert nozzle["pid_lr"] < 1.015 * nozzle["pid"]
    assert nozzle["former"] > 1.03 * nozzle["pid"]


@pytest.mark.parametrize("mode", ["torque", pytest.param("angle", marks=pytest.mark.slow)])
def test_margins_above_floors(mode: str) -> None:
    """Frozen-time loops with the bending modes (agents.margins) where the relief is on and
    at burnout (the upper gain margin's minimum with the 2.5 Hz torque-mode filter): lower
    and upper gain margins >= 6 dB, phase margin >= 30 deg, mode 1 <= -6 dB; in torque mode
    the design's figures: lower >= 6.5 dB at max-q, upper >= 6.5 dB, mode 1 <= -11 dB."""
    from agents.margins import margins, pid_return_ratio

    ctrl = _ctrl(action_mode=mode)
    nom = nominal_trajectory()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for t in (28.0, 33.9, 69.9):
            L, sysc = pid_return_ratio(ctrl, t, True, nom)
            m = margins(L, t, "pid_lr", sysc)
            assert m.meets_targets, m
            if mode == "torque":
                assert m.gm_low_db >= 6.5 and m.gm_high_db >= 6.5, m
                assert m.bending_peak_db <= -11.0, m
