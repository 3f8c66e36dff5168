"""Frozen-time linear models of FlexRocket3D-v0 (flexrocket_env.linear3d): names, free-flight
poles against the modal eigenvalues, the in-plane block against the planar model, and step
responses against the nonlinear env."""

from __future__ import annotations

import numpy as np
import pytest

control = pytest.importorskip("control")

from pitch_plane import to3d  # noqa: E402
from scipy.linalg import eigh  # noqa: E402

from flexrocket_env import ENV_ID, ENV_ID_3D  # noqa: E402
from flexrocket_env import linear as lin  # noqa: E402
from flexrocket_env import linear3d as L3  # noqa: E402
from flexrocket_env.config import load_vehicle, load_vehicle3d  # noqa: E402
from flexrocket_env.dynamics import layout as ix  # noqa: E402
from flexrocket_env.dynamics import layout3d as lx  # noqa: E402
from flexrocket_env.dynamics.basis import default_shapes  # noqa: E402
from flexrocket_env.dynamics.frequencies3d import frequencies3d  # noqa: E402
from flexrocket_env.dynamics.kinematics3d import (  # noqa: E402
    euler_from_dcm,
    quat_to_dcm,
)
from flexrocket_env.dynamics.modal3d import modal_source  # noqa: E402
from flexrocket_env.dynamics.params import ConfigError, model_options  # noqa: E402
from flexrocket_env.envs import _kernels as K  # noqa: E402
from flexrocket_env.envs.ascent import SPATIAL_ASCENT  # noqa: E402
from flexrocket_env.envs.core import AscentCore  # noqa: E402
from flexrocket_env.records import EPISODE  # noqa: E402


@pytest.fixture(scope="module")
def nominal():
    return L3.nominal_trajectory()


def test_named_states_inputs_outputs(nominal):
    sys = L3.linear_model(30.0, nominal=nominal)
    mu = nominal.mu
    assert isinstance(sys, control.StateSpace)
    assert sys.state_labels == L3.model_state_names(mu)
    assert sys.state_labels[:9] == [
        "roll_rad",
        "yaw_rad",
        "theta1_rad",
        "u1_mps",
        "u2_mps",
        "u3_mps",
        "omega1_radps",
        "omega2_radps",
        "omega3_radps",
    ]
    assert {"q1_m", "q1_yaw_m", "q2_yaw_rate_mps", "yaw_gimbal_rad"} <= set(sys.state_labels)
    assert sys.nstates == 13 + 2 * mu == 21
    assert sys.input_labels == ["theta2_cmd_rad", "yaw_gimbal_cmd_rad", "wind_x_mps", "wind_z_mps"]
    assert sys.output_labels == list(L3.OUTPUT_NAMES_3D)
    assert L3.linear_model(30.0, input="torque", nominal=nominal).input_labels[:2] == [
        "tau_Nm",
        "yaw_tau_Nm",
    ]
    with pytest.raises(ConfigError, match="input"):
        L3.linear_model(30.0, input="force", nominal=nominal)
    with pytest.raises(ConfigError, match="t:"):
        L3.linear_model(80.0, nominal=nominal)
    with pytest.raises(ConfigError, match="env_id"):
        L3.linear_model_for("flexrocket/Nope-v0", 30.0)
    assert L3.linear_model_for(ENV_ID_3D, 30.0, nominal=nominal).nstates == 21
    assert L3.linear_model_for(ENV_ID, 30.0, bending=False).nstates == 6


def test_nominal_flies_the_program_in_the_pitch_plane(nominal):
    ref = np.array([K.pitch_reference(t, nominal.C) for t in nominal.t])
    assert np.max(np.abs(ref - nominal.pitch())) < np.radians(0.5)
    assert nominal.t[-1] == pytest.approx(70.0)
    out = [lx.POS + 2, lx.VEL + 2, lx.OMG, lx.OMG + 1, lx.GYAW, lx.GYAWD]
    assert np.all(nominal.y[:, out] == 0.0)  # nothing leaves the plane
    assert 25.0 < nominal.max_q_time < 45.0


def _free_flight_model(v3, t):
    """The frozen model with thrust, gravity, aero and damping off (free flight)."""
    opts = model_options("physical", thrust=False, aero="off", gravity="off", modal_damping=False)
    p = lx.pack3d(v3, opts)
    md = modal_source(v3, opts).flat(t).copy()
    mu = v3.n_modes_total
    z = np.zeros((3, mu))
    return L3.FrozenModel(t, p, md, z, z, z, np.zeros(mu), 0.0), p, md


def _modal_eigen_hz(p, md, mu):
    """Independent: coupled free-free frequencies from the modal mass blocks (Eqs. 20-30),
    nozzle locked: K w = w^2 (E - A Mrr^-1 A^t) w, Mrr the rigid 6x6 mass matrix of the
    body (m1, S0, I0) plus the nozzle (mass m2 at x = -r2, inertia J2x axial, J2 lateral)."""
    o = lx.modal_offsets(mu)

    def sk(s):
        return np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])

    m1, s0 = md[o.m1], md[o.s0 : o.s0 + 3]
    i0 = md[o.i0 : o.i0 + 9].reshape(3, 3)
    m2, r2, j2, j2x = p[ix.M2], p[ix.R2], p[ix.J2], p[lx.J2X]
    s2 = np.array([-m2 * r2, 0.0, 0.0])
    M = np.block(
        [[(m1 + m2) * np.eye(3), -sk(s0 + s2)], [sk(s0 + s2), i0 + np.diag([j2x, j2, j2])]]
    )
    B = md[o.b : o.b + 3 * mu].reshape(3, mu)
    G = md[o.g : o.g + 3 * mu].reshape(3, mu)
    A = np.vstack([B, G]).T  # (mu, 6)
    E = md[o.e : o.e + mu * mu].reshape(mu, mu)
    Kk = md[o.k : o.k + mu * mu].reshape(mu, mu)
    lam = eigh(Kk, E - A @ np.linalg.solve(M, A.T), eigvals_only=True)
    return np.sqrt(lam) / (2 * np.pi)


@pytest.mark.parametrize("t", [0.0, 35.0, 69.0])
def test_elastic_poles_equal_free_flight_frequencies(t):
    v3 = load_vehicle3d("paper_high_flex_3d")
    mu = v3.n_modes_total
    fm, p, md = _free_flight_model(v3, t)
    sys = L3.linearize3d(fm, lx.initial_state(mu), input="gimbal_accel")  # nozzle locked
    poles = L3.elastic_poles(sys)
    got = np.array([f for f, _ in poles])
    closed = _modal_eigen_hz(p, md, mu)
    kernel = frequencies3d(v3, model_options("physical", modal_damping=False), t)
    print(
        f"\nt = {t:g} s: linear3d poles {np.round(got, 4)} Hz, modal eigenvalues "
        f"{np.round(closed, 4)} Hz"
    )
    assert len(got) == mu
    np.testing.assert_allclose(got, np.sort(closed), rtol=1e-6)
    np.testing.assert_allclose(got, kernel["free_flight_hz"], rtol=1e-6)
    assert all(abs(z) < 1e-6 for _, z in poles)


@pytest.mark.parametrize("input_", ["angle", "torque"])
def test_in_plane_block_equals_the_planar_model(input_):
    """paper_high_flex_3d on the closed-form cantilever modes against paper_high_flex (its
    planar equivalent) at the same in-flight operating point: the pitch-plane block of A, B,
    C equals the planar model's, and the planes do not couple (reflection symmetry)."""
    v3c = load_vehicle3d("paper_high_flex_3d", {"modes.source": "cantilever"})
    opts = model_options("physical")
    p2, p3 = ix.pack(load_vehicle("paper_high_flex"), opts), lx.pack3d(v3c, opts)
    # paper_high_flex is the 3-D vehicle's planar equivalent (same packed parameters)
    assert np.array_equal(p2, ix.pack(v3c.planar_equivalent(), opts))
    src = modal_source(v3c, opts)
    t, n, xs = 30.0, 2, 0.4 * v3c.beam.length_m
    y2 = ix.initial_state(n)
    y2[[ix.X, ix.Y, ix.TH1, ix.U1, ix.U2, ix.W, ix.TH2, ix.TH2D]] = [
        2e3, 9e3, 1.1, 420.0, -3.0, -0.01, 0.004, 0.01,
    ]  # fmt: skip
    y2[ix.NQ0 :] = [0.01, -0.002, 0.05, 0.01]
    # planar sensor station data: the cantilever shapes at x_s
    d = np.zeros(EPISODE.size(n))
    ep = EPISODE.view(d, n)
    shapes = default_shapes(n, v3c.beam.length_m)
    ep.sensor_station_m = xs
    ep.station_slope, ep.station_phi = shapes.phi(xs, deriv=1), shapes.phi(xs)
    u0 = 0.3 if input_ != "torque" else 0.0
    # eps 1e-4: at the default 1e-6 the rate steps (1e-8) leave ~1e-4 relative round-off
    # on the smallest entries of either model; here truncation is O(eps^2)
    eps = 1e-4
    s2 = lin.linearize(p2, d, t, y2, input=input_, u0=u0, wind=4.0, eps=eps)
    fm = L3.FrozenModel(
        t, p3, src.flat(t).copy(), src.station(t, xs), src.station(t, xs, 1),
        np.zeros((3, 2 * n)), np.zeros(2 * n), xs,
    )  # fmt: skip
    s3 = L3.linearize3d(fm, to3d(y2, n), input=input_, u0=(u0, 0.0), wind=(4.0, 0.0), eps=eps)
    names2 = list(s2.state_labels)
    names3 = [next(k for k, v in L3.PLANAR_NAMES.items() if v == m) if m in
              L3.PLANAR_NAMES.values() else m for m in names2]  # fmt: skip
    i3 = [s3.state_labels.index(m) for m in names3]
    outs = ["attitude_rad", "gyro_radps", "accel_mps2", "theta2_rad", "alpha_rad"]
    o2 = [s2.output_labels.index(m) for m in outs]
    o3 = [s3.output_labels.index(m) for m in outs]
    ins3 = [0, 2]  # pitch input, wind_x
    blocks = {
        "A": (s3.A[np.ix_(i3, i3)], s2.A),
        "B": (s3.B[np.ix_(i3, ins3)], s2.B),
        "C": (s3.C[np.ix_(o3, i3)], s2.C[o2]),
        "D": (s3.D[np.ix_(o3, ins3)], s2.D[o2]),
    }
    worst = {}
    for k, (a, b) in blocks.items():
        scale = np.maximum(np.abs(b), 1e-6 * np.abs(b).max())
        worst[k] = float(np.max(np.abs(a - b) / scale))
    out = [i for i in range(s3.nstates) if i not in i3]
    cross = max(
        np.abs(s3.A[np.ix_(i3, out)]).max() / np.abs(s3.A).max(),
        np.abs(s3.A[np.ix_(out, i3)]).max() / np.abs(s3.A).max(),
    )
    print(f"\nin-plane block vs planar ({input_}): max rel {worst}, plane coupling {cross:.1e}")
    assert max(worst.values()) < 1e-5
    assert cross < 1e-9


def _quat_rel(qa, qb):
    """Rotation vector of qa^-1 qb (small)."""
    conj = qa * np.array([1, -1, -1, -1])
    r = L3._quat_mul(conj, qb)
    return 2.0 * r[1:] * np.sign(r[0])


@pytest.mark.parametrize("t0", [10.0, 34.0])
def test_step_response_matches_the_nonlinear_env(nominal, t0):
    """A 0.1 deg step on each gimbal command for 0.4 s from the nominal state of t0: the
    env (its own step kernel, servo held per step) against the discrete linear model
    (zoh, the env's sampled servo closed in discrete time)."""
    task = nominal.task
    core = AscentCore(1, task, SPATIAL_ASCENT)
    core.reset_rows([0], [np.random.default_rng(0)])
    dt = task.dt
    k0 = int(round(t0 / dt))
    n_steps = 20
    lim = float(np.radians(task.theta2_limit_deg))

    def nominal_cmd(y, t):
        pitch = euler_from_dcm(quat_to_dcm(y[lx.QUAT : lx.QUAT + 4]))[0]
        e = K.pitch_reference(t, nominal.C) - pitch
        return min(max(-lin.NOMINAL_KP * e + lin.NOMINAL_KD * y[lx.OMG + 2], -lim), lim)

    def fly(step):
        core.Y[0], core.T[0] = nominal.y[k0], nominal.t[k0]
        out = []
        for k in range(n_steps):
            cmd = np.array([nominal_cmd(nominal.y[k0 + k], nominal.t[k0 + k]), 0.0]) + step
            core.step((cmd / lim).reshape(1, 2))
            out.append(core.Y[0].copy())
        return np.array(out)

    base = fly(np.zeros(2))
    sys = L3.linear_model(nominal.t[k0], input="gimbal_accel", nominal=nominal)
    Gd = control.c2d(control.ss(sys.A, sys.B[:, :2], np.eye(sys.nstates), 0), dt, method="zoh")
    wn = task.servo_bandwidth_radps
    Ks = np.zeros((2, sys.nstates))
    for a, (ang, rate) in enumerate(
        (("theta2_rad", "theta2_rate_radps"), ("yaw_gimbal_rad", "yaw_gimbal_rate_radps"))
    ):
        Ks[a, sys.state_labels.index(ang)] = -(wn**2)
        Ks[a, sys.state_labels.index(rate)] = -2 * wn
    Ad, Bd = Gd.A + Gd.B @ Ks, Gd.B * wn**2
    names = ["theta1_rad", "omega3_radps", "u2_mps", "q1_m", "theta2_rad"]
    names_y = ["yaw_rad", "omega2_radps", "u3_mps", "q1_yaw_m", "yaw_gimbal_rad"]
    errs = {}
    for axis, check in ((0, names), (1, names_y)):
        step = np.zeros(2)
        step[axis] = np.radians(0.1)
        yb = fly(step)
        # nonlinear deviation in the linear model's coordinates
        dev = np.empty((n_steps, sys.nstates))
        for k in range(n_steps):
            dev[k, :3] = _quat_rel(base[k, lx.QUAT : lx.QUAT + 4], yb[k, lx.QUAT : lx.QUAT + 4])
            dev[k, 3:] = (yb[k] - base[k])[lx.VEL :]
        x = np.zeros(sys.nstates)
        linear = []
        for _ in range(n_steps):
            x = Ad @ x + Bd @ step
            linear.append(x)
        linear = np.array(linear)
        for nm in check:
            j = sys.state_labels.index(nm)
            errs[nm] = float(np.abs(linear[:, j] - dev[:, j]).max() / np.abs(dev[:, j]).max())
    print(
        f"\nstep response t0 = {t0:g} s, linear vs env (max rel over 0.4 s): "
        + ", ".join(f"{k} {v:.2%}" for k, v in errs.items())
    )
    assert max(errs.values()) < 0.03


def test_docstring_examples_run():
    import doctest

    res = doctest.testmod(L3, verbose=False)
    assert res.attempted > 0 and res.failed == 0
