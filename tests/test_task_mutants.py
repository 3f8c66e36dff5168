"""Episode draws and task constants against the task docstrings, number by number (issue 19).

Written against the survivors of ``python tests/mutation.py --job task``: each test states what
``envs/task.py`` / ``task3d.py`` document (the number of uniforms a level draws, the order in
which they are used, the constants the kernel receives) and checks the module's output
against that statement with given uniforms, so a wrong offset, range or constant is a wrong
number here, not a statistical drift.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexrocket_env.envs import task as T


def test_uniform_counts_per_level():
    """task.py: nothing at off; 7 wind/gust uniforms at nominal; at dispersed (and severe) one
    EI factor, mu damping additions, 4 propulsion/aero factors and the sensor station more."""
    for mu in (0, 2, 5):
        assert T.n_uniforms(T.make_task(dispersion="off"), mu) == 0
        assert T.n_uniforms(T.make_task(dispersion="nominal"), mu) == 7
        assert T.n_uniforms(T.make_task(dispersion="dispersed"), mu) == 7 + 1 + mu + 4 + 1
        assert T.n_uniforms(T.make_task_v1(dispersion="severe"), mu) == 7 + 1 + mu + 4 + 1


def test_3d_uniform_counts_per_level():
    """task3d.py: 7 wind/gust uniforms (two azimuths instead of two signs); at dispersed one
    EI factor, mu damping additions and 4 propulsion/aero factors (no sensor station)."""
    from flexrocket_env.envs import task3d as T3

    for mu in (0, 4):
        assert T3.n_uniforms3d(T3.make_task3d(dispersion="off"), mu) == 0
        assert T3.n_uniforms3d(T3.make_task3d(dispersion="nominal"), mu) == 7
        assert T3.n_uniforms3d(T3.make_task3d(dispersion="dispersed"), mu) == 7 + 1 + mu + 4


def _rng_draws(seed: int, nu: int) -> tuple[int, np.ndarray]:
    """What sample_episodes' docstring says one episode takes from the env's generator
    (gymnasium's ``np_random(seed)``): one integer (the noise seed) in [0, 2^63 - 1), then
    ``nu`` uniforms in one call."""
    from gymnasium.utils import seeding

    rng, _ = seeding.np_random(seed)
    s = int(rng.integers(0, 2**63 - 1, dtype=np.int64))
    return s, rng.random(nu)


def _planar(level: str, seed: int, **kw):
    import gymnasium as gym

    import flexrocket_env  # noqa: F401

    env = gym.make("flexrocket/FlexRocket-v0", dispersion=level, **kw)
    env.reset(seed=seed)
    return env.unwrapped.core


@pytest.mark.parametrize("seed", [0, 7, 123])
def test_planar_draws_are_the_documented_map_of_the_generator(seed):
    """Number by number: the noise seed, then the uniforms u0..u(12+mu) mapped as task.py
    documents, in its order: wind sign (u0 < 0.5: +), peak 1.5 x 20 x (0.5 + 0.5 u1), height
    8 + 6 u2 km, gust sign u3, amplitude 1.5 x 10 x (0.5 + 0.5 u4), start 30 + 6 u5 s,
    duration 2 + 2 u6 s; EI 0.85 + 0.3 u7, damping 0.02 u8, 0.02 u9 (mu = 2), mass flow and
    Isp 0.98 + 0.04 u10, u11, normal force 0.85 + 0.3 u12, axial 0.9 + 0.2 u13, sensor
    station 0.5 - 0.03 + 0.06 u14 (L)."""
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.records import EPISODE

    core = _planar("dispersed", seed)
    mu = int(core.mu)
    s, u = _rng_draws(seed, 7 + 1 + mu + 4 + 1)
    assert int(core.seeds[0]) == s
    d = {n: core.D[0][EPISODE.index(n)] for n in EPISODE.names[:10]}
    sign_w = 1.0 if u[0] < 0.5 else -1.0
    sign_g = 1.0 if u[3] < 0.5 else -1.0
    assert d["wind_peak_mps"] == sign_w * 1.5 * 20.0 * (0.5 + 0.5 * u[1])
    assert d["wind_peak_height_m"] == 8e3 + 6e3 * u[2]
    assert d["wind_width_m"] == 4e3
    assert d["gust_amplitude_mps"] == sign_g * 1.5 * 10.0 * (0.5 + 0.5 * u[4])
    assert d["gust_start_s"] == pytest.approx(33.0 - 3.0 + 6.0 * u[5], rel=1e-15)
    assert d["gust_duration_s"] == 2.0 + 2.0 * u[6]
    assert (d["gyro_noise_radps"], d["attitude_noise_rad"], d["accel_noise_mps2"]) == (
        2e-3,
        2e-3,
        0.1,
    )
    p, p0 = core.P[0], core.p0
    o = ix.offsets(mu)
    np.testing.assert_allclose(p[o["K"]], p0[o["K"]] * (0.85 + 0.3 * u[7]), rtol=1e-15)
    np.testing.assert_allclose(
        p[o["ZETA"]], p0[o["ZETA"]] + 0.01 + 0.02 * u[8 : 8 + mu], rtol=1e-14
    )
    v = u[8 + mu :]
    assert p[ix.MFLOW] == pytest.approx(p0[ix.MFLOW] * (0.98 + 0.04 * v[0]), rel=1e-15)
    thrust = p0[ix.THRUST] * (0.98 + 0.04 * v[0]) * (0.98 + 0.04 * v[1])
    assert p[ix.THRUST] == pytest.approx(thrust, rel=1e-15)
    for k in (ix.CYA, ix.CMA):
        assert p[k] == pytest.approx(p0[k] * (0.85 + 0.3 * v[2]), rel=1e-15)
    for k in (ix.CX0, ix.CXA):
        assert p[k] == pytest.approx(p0[k] * (0.9 + 0.2 * v[3]), rel=1e-15)
    L = p0[ix.L]
    assert d["sensor_station_m"] == pytest.approx((0.5 - 0.03 + 0.06 * v[4]) * L, rel=1e-15)


@pytest.mark.parametrize("seed", [1, 42])
def test_nominal_draws_are_the_documented_map_of_the_generator(seed):
    """At nominal: the 7 wind/gust uniforms with gain 1, the nominal noise, nothing else."""
    from flexrocket_env.records import EPISODE

    core = _planar("nominal", seed, wind_speed_mps=12.0, gust_speed_mps=7.0, gust_time_s=40.0)
    s, u = _rng_draws(seed, 7)
    assert int(core.seeds[0]) == s
    d = {n: core.D[0][EPISODE.index(n)] for n in EPISODE.names[:10]}
    sign_w = 1.0 if u[0] < 0.5 else -1.0
    sign_g = 1.0 if u[3] < 0.5 else -1.0
    assert d["wind_peak_mps"] == sign_w * 12.0 * (0.5 + 0.5 * u[1])
    assert d["gust_amplitude_mps"] == sign_g * 7.0 * (0.5 + 0.5 * u[4])
    assert d["gust_start_s"] == pytest.approx(37.0 + 6.0 * u[5], rel=1e-15)
    assert (d["gyro_noise_radps"], d["attitude_noise_rad"], d["accel_noise_mps2"]) == (
        1e-3,
        1e-3,
        0.05,
    )


def test_off_draws_nothing_but_the_noise_seed():
    from flexrocket_env.records import EPISODE

    core = _planar("off", 5)
    s, _ = _rng_draws(5, 0)
    assert int(core.seeds[0]) == s
    d = {n: core.D[0][EPISODE.index(n)] for n in EPISODE.names[:10]}
    assert all(d[k] == 0.0 for k in d if k != "sensor_station_m")


def test_dispersed_sensor_station_is_clipped_to_the_body():
    """station + U(-0.03, 0.03) L, clipped to [0, L]: from 0.99 L about half the draws land
    above L and are clipped to L exactly; from 0.01 L about half to 0 exactly."""
    import gymnasium as gym

    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.records import EPISODE

    for station, edge in ((0.99, 1.0), (0.01, 0.0)):
        env = gym.make("flexrocket/FlexRocket-v0", dispersion="dispersed", sensor_station=station)
        core = env.unwrapped.core
        L = core.p0[ix.L]
        xs = []
        for k in range(40):
            env.reset(seed=k)
            xs.append(core.D[0][EPISODE.index("sensor_station_m")] / L)
        xs = np.array(xs)
        assert ((xs >= 0.0) & (xs <= 1.0)).all()
        assert 5 <= (xs == edge).sum() <= 35  # clipped, not dropped or wrapped
        inside = xs[xs != edge]
        assert (np.abs(inside - station) <= 0.03 + 1e-12).all()


def test_3d_dispersed_sensor_station_is_clipped_to_the_body():
    """FlexRocket3D-v1, as the planar env: from 0.01 L about half the draws of station
    + U(-0.03, 0.03) L land below 0 and are clipped to 0 exactly."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.records import EPISODE_3D_V1

    env = gym.make("flexrocket/FlexRocket3D-v1", dispersion="dispersed", sensor_station=0.01)
    core = env.unwrapped.core
    L = core.p0[ix.L]
    xs = []
    for k in range(16):
        env.reset(seed=k)
        xs.append(float(np.ravel(EPISODE_3D_V1.view(core.D, int(core.mu)).sensor_station_m)[0]))
    xs = np.array(xs) / L
    assert (xs >= 0.0).all() and 2 <= (xs == 0.0).sum() <= 14
    assert (np.abs(xs[xs != 0.0] - 0.01) <= 0.03 + 1e-12).all()


def test_v1_task_constants_are_in_the_packed_vector():
    """task_constants of a v1 task carries v1_constants: station loads on, the bending load
    limit, the accelerometer axis flag (1 for deformed); a v0 task holds zeros there."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.records import TASK

    for axis, flag in (("deformed", 1.0), ("undeformed", 0.0)):
        env = gym.make("flexrocket/FlexRocket-v1", accelerometer_axis=axis, bending_load_limit=2.5)
        c = TASK.unpack(env.unwrapped.core.C)
        assert (c["station_loads"], c["bending_load_limit"], c["accel_deformed_axis"]) == (
            1.0,
            2.5,
            flag,
        )
    c = TASK.unpack(gym.make("flexrocket/FlexRocket-v0").unwrapped.core.C)
    assert (c["station_loads"], c["accel_deformed_axis"]) == (0.0, 0.0)


def _station_rows(core, mu):
    from flexrocket_env.records import EPISODE

    v = EPISODE.view(core.D, mu)
    return (
        np.array(v.station_slope[0]),
        np.array(v.station_phi[0]),
        np.array(v.root_moment_per_q[0]),
    )


@pytest.mark.parametrize("level", ["nominal", "dispersed"])
def test_station_shapes_follow_the_drawn_and_the_given_station(level):
    """The episode's mode slopes and shapes are the cantilever modes' at its sensor station,
    at every level, also when a reset option moves the station (nominal: the cached station
    is not used then)."""
    import gymnasium as gym

    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.dynamics.modes import cantilever_modes
    from flexrocket_env.records import EPISODE

    env = gym.make("flexrocket/FlexRocket-v0", dispersion=level)
    core = env.unwrapped.core
    mu, L = int(core.mu), core.p0[ix.L]
    modes = cantilever_modes(mu, L)
    for opts in (None, {"dispersion": {"sensor_station": 0.3}}, None):
        env.reset(seed=3, options=opts)
        xs = core.D[0][EPISODE.index("sensor_station_m")]
        if opts is not None:
            assert xs == pytest.approx(0.3 * L, rel=1e-15)
        slope, phi, _ = _station_rows(core, mu)
        np.testing.assert_allclose(slope, modes.phi(np.array([xs]), deriv=1)[0], rtol=1e-9)
        np.testing.assert_allclose(phi, modes.phi(np.array([xs]))[0], rtol=1e-9)


def test_root_moment_per_q_scales_with_the_drawn_stiffness():
    """root moment per unit q = k_i EI(0) phi_i''(0) / k_i^basis: the nominal value times the
    drawn EI factor (the same factor as every modal stiffness)."""
    from flexrocket_env.dynamics import layout as ix

    nominal = _planar("off", 0)
    mu = int(nominal.mu)
    _, _, r0 = _station_rows(nominal, mu)

    o = ix.offsets(mu)
    for seed in (0, 1, 2):
        core = _planar("dispersed", seed)
        _, _, r = _station_rows(core, mu)
        f = core.P[0][o["K"]] / core.p0[o["K"]]
        np.testing.assert_allclose(r, r0 * f, rtol=1e-14)
        assert abs(f[0] - 1.0) > 1e-4  # a drawn factor, not 1
    # and the nominal value is EI phi''(0) of the cantilever modes (Eq. 56-58 basis)
    from flexrocket_env.config import load_vehicle
    from flexrocket_env.dynamics.modes import cantilever_modes

    veh = load_vehicle("paper_high_flex")
    modes = cantilever_modes(mu, veh.body.length_m)
    want = veh.body.bending_stiffness_Nm2 * modes.phi(np.array([0.0]), deriv=2)[0]
    np.testing.assert_allclose(np.abs(r0), np.abs(want), rtol=1e-9)


#: a task with no field at its default (planar v0), for the task constants
ODD = dict(
    action_mode="angle",
    observation_mode="full_state",
    control_hz=40.0,
    substeps=7,
    theta2_limit_deg=5.0,
    rate_limit_degps=25.0,
    torque_limit_Nm=3.0e4,
    servo_bandwidth_radps=30.0,
    qalpha_limit_Pa_rad=5000.0,
    bending_limit_Nm=1.2e5,
    attitude_error_limit_deg=12.0,
    pitch_vertical_s=4.0,
    pitch_kick_end_s=16.0,
    pitch_kick_deg=4.0,
    pitch_final_deg=65.0,
    pitch_shape=1.3,
    tracking_scale_deg=0.7,
    w_tracking=0.9,
    w_load=1.1,
    w_bending=2.2,
    w_effort=0.3,
    w_success=42.0,
)


def _constants(**kw) -> dict[str, float]:
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.records import TASK

    env = gym.make("flexrocket/FlexRocket-v0", **kw)
    return TASK.unpack(env.unwrapped.core.C)


def test_task_constants_are_the_documented_conversions():
    """Every task constant the kernel receives, from a task with no field at its default:
    degrees to radians, dt = 1 / control_hz, substep = dt / substeps, the servo acceleration
    limit half the torque limit over the nozzle inertia (J2 of the vehicle YAML), the burn
    time of the vehicle, the flags and the weights as given."""
    import math

    from flexrocket_env.config import load_vehicle

    c = _constants(**ODD)
    veh = load_vehicle("paper_high_flex")
    j2 = veh.nozzle.inertia_about_gimbal_kgm2
    want = {
        "dt_s": 1 / 40.0,
        "substep_s": 1 / 40.0 / 7,
        "substeps": 7.0,
        "angle_mode": 1.0,
        "torque_limit_Nm": 3.0e4,
        "theta2_limit_rad": math.radians(5.0),
        "rate_limit_radps": math.radians(25.0),
        "servo_bandwidth_radps": 30.0,
        "servo_accel_limit_radps2": 0.5 * 3.0e4 / j2,
        "pitch_vertical_s": 4.0,
        "pitch_kick_end_s": 16.0,
        "pitch_kick_rad": math.radians(4.0),
        "pitch_final_rad": math.radians(65.0),
        "pitch_shape": 1.3,
        "burn_time_s": veh.propulsion.burn_time_s,
        "qalpha_limit_Pa_rad": 5000.0,
        "bending_limit_Nm": 1.2e5,
        "attitude_error_limit_rad": math.radians(12.0),
        "tracking_scale_rad": math.radians(0.7),
        "full_state": 1.0,
        "clip": 10.0,
        "station_loads": 0.0,  # v0: the modal root moment
        "w_tracking": 0.9,
        "w_load": 1.1,
        "w_bending": 2.2,
        "w_effort": 0.3,
        "w_success": 42.0,
    }
    for k, v in want.items():
        assert float(np.ravel(c[k])[0]) == pytest.approx(v, rel=1e-15), k
    d = _constants()  # the defaults: torque mode, sensors, automatic substeps (4)
    assert (float(d["angle_mode"]), float(d["full_state"]), float(d["substeps"])) == (0, 0, 4)
    assert float(d["substep_s"]) == pytest.approx(0.02 / 4, rel=1e-15)


def test_pitch_program_must_end_before_burnout():
    """pitch_kick_end_s at the burn time (70 s) is an error naming the field; just below is
    allowed."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401

    with pytest.raises(ValueError, match=r"^pitch_kick_end_s: 70.0 s must be before burnout"):
        gym.make("flexrocket/FlexRocket-v0", pitch_kick_end_s=70.0)
    c = _constants(pitch_kick_end_s=69.99)
    assert float(c["pitch_kick_end_s"]) == 69.99


def test_3d_task_constants():
    """task3d.py: the planar constants at the same indices, then the table size and the
    sensor station (x_s / L times L); substeps=0 from the highest free-flight mode (4)."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.config import load_vehicle3d
    from flexrocket_env.records import TASK_3D

    env = gym.make("flexrocket/FlexRocket3D-v0", sensor_station=0.3, theta2_limit_deg=5.0)
    c = TASK_3D.unpack(env.unwrapped.core.C)
    L = load_vehicle3d("paper_high_flex_3d").beam.length_m
    assert float(c["sensor_station_m"]) == pytest.approx(0.3 * L, rel=1e-15)
    assert float(c["table_rows"]) == 33.0  # README: modal data sampled at 33 times
    assert float(c["substeps"]) == 4.0 and float(c["substep_s"]) == pytest.approx(0.005)
    assert float(c["theta2_limit_rad"]) == pytest.approx(np.radians(5.0), rel=1e-15)
    c7 = TASK_3D.unpack(gym.make("flexrocket/FlexRocket3D-v0", substeps=7).unwrapped.core.C)
    assert float(c7["substeps"]) == 7.0 and float(c7["substep_s"]) == pytest.approx(0.02 / 7)


def test_severe_draws_are_the_design_wind_of_the_same_uniforms():
    """task.py, level severe (FlexRocket-v1): the draws of dispersed (same uniforms, same
    vehicle and noise), with the wind replaced by the design profile: peak sign u0, peak
    SEVERE_PEAK_MPS x (0.8 + 0.2 u1) at the SEVERE_HEIGHT_M range mapped by u2, width
    SEVERE_WIDTH_M, and the discrete gust SEVERE_GUST_MPS blowing with the peak; gust start and
    duration as the random wind's.  (The magnitudes are read from the module's named
    constants, which the docstring states: relief may retune them.)"""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.records import EPISODE

    def draws(level: str, seed: int):
        env = gym.make("flexrocket/FlexRocket-v1", dispersion=level)
        env.reset(seed=seed)
        core = env.unwrapped.core
        return core, {n: core.D[0][EPISODE.index(n)] for n in EPISODE.names[:10]}

    for seed in (0, 3, 11):
        sev, d = draws("severe", seed)
        disp, dd = draws("dispersed", seed)
        mu = int(sev.mu)
        s, u = _rng_draws(seed, 7 + 1 + mu + 4 + 1)
        assert int(sev.seeds[0]) == s
        sign = 1.0 if u[0] < 0.5 else -1.0
        lo, hi = T.SEVERE_HEIGHT_M
        assert d["wind_peak_mps"] == sign * T.SEVERE_PEAK_MPS * (0.8 + 0.2 * u[1])
        assert d["wind_peak_height_m"] == lo + (hi - lo) * u[2]
        assert d["wind_width_m"] == T.SEVERE_WIDTH_M
        assert d["gust_amplitude_mps"] == sign * T.SEVERE_GUST_MPS
        for k in ("gust_start_s", "gust_duration_s", "gyro_noise_radps", "sensor_station_m"):
            assert d[k] == dd[k], k
        np.testing.assert_array_equal(sev.P[0], disp.P[0])


@pytest.mark.parametrize("level", ["nominal", "dispersed"])
def test_3d_draws_are_the_documented_map_of_the_generator(level):
    """task3d.py, number by number: noise seed, then wind azimuth 2 pi u0, peak g x 20 x (0.5 +
    0.5 u1) (g = 1.5 dispersed), height 8 + 6 u2 km, width 4 km, gust azimuth 2 pi u3,
    amplitude g x 10 x (0.5 + 0.5 u4), start 30 + 6 u5 s, duration 2 + 2 u6 s; dispersed: EI
    0.85 + 0.3 u7, damping 0.02 u8.., mass flow and Isp 0.98 + 0.04 u, normal and axial force
    0.85 + 0.3 u and 0.9 + 0.2 u."""
    import math

    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.records import EPISODE_3D

    env = gym.make("flexrocket/FlexRocket3D-v0", dispersion=level)
    env.reset(seed=9)
    core = env.unwrapped.core
    mu = int(core.mu)
    g = 1.5 if level == "dispersed" else 1.0
    s, u = _rng_draws(9, 7 + (1 + mu + 4 if level == "dispersed" else 0))
    assert int(core.seeds[0]) == s
    v = EPISODE_3D.view(core.D, mu)

    def d(name):
        return float(np.ravel(getattr(v, name))[0])

    assert d("wind_azimuth_rad") == 2 * math.pi * u[0]
    assert d("wind_peak_mps") == g * 20.0 * (0.5 + 0.5 * u[1])
    assert d("wind_peak_height_m") == 8e3 + 6e3 * u[2]
    assert d("wind_width_m") == 4e3
    assert d("gust_azimuth_rad") == 2 * math.pi * u[3]
    assert d("gust_amplitude_mps") == g * 10.0 * (0.5 + 0.5 * u[4])
    assert d("gust_start_s") == pytest.approx(30.0 + 6.0 * u[5], rel=1e-15)
    assert d("gust_duration_s") == 2.0 + 2.0 * u[6]
    noise = 2.0 if level == "dispersed" else 1.0
    assert (d("gyro_noise_radps"), d("accel_noise_mps2")) == (1e-3 * noise, 0.05 * noise)
    if level == "nominal":
        assert d("ei_factor") == 1.0 and d("flow_factor") == 1.0
        np.testing.assert_array_equal(core.P[0], core.p0)
        return
    assert d("ei_factor") == 0.85 + 0.3 * u[7]
    np.testing.assert_allclose(np.ravel(v.modal_damping_add[0]), 0.02 * u[8 : 8 + mu], rtol=1e-15)
    w = u[8 + mu :]
    assert d("flow_factor") == 0.98 + 0.04 * w[0]
    # the 3-D rows share the planar prefix (task3d.scale_propulsion_aero uses layout's indices)
    from flexrocket_env.dynamics import layout as ix

    p, p0 = core.P[0], core.p0
    assert p[ix.MFLOW] == pytest.approx(p0[ix.MFLOW] * (0.98 + 0.04 * w[0]), rel=1e-15)
    thrust = p0[ix.THRUST] * (0.98 + 0.04 * w[0]) * (0.98 + 0.04 * w[1])
    assert p[ix.THRUST] == pytest.approx(thrust, rel=1e-15)
    for k in (ix.CYA, ix.CMA):
        assert p[k] == pytest.approx(p0[k] * (0.85 + 0.3 * w[2]), rel=1e-15)
    for k in (ix.CX0, ix.CXA):
        assert p[k] == pytest.approx(p0[k] * (0.9 + 0.2 * w[3]), rel=1e-15)


def test_3d_severe_draws_are_the_design_wind_along_the_drawn_azimuth():
    """task3d._severe_wind3d (FlexRocket3D-v1): the severe level maps the dispersed level's
    wind uniforms to the design profile, peak 30 x (0.8 + 0.2 u1) m/s, height 7.5 + 2 u2 km,
    width 2 km, the gust of 9 m/s blowing with the wind (its azimuth); the wind azimuth, the
    gust's start and duration and the vehicle are the dispersed draws of the same seed."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.records import EPISODE_3D_V1 as REC

    def draws(level):
        env = gym.make("flexrocket/FlexRocket3D-v1", dispersion=level)
        env.reset(seed=9)
        core = env.unwrapped.core
        v = REC.view(core.D, int(core.mu))
        return {k: float(np.ravel(getattr(v, k))[0]) for k in REC.names}, core.P[0]

    (sev, p_sev), (disp, p_disp) = draws("severe"), draws("dispersed")
    _, u = _rng_draws(9, 7)
    assert sev["wind_peak_mps"] == 30.0 * (0.8 + 0.2 * u[1])
    assert sev["wind_peak_height_m"] == 7.5e3 + 2e3 * u[2]
    assert sev["wind_width_m"] == 2e3
    assert sev["gust_amplitude_mps"] == 9.0
    assert sev["gust_azimuth_rad"] == sev["wind_azimuth_rad"] == disp["wind_azimuth_rad"]
    assert disp["gust_azimuth_rad"] != disp["wind_azimuth_rad"]
    for k in ("gust_start_s", "gust_duration_s", "ei_factor", "flow_factor", "sensor_station_m"):
        assert sev[k] == disp[k], k
    np.testing.assert_array_equal(p_sev, p_disp)


def test_3d_overrides_replace_the_drawn_values():
    """reset(options={"dispersion": {...}}) on the 3-D env: the given values replace the draws
    (modal damping of mode i by its 1-based name), the others keep the level's."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.records import EPISODE_3D

    env = gym.make("flexrocket/FlexRocket3D-v0", dispersion="dispersed")
    ov = {"wind_peak_mps": 5.0, "gust_azimuth_rad": 1.25, "modal_damping_add_3": 0.1}
    env.reset(seed=4, options={"dispersion": ov})
    core = env.unwrapped.core
    v = EPISODE_3D.view(core.D, int(core.mu))
    assert float(np.ravel(v.wind_peak_mps)[0]) == 5.0
    assert float(np.ravel(v.gust_azimuth_rad)[0]) == 1.25
    damp = np.ravel(v.modal_damping_add[0])
    _, u = _rng_draws(4, 7 + 1 + 4 + 4)
    np.testing.assert_array_equal(damp, [0.02 * u[8], 0.02 * u[9], 0.1, 0.02 * u[11]])


@pytest.mark.slow  # a new 3-D vehicle: its FE modal table is built (the mutation job runs it)
def test_3d_damping_draws_of_a_vehicle_with_more_modes(tmp_path):
    """mu = 6 (three modes per plane): one damping addition per mode, u8 .. u13, then the
    propulsion factors from u14 (the slices scale with mu)."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from flexrocket_env.config import builtin_config_dir
    from flexrocket_env.records import EPISODE_3D

    text = (builtin_config_dir("vehicles") / "paper_high_flex_3d.yaml").read_text()
    path = tmp_path / "three_modes_3d.yaml"
    path.write_text(text.replace("  n_modes: 2 ", "  n_modes: 3 ", 1))
    env = gym.make("flexrocket/FlexRocket3D-v0", vehicle=str(path), dispersion="dispersed")
    env.reset(seed=2)
    core = env.unwrapped.core
    mu = int(core.mu)
    assert mu == 6
    _, u = _rng_draws(2, 7 + 1 + mu + 4)
    v = EPISODE_3D.view(core.D, mu)
    np.testing.assert_allclose(np.ravel(v.modal_damping_add[0]), 0.02 * u[8:14], rtol=1e-15)
    assert float(np.ravel(v.flow_factor)[0]) == 0.98 + 0.04 * u[14]
