"""Frozen-time linear models (flexrocket_env.linear): names, finite differences, frequencies."""

from __future__ import annotations

import numpy as np
import pytest

control = pytest.importorskip("control")

from flexrocket_env import linear as lin  # noqa: E402
from flexrocket_env.config import load_vehicle  # noqa: E402
from flexrocket_env.dynamics import layout as ix  # noqa: E402
from flexrocket_env.dynamics.frequencies import free_flight_hz  # noqa: E402
from flexrocket_env.dynamics.kernel import rhs  # noqa: E402
from flexrocket_env.dynamics.params import ConfigError, model_options  # noqa: E402
from flexrocket_env.records import EPISODE  # noqa: E402


@pytest.fixture(scope="module")
def nominal():
    return lin.nominal_trajectory()


def test_named_states_inputs_outputs(nominal):
    sys = lin.linear_model(30.0, nominal=nominal)
    mu = nominal.mu
    assert isinstance(sys, control.StateSpace)
    assert sys.state_labels[:6] == [
        "theta1_rad",
        "u1_mps",
        "u2_mps",
        "theta1_rate_radps",
        "theta2_rad",
        "theta2_rate_radps",
    ]
    assert sys.nstates == 6 + 2 * mu and sys.state_labels[6] == "q1_m"
    assert sys.input_labels == ["theta2_cmd_rad", "wind_mps"]
    assert sys.output_labels == list(lin.OUTPUT_NAMES)
    assert lin.linear_model(30.0, input="torque", nominal=nominal).input_labels[0] == "tau_Nm"
    assert lin.linear_model(30.0, bending=False, nominal=nominal).nstates == 6
    with pytest.raises(ConfigError, match="input"):
        lin.linear_model(30.0, input="force", nominal=nominal)
    with pytest.raises(ConfigError, match="t:"):
        lin.linear_model(80.0, nominal=nominal)


def test_nominal_tracks_the_program(nominal):
    from flexrocket_env.envs import _kernels as K
    from flexrocket_env.envs.task import task_constants

    C = task_constants(nominal.task, nominal.p)
    ref = np.array([K.pitch_reference(t, C) for t in nominal.t])
    assert np.max(np.abs(ref - nominal.y[:, ix.TH1])) < np.radians(0.5)
    assert nominal.t[-1] == pytest.approx(70.0)
    assert 25.0 < nominal.max_q_time < 45.0


def _rk4_frozen(p, t, y, mode, u, wind, T, h=1e-3):
    """Integrate the kernel with time frozen at t (the linearisation's assumption)."""
    y = y.copy()
    d = np.empty_like(y)

    def f(x):
        rhs(t, x, p, mode, u, wind, d)
        return d.copy()

    for _ in range(int(round(T / h))):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


@pytest.mark.parametrize("t", [10.0, 34.0])
def test_linear_response_matches_nonlinear_perturbation(nominal, t):
    from scipy.linalg import expm

    sys = lin.linear_model(t, input="theta2_ddot", nominal=nominal)
    y0 = nominal.state_at(t)
    u0 = nominal.theta2_ddot_at(t)
    keep = lin.model_states(nominal.mu)
    dy = np.zeros_like(y0)
    dy[ix.U2], dy[ix.W], dy[ix.NQ0] = 0.3, 2e-3, 1e-3
    du = 0.05  # rad/s^2 of nozzle acceleration
    T = 0.3
    ya = _rk4_frozen(nominal.p, t, y0 + dy, ix.MODE_ACCEL, u0 + du, 0.0, T)
    yb = _rk4_frozen(nominal.p, t, y0, ix.MODE_ACCEL, u0, 0.0, T)
    nonlinear = (ya - yb)[keep]
    n = sys.nstates
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = sys.A, sys.B[:, 0]
    E = expm(M * T)
    linear = E[:n, :n] @ dy[keep] + E[:n, n] * du
    scale = np.maximum(np.abs(linear), 1e-3 * np.abs(linear).max())
    rel = np.abs(nonlinear - linear) / scale
    # u1 (axial speed) is the one entry dominated by what the frozen model leaves out: the
    # height change (density) and quadratic drag; it is checked against the lateral speed
    i_u1 = sys.state_labels.index("u1_mps")
    assert np.delete(rel, i_u1).max() < 0.02
    assert abs(nonlinear[i_u1] - linear[i_u1]) < 2e-3 * abs(linear[2])


def test_output_matrix_matches_sensor_differences(nominal):
    t = 34.0
    sys = lin.linear_model(t, input="theta2_ddot", nominal=nominal)
    y0 = nominal.state_at(t)
    i = sys.output_labels.index("gyro_radps")
    j = sys.state_labels.index("q1_rate_mps")
    # gyro = theta1_dot + phi'(x_s) . qdot: the q1 rate column is the mode slope at x_s

    assert sys.C[i, j] == pytest.approx(nominal.d[EPISODE.at.station_slope], rel=1e-6)
    assert sys.C[i, sys.state_labels.index("theta1_rate_radps")] == pytest.approx(1.0, rel=1e-6)
    assert np.isfinite(y0).all()


@pytest.mark.parametrize("t", [0.0, 35.0, 69.0])
def test_elastic_poles_reproduce_free_flight_frequencies(high_flex, t):
    # free flight: nozzle locked, no thrust, aero, gravity or damping (frequencies.py)
    opts = model_options("physical", thrust=False, aero="off", gravity="off", modal_damping=False)
    p = ix.pack(high_flex, opts)

    d = np.zeros(EPISODE.size(high_flex.body.n_modes))
    y = ix.initial_state(high_flex.body.n_modes)
    sys = lin.linearize(p, d, t, y, input="theta2_ddot")  # theta2_ddot = 0: nozzle locked
    got = [f for f, _ in lin.elastic_poles(sys)]
    np.testing.assert_allclose(got, free_flight_hz(p, t), rtol=1e-5)
    assert all(abs(z) < 1e-6 for _, z in lin.elastic_poles(sys))


def test_rigid_model_shows_the_aerodynamic_instability(nominal):
    lift = np.linalg.eigvals(lin.linear_model(0.5, bending=False, nominal=nominal).A)
    maxq = np.linalg.eigvals(lin.linear_model(nominal.max_q_time, bending=False, nominal=nominal).A)
    assert lift.real.max() < 0.2
    assert 1.0 < maxq.real.max() < 2.0  # ~1.45 1/s at max-q


def test_sensor_station_moves_the_gyro_zeros(nominal):
    from flexrocket_env.experiments.design import transmission_zeros

    zs = []
    for xs in (0.2, 0.5):
        g = lin.select(
            lin.linear_model(34.0, sensor_station=xs, nominal=nominal),
            ["gyro_radps"],
            ["theta2_cmd_rad"],
        )
        z = transmission_zeros(g.A, g.B[:, 0], g.C[0], float(g.D[0, 0]))
        zs.append(sorted(abs(v) for v in z if 5 < abs(v) < 50)[0])
    pole = lin.elastic_poles(lin.linear_model(34.0, nominal=nominal))[0][0] * 2 * np.pi
    # the zero of the first mode sits below its pole at 0.2 L and above it at 0.5 L
    assert zs[0] < pole < zs[1]


def test_rigid_vehicle_without_modes():
    nom = lin.nominal_trajectory(vehicle="paper_rigid")
    sys = lin.linear_model(20.0, nominal=nom)
    assert sys.nstates == 6
    assert load_vehicle("paper_rigid").body.n_modes == 0


def test_docstring_examples_run():
    import doctest

    res = doctest.testmod(lin, verbose=False)
    assert res.attempted > 0 and res.failed == 0
