"""The v1 load-fidelity terms in 3-D (FlexRocket3D-v2; issue 13 item 2), each against an
independent computation: the air data of the deformed body at the centre of pressure against a
direct vector computation (numpy, scipy's rotation), the kernel's and the station loads' use of
it against the validated air-data-at-O path fed the same air velocity, the drag's geometric
stiffness against the planar block per plane and against a direct quadrature of the FE axial
balance, the pitch-plane flight against the planar model with the same options, and the
released FlexRocket3D-v1 unchanged (values recorded on main before the change)."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from pitch_plane import to3d
from scipy.spatial.transform import Rotation

import flexrocket_env  # noqa: F401  (registers the envs)
from flexrocket_env import ENV_ID_3D_V1, ENV_ID_3D_V2, ENV_ID_V1
from flexrocket_env.config import load_vehicle, load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.basis import planar_basis
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.kernel3d import rhs3d
from flexrocket_env.dynamics.kinematics3d import quat_to_dcm
from flexrocket_env.dynamics.loads import density
from flexrocket_env.dynamics.loads3d import air_data3d, air_data3d_at, cp_state
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.params import ConfigError, model_options
from flexrocket_env.dynamics.section_loads import N_STATIONS
from flexrocket_env.dynamics.section_loads3d import load_tables3d, station_moments3d
from flexrocket_env.dynamics.simulate import simulate
from flexrocket_env.dynamics.simulate3d import simulate3d

BOTH = model_options("physical", alpha_point="center_of_pressure", axial_load_drag=True)
ALPHA = model_options("physical", alpha_point="center_of_pressure")
DRAG = model_options("physical", axial_load_drag=True)
SETS = {"both": BOTH, "alpha_cp": ALPHA, "drag": DRAG}


def _state3d(rng: np.random.Generator, mu: int) -> np.ndarray:
    """A random state out of the pitch plane: yawed, rolled, sideslipping, bent both ways."""
    y = lx.initial_state(
        mu, pitch=rng.uniform(0.6, 1.5), yaw=rng.normal(0, 0.1), roll=rng.normal(0, 0.2)
    )
    y[lx.POS + 1] = rng.uniform(2e3, 2e4)
    y[lx.VEL : lx.VEL + 3] = [rng.uniform(100, 600), rng.normal(0, 10), rng.normal(0, 10)]
    y[lx.OMG : lx.OMG + 3] = rng.normal(0, 0.1, 3)
    y[lx.GYAW], y[lx.GPITCH] = rng.normal(0, 0.05, 2)
    y[lx.GYAWD], y[lx.GPITCHD] = rng.normal(0, 0.1, 2)
    y[lx.NQ0 :] = rng.normal(0, 0.03, 2 * mu)
    return y


def _direct_cp_velocity(v3, src, t, y, wind):
    """The air-relative velocity of the deformed body point at x_cp in its section's axes, by
    vectors: v_O + w x r + Phi(x_cp) qdot - C^t wind (Eq. 8), r = (x_cp, 0, 0) + Phi(x_cp) q,
    rotated into the section turned by the slopes (scipy Rotation, rotation vector
    (0, -w_z', w_y')); the shapes and slopes from the two planes' mode bases (Hermite
    interpolation of the FE modes), not from the packed modal vector."""
    mu = v3.n_modes_total
    n = mu // 2
    xcp = v3.aero.center_of_pressure_m
    q, qd = y[lx.NQ0 : lx.NQ0 + mu], y[lx.NQ0 + mu :]
    bp, byaw = src.bases_at(t)
    ph = np.zeros((3, mu))
    ph[1, :n], ph[2, n:] = bp.phi(xcp), byaw.phi(xcp)
    sy, sz = bp.phi(xcp, deriv=1) @ q[:n], byaw.phi(xcp, deriv=1) @ q[n:]
    r = np.array([xcp, 0.0, 0.0]) + ph @ q
    C = quat_to_dcm(y[lx.QUAT : lx.QUAT + 4])
    w = y[lx.OMG : lx.OMG + 3]
    v = y[lx.VEL : lx.VEL + 3] + np.cross(w, r) + ph @ qd - C.T @ wind
    return Rotation.from_rotvec([0.0, -sz, sy]).inv().apply(v), C


def test_cp_air_data_against_a_direct_vector_computation() -> None:
    """alpha_t = arccos(v_1 / |v|) of the local velocity, e_n its lateral direction and
    qbar = rho(h_O) |v|^2 / 2 (the planar convention: density at the height of O) against
    loads3d.air_data3d_at on the packed modal vector (the FE beam, re-solved shapes at a
    random time): 1e-12 relative (round-off; measured ~1e-15)."""
    v3 = load_vehicle3d("paper_high_flex_3d")
    src = modal_source(v3, BOTH)
    p = lx.pack3d(v3, BOTH)
    mu = v3.n_modes_total
    o = lx.modal_offsets(mu)
    rng = np.random.default_rng(5)
    for _ in range(6):
        t = float(rng.uniform(1, 60))
        y = _state3d(rng, mu)
        wind = np.array([rng.normal(0, 20), 0.0, rng.normal(0, 20)])
        vl, C = _direct_cp_velocity(v3, src, t, y, wind)
        cp = cp_state(src.flat(t), o.phicp, o.slopecp, y, p)
        qbar, alpha, n2, n3 = air_data3d_at(
            C, y[lx.VEL : lx.VEL + 3], y[lx.OMG : lx.OMG + 3], y[lx.POS + 1], p, wind, *cp
        )
        sp = np.linalg.norm(vl)
        assert alpha == pytest.approx(math.acos(vl[0] / sp), rel=1e-12)
        en = vl[1:] / np.hypot(*vl[1:])
        assert np.abs(np.array([n2, n3]) - en).max() < 1e-12
        assert qbar == pytest.approx(0.5 * density(y[lx.POS + 1], p) * sp * sp, rel=1e-12)
        # the elastic and rotational terms matter here (not lost in round-off)
        q0, a0, _, _ = air_data3d(C, y[lx.VEL : lx.VEL + 3], y[lx.POS + 1], p, wind)
        assert abs(alpha - a0) > 1e-4


def test_kernel_and_station_loads_use_the_cp_air_data() -> None:
    """The aerodynamic force of the order-n kernel and of the JIT station loads with the
    option equals that of the v1 path (air data at O, validated against the dense Kane
    formulation and the offline force summation) fed a wind that gives O the local cp air
    velocity, w' = C (v_O - v_local): the same derivative, gimbal torques and station moments
    to 1e-12 of their largest entry (the local velocity from the direct computation above;
    nothing else in the kernel sees the wind).  Both nozzle modes, FE beam."""
    v3 = load_vehicle3d("paper_high_flex_3d")
    # the same modal data both ways (drag at x_cp), only the air-data flag differs
    src = modal_source(v3, BOTH)
    p_on, p_off = lx.pack3d(v3, BOTH), lx.pack3d(v3, DRAG)
    assert p_on[lx.ALPHA_CP3] == 1.0 and p_off[lx.ALPHA_CP3] == 0.0
    mu = v3.n_modes_total
    x = np.linspace(0.0, v3.beam.length_m, N_STATIONS)
    times = np.linspace(0.0, v3.propulsion.burn_time_s, 5)
    lt = load_tables3d(src, times, x, np.ones(x.size))
    rng = np.random.default_rng(8)
    for j, mode in ((1, lx.MODE_TORQUE), (3, lx.MODE_ACCEL)):
        t = float(times[j])
        md = src.flat(t).copy()
        TAB = np.tile(md, (times.size, 1))
        y = _state3d(rng, mu)
        u = rng.normal(0, 1e3 if mode == lx.MODE_TORQUE else 0.5, 2)
        wind = np.array([rng.normal(0, 15), 0.0, rng.normal(0, 15)])
        vl, C = _direct_cp_velocity(v3, src, t, y, wind)
        wind_eq = C @ (y[lx.VEL : lx.VEL + 3] - vl)
        out = {}
        for name, p, w in (("on", p_on, wind), ("off", p_off, wind_eq)):
            dy, tau, m = np.empty_like(y), np.empty(2), np.empty((x.size, 3))
            rhs3d(t, y, p, md, mode, u, w, dy, tau)
            station_moments3d(t, y, dy, p, TAB, j, 0.0, w, lt, m)
            out[name] = (dy, tau, m)
        for a, b in zip(out["on"], out["off"]):
            assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
        # the option changes the flight: the same wind without it differs
        dy0 = np.empty_like(y)
        rhs3d(t, y, p_off, md, mode, u, wind, dy0, np.empty(2))
        assert np.abs(dy0 - out["on"][0]).max() > 1e-6 * np.abs(dy0).max()


def _fe_drag_block_by_quadrature(src, t, xcp):
    """Kg_D per unit axial aero force f_x at x_cp, plane by plane, straight from the FE beam's
    axial balance: N(x) = (m_fwd(x) / m_tot) f_x - f_x H(x_cp - x) (the d'Alembert force of
    the masses forward of x, the nozzle in the total mass, minus f_x where it acts forward of
    x), Kg_ij = int N phi_i' phi_j' dx by 4-point Gauss per element of the Hermite slopes."""
    body = src.body
    mesh = body.mesh
    masses = body.masses(body.burn_fraction(t, src.options))
    m_tot = masses.sum() + src.vehicle.nozzle.mass_kg
    xg, wg = np.polynomial.legendre.leggauss(4)
    out = []
    for basis in src.bases_at(t):
        kg = np.zeros((basis.n, basis.n))
        for e in range(mesh.n_elements):
            a, b = mesh.x[e], mesh.x[e + 1]
            n_e = masses[e + 1 :].sum() / m_tot - (1.0 if a < xcp else 0.0)
            for xi, wi in zip(xg, wg):
                s = basis.phi(a + 0.5 * (b - a) * (xi + 1), deriv=1)
                kg += 0.5 * (b - a) * wi * n_e * np.outer(s, s)
        out.append(kg)
    return out


def test_drag_geometric_stiffness_per_plane() -> None:
    """The drag block of the 3-D modal data with the option: on the closed-form modes, minus
    the planar FlexRocket-v1 block (per unit drag D = -f_x) in each plane, exactly; on the FE
    beam, a direct quadrature of its axial balance with the drag at x_cp (a node: 18 of 24
    elements aft) to 1e-10 of the largest entry (the element matrices are exact for the
    cubic shapes); without the option the FE beam keeps its nose drag (3-D v1) and the
    closed-form modes none."""
    veh = load_vehicle("paper_high_flex")
    p2 = ix.pack(veh, DRAG, basis=planar_basis(veh.body))
    kg2 = p2[ix.offsets(2)["KG_DRAG"]].reshape(2, 2)
    v3c = load_vehicle3d("paper_high_flex_3d", {"modes.source": "cantilever"})
    for t in (0.0, 40.0):
        d = modal_source(v3c, DRAG).data(t)
        assert np.array_equal(d.kg_drag[:2, :2], -kg2) and np.array_equal(d.kg_drag[2:, 2:], -kg2)
        assert np.all(d.kg_drag[:2, 2:] == 0.0)
        assert np.all(modal_source(v3c, model_options("physical")).data(t).kg_drag == 0.0)
    v3 = load_vehicle3d("paper_high_flex_3d")
    xcp = v3.aero.center_of_pressure_m
    src = modal_source(v3, DRAG)
    n = v3.modes.n_modes
    for t in (0.0, 33.9):
        kd = src.data(t).kg_drag
        ref = _fe_drag_block_by_quadrature(src, t, xcp)
        scale = max(np.abs(r).max() for r in ref)
        assert np.abs(kd[:n, :n] - ref[0]).max() < 1e-10 * scale
        assert np.abs(kd[n:, n:] - ref[1]).max() < 1e-10 * scale
        assert np.all(kd[:n, n:] == 0.0)
        # the nose form of 3-D v1 is the same quadrature with x_a = L, and differs
        nose = modal_source(v3, model_options("physical")).data(t).kg_drag
        ref_nose = _fe_drag_block_by_quadrature(src, t, v3.beam.length_m + 1.0)
        assert np.abs(nose[:n, :n] - ref_nose[0]).max() < 1e-10 * scale
        assert np.abs(nose - kd).max() > 0.05 * scale


@pytest.mark.parametrize("name", sorted(SETS))
@pytest.mark.parametrize("mode", [ix.MODE_ACCEL, ix.MODE_TORQUE], ids=["accel", "torque"])
def test_in_plane_kernel_equals_the_planar_kernel_with_each_term(name, mode) -> None:
    """In the pitch plane, on the closed-form modes, the 3-D kernel with each option is the
    planar v1 kernel with the same option (itself checked against the dense Kane formulation,
    tests/test_fidelity.py): 1e-11 of the largest derivative (round-off; tests/test_3d_plane.py
    for the v0 options), nothing leaves the plane."""
    opts = SETS[name]
    v3c = load_vehicle3d("paper_high_flex_3d", {"modes.source": "cantilever"})
    p2 = ix.pack(v3c.planar_equivalent(), opts)
    p3 = lx.pack3d(v3c, opts)
    src = modal_source(v3c, opts)
    rng = np.random.default_rng(17)
    for _ in range(4):
        y2 = np.zeros(ix.state_size(2))
        y2[:8] = rng.normal(size=8) * [50, 500, 0.5, 100, 10, 0.1, 0.03, 0.05]
        y2[ix.Y] = abs(y2[ix.Y]) + 5e3
        y2[ix.U1] += 300.0
        y2[8:] = rng.normal(size=4) * [0.05, 0.02, 0.2, 0.1]
        t, u, wind = float(rng.uniform(0, 70)), float(rng.normal() * 2), 7.0
        d2 = np.empty_like(y2)
        tau2 = rhs(t, y2, p2, mode, u, wind, d2)
        y3 = to3d(y2, 2)
        d3, tau3 = np.empty_like(y3), np.empty(2)
        rhs3d(t, y3, p3, src.flat(t), mode, np.array([0.0, u]), np.array([wind, 0, 0]), d3, tau3)
        a, b = d3[[0, 1, 7, 8, 12, 14, 16, 17, 18, 21, 22]], d2[[0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11]]
        assert np.abs(a - b).max() < 1e-11 * np.abs(b).max()
        assert tau3[1] == pytest.approx(tau2, rel=1e-11, abs=1e-9)
        assert np.all(d3[[2, 9, 10, 11, 13, 15, 19, 20, 23, 24]] == 0.0)


@pytest.mark.parametrize("name", sorted(SETS))
def test_in_plane_flight_equals_the_planar_flight_with_each_term(name) -> None:
    """simulate3d in the pitch plane (closed-form modes, the paper gimbal, 3 m/s wind, 5 s,
    RK4 at 2 ms) equals the planar simulate with the same option:
    the state columns and the air data (the aerodynamic force's, at the cp) to 1e-9 of each
    column's largest value (round-off grown over the flight; measured ~1e-13)."""
    opts = SETS[name]
    v3c = load_vehicle3d("paper_high_flex_3d", {"modes.source": "cantilever"})
    kw = dict(t_end=5.0, dt=2e-3, integrator="rk4", output_dt=0.1)
    a = simulate(v3c.planar_equivalent(), opts, "paper", wind_mps=3.0, **kw)
    b = simulate3d(v3c, opts, "paper", wind_mps=(3.0, 0.0, 0.0), **kw)
    cols = ("x_m", "y_m", "theta1_rad", "theta2_rad", "u1_mps", "u2_mps", "theta1_rate_radps",
            "q1_m", "q2_m", "tip_defl_m", "alpha_rad", "qbar_Pa", "gimbal_torque_Nm")  # fmt: skip
    for c in cols:
        assert np.abs(b[c] - a[c]).max() <= 1e-9 * np.abs(a[c]).max(), c
    for c in ("z_m", "yaw_rad", "q1_yaw_m"):
        assert np.all(b[c] == 0.0), c


# FlexRocket3D-v1 recorded on main 40be040 before the change (by _v1_points below): the
# observation, reward, load fraction and q-alpha after 25 angle-mode steps (6 in torque mode,
# an open-loop unstable rocket whose sixth step ends the severe episode at the load limit)
V1_MAIN = {
    ("off", "angle", 0): (
        [
            0.9993969798088074,
            -0.004791747312992811,
            0.0021667166147381067,
            3.2423246011603624e-05,
            0.0032464570831507444,
            0.0004302867455407977,
            -0.0017742319032549858,
            0.15143275260925293,
            1.0,
            0.009472440928220749,
            0.9928571581840515,
            -0.005367389414459467,
            0.016303710639476776,
            9.05092092580162e-05,
            -0.01909486949443817,
            0.07906730473041534,
            2.348260568396654e-05,
        ],
        0.9948582665140753,
        0.09229733537446576,
        0.13909978874330148,
    ),
    ("dispersed", "angle", 3): (
        [
            0.9997739195823669,
            -0.05386827141046524,
            -0.015200717374682426,
            3.316480797366239e-05,
            0.0033206739462912083,
            0.00045194843551144004,
            -0.0017742319032549858,
            0.15143275260925293,
            1.0,
            0.0035508021246641874,
            0.9928571581840515,
            0.024050014093518257,
            0.038418881595134735,
            -0.016716983169317245,
            -0.01909486949443817,
            0.07906730473041534,
            2.5279699912061915e-05,
        ],
        0.9945285348394438,
        0.09555114923868788,
        1.7159721602229363,
    ),
    ("severe", "torque", 1): (
        [
            0.9998802542686462,
            -0.006741328164935112,
            0.005691222380846739,
            1.8756302324618446e-06,
            0.0007848780369386077,
            2.5155639377771877e-05,
            0.11334335058927536,
            0.8923983573913574,
            1.0,
            0.0018806862644851208,
            0.998285710811615,
            -0.022850001230835915,
            -0.0762253999710083,
            0.0020713352132588625,
            0.2192431390285492,
            1.0,
            -0.00038251184741966426,
        ],
        0.8310131286842319,
        0.5799198107566003,
        0.1374745671257534,
    ),
}


def _v1_points(disp: str, mode: str, seed: int):
    env = gym.make(ENV_ID_3D_V1, dispersion=disp, action_mode=mode, disable_env_checker=True)
    obs, info = env.reset(seed=seed)
    for k in range(25 if mode == "angle" else 6):
        a = np.array([0.05 * np.sin(0.3 * k), 0.04 * np.cos(0.2 * k)], np.float32)
        obs, r, _, _, info = env.step(a)
    return obs.astype(float).tolist(), float(r), info["bending_load_frac"], info["qalpha_Pa_rad"]


def test_v1_keywords_and_v2_defaults() -> None:
    """FlexRocket3D-v1 takes both keywords with its released values as defaults (flags off in
    every row's parameters, the very option set it had); FlexRocket3D-v2 turns both on; each is
    validated with a one-line error naming the field and the allowed values; the paper model
    needs the v1 values (said in the error)."""
    for env_id, want in ((ENV_ID_3D_V1, 0.0), (ENV_ID_3D_V2, 1.0)):
        core = gym.make(env_id, dispersion="off", disable_env_checker=True).unwrapped.core
        assert core.P[0][lx.ALPHA_CP3] == want and core.P[0][lx.DRAG_KG3] == want
    v1 = gym.make(ENV_ID_3D_V1, disable_env_checker=True).unwrapped.core
    assert v1.options is model_options("physical")
    on = gym.make(
        ENV_ID_3D_V1, alpha_point="center_of_pressure", axial_load_drag=True,
        disable_env_checker=True,
    ).unwrapped.core  # fmt: skip
    assert on.options.alpha_point == "center_of_pressure" and on.options.axial_load_drag
    off = gym.make(
        ENV_ID_3D_V2, alpha_point="gimbal", axial_load_drag=False, disable_env_checker=True
    ).unwrapped.core
    assert off.options is model_options("physical")
    assert np.array_equal(off.P, v1.P)
    for env_id in (ENV_ID_3D_V1, ENV_ID_3D_V2):
        with pytest.raises(ConfigError, match=r"^alpha_point: must be one of .*gimbal"):
            gym.make(env_id, alpha_point="nose")
        with pytest.raises(ConfigError, match=r"^axial_load_drag: must be true or false"):
            gym.make(env_id, axial_load_drag="yes")
    with pytest.raises(ConfigError, match=r"^alpha_point: 'center_of_pressure' needs .*gimbal"):
        gym.make(ENV_ID_3D_V2, model="paper")
    gym.make(ENV_ID_3D_V2, model="paper", alpha_point="gimbal", axial_load_drag=False)
    with pytest.raises(TypeError, match="alpha_point"):
        gym.make("flexrocket/FlexRocket3D-v0", alpha_point="gimbal")


@pytest.mark.slow
def test_v2_checkers_vector_env_render_and_docstring() -> None:
    """Gymnasium's and SB3's checkers without a warning, the renderer, the native vector env
    equal to the single env's rows, the docstring example (slow: about 3 min on the loaded
    2-core machine, mostly the checkers' env builds and steps)."""
    import doctest

    from gymnasium.utils.env_checker import check_env

    from flexrocket_env.envs import flex_rocket3d_v2
    from flexrocket_env.envs.render import headless_reason

    env = gym.make(ENV_ID_3D_V2).unwrapped
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_env(env)
    msgs = [str(w.message) for w in rec]
    if headless_reason() is not None:  # render_mode="human" without a display warns once
        msgs = [m for m in msgs if "render_mode='human'" not in m]
    assert msgs == []
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_ID_3D_V2, action_mode="angle", dispersion="severe")
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    assert [str(w.message) for w in rec] == []
    r = gym.make(ENV_ID_3D_V2, render_mode="rgb_array", dispersion="off")
    r.reset(seed=0)
    r.step(np.full(2, 0.1, np.float32))
    f = r.render()
    assert f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3
    venv = gym.make_vec(ENV_ID_3D_V2, num_envs=2, vectorization_mode="vector_entry_point")
    assert type(venv).__name__ == "FlexRocket3DV2VectorEnv"
    single = gym.make(ENV_ID_3D_V2, disable_env_checker=True)
    venv.reset(seed=4)
    single.reset(seed=5)
    a = np.full((2, 2), 0.05, np.float32)
    for _ in range(3):
        vo, _, _, _, vi = venv.step(a)
        so, _, _, _, si = single.step(a[1])
        assert np.array_equal(vo[1], so)
        for key in ("qalpha_Pa_rad", "alpha_rad", "bending_load_frac"):
            assert vi[key][1] == si[key]
    res = doctest.testmod(flex_rocket3d_v2)
    assert res.attempted >= 6 and res.failed == 0


def test_v1_unchanged() -> None:
    """FlexRocket3D-v1 flies as released: its observation, reward, load fraction and q-alpha
    after 25 steps equal the values recorded on main before this change (1e-12 relative:
    bit for bit on the recording machine, a margin for another CPU's libm)."""
    for key, ref in V1_MAIN.items():
        got = _v1_points(*key)
        np.testing.assert_allclose(got[0], ref[0], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(got[1:], ref[1:], rtol=1e-12)


def test_in_plane_v2_env_flight_gives_the_planar_v1_env_flight(tmp_path) -> None:
    """FlexRocket3D-v2 on the closed-form modes, no wind, no yaw input, flies FlexRocket-v1's
    flight with both terms (the 3-D kernel in the plane is the planar kernel): per step the
    q-alpha, |alpha| of the cp air data (the step kernel's info) and the pitch error equal the
    planar env's to 1e-6 of their peak over 4 s of PID flight, the station-load maximum to
    1e-5 (round-off of two kernels grown along the flight and two quadratures of the loads;
    measured 1e-8, 1e-8, 9e-7, 2e-8; tests/test_station_loads3d.py allows 1e-4 for 3-D v1)."""
    from pathlib import Path

    from agents.controllers.pid import PIDController
    from agents.controllers.pid3d import PID3DController

    vehicles = Path(flexrocket_env.__file__).parent.parent / "configs" / "vehicles"
    text = (vehicles / "paper_high_flex_3d.yaml").read_text()
    yml = tmp_path / "phf3d_cantilever.yaml"
    yml.write_text(text.replace("source: fe ", "source: cantilever "))
    task = {"dispersion": "off", "pitch_vertical_s": 0.5, "pitch_kick_end_s": 3.0}
    e2 = gym.make(ENV_ID_V1, disable_env_checker=True, **task)
    e3 = gym.make(ENV_ID_3D_V2, disable_env_checker=True, vehicle=str(yml), **task)
    assert e2.unwrapped.core.P[0][ix.ALPHA_CP] == 1.0 and e2.unwrapped.core.P[0][ix.DRAG_KG] == 1.0
    c2, c3 = PIDController.from_env(e2), PID3DController.from_env(e3)
    o2, _ = e2.reset(seed=0)
    o3, _ = e3.reset(seed=0)
    c2.reset()
    c3.reset()
    keys = ("qalpha_Pa_rad", "alpha_rad", "bending_moment_max_Nm", "pitch_error_rad")
    rows2, rows3 = [], []
    for _ in range(200):
        o2, _, t2, _, i2 = e2.step(c2.act(o2[None])[0])
        o3, _, t3, _, i3 = e3.step(c3.act(o3[None])[0])
        assert not t2 and not t3
        rows2.append([i2[k] for k in keys])
        rows3.append([i3[k] for k in keys])
    a2, a3 = np.array(rows2), np.array(rows3)
    peak = np.abs(a2).max(axis=0)
    assert peak[0] > 10.0 and peak[2] > 1e3  # a loaded flight
    a2[:, 1] = np.abs(a2[:, 1])  # the 3-D alpha_rad is the total angle of attack, >= 0
    err = np.abs(a3 - a2).max(axis=0) / peak
    print(f"\nv2 in plane vs planar v1, max error / peak: {err}")
    assert np.all(err < [1e-6, 1e-6, 1e-5, 1e-6])
    assert np.all(np.abs(a3 - a2).max(axis=0) < 1e-6 * peak)
