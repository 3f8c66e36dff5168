"""The task against independent statements of it (issue 19).

Every expected value here is computed from the env docstrings (``flex_rocket_v0.py``,
``flex_rocket3d_v0.py``), the task module docstrings (``task.py``, ``task3d.py``) and the
controller configs, never by calling the code under test: the reward terms from their
formulas with non-default weights and scales, every termination limit at, one ulp below and
one ulp above its boundary, the sensors against the true state, one env step against the
dynamics integrator, the gain schedules against an interpolation of the YAML tables, the
dispersion draws against their stated distributions.

The few internals these checks need (the true state of a rocket, its packed parameters, the
episode draws, the reward kernel for a NaN input, a re-measurement of a set state) are read
in the helpers right below, so the records redesign (issue 12) is a change there only.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from scipy import stats
from scipy.spatial.transform import Rotation

import flexrocket_env  # noqa: F401  (registers the env ids)
from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics.modes import cantilever_modes

ENV = "flexrocket/FlexRocket-v0"
ENV3 = "flexrocket/FlexRocket3D-v0"
G0 = 9.80665


# -- the internals these tests read (one place to change after the records redesign) -------
def _true_state(env: Any) -> dict[str, Any]:
    """The true state of the (single) rocket by name, its time, its packed parameter row."""
    from flexrocket_env.dynamics import layout as ix

    core = env.unwrapped.core
    y = core.Y[0].copy()
    mu = int(core.mu)
    out: dict[str, Any] = dict(zip(ix.state_names(mu), y.tolist()))
    out.update(y=y, t=float(core.T[0]), p=core.P[0].copy(), mu=mu)
    return out


def _state_derivative(env: Any, torque: float, wind: float) -> dict[str, float]:
    """dy/dt of the planar rocket at its current state, torque mode, by name."""
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.dynamics.kernel import rhs

    s = _true_state(env)
    dy = np.empty_like(s["y"])
    rhs(s["t"], s["y"], s["p"], ix.MODE_TORQUE, torque, wind, dy)
    return dict(zip(ix.state_names(s["mu"]), dy.tolist()))


def _planar_params(task: Any) -> np.ndarray:
    """Packed parameters of the task's vehicle at dispersion ``off``, built from the vehicle
    and the task (not read from the env): structural damping added to every mode."""
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.dynamics.params import model_options

    v = load_vehicle(task.vehicle)
    p = ix.pack(v, model_options(task.model), theta2_limit_rad=math.radians(task.theta2_limit_deg))
    p[ix.offsets(v.body.n_modes)["ZETA"]] += task.structural_damping
    return p


def _set_state(env: Any, y: np.ndarray) -> None:
    env.unwrapped.core.Y[0] = y


def _episode_draws(env: Any) -> dict[str, Any]:
    """The episode parameters the last reset drew (planar env), by the names of
    ``EPISODE_PARAMETERS``, plus the packed rows they scale."""
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.records import EPISODE

    core = env.unwrapped.core
    d, p = core.D[0], core.P[0]
    names = ("wind_peak_mps", "wind_peak_height_m", "wind_width_m", "gust_amplitude_mps")
    names += ("gust_start_s", "gust_duration_s", "gyro_noise_radps", "attitude_noise_rad")
    names += ("accel_noise_mps2", "sensor_station_m")
    return {
        **{n: d[EPISODE.index(n)] for n in names},
        "p": p.copy(),
        "p0": core.p0,
        "offsets": ix.offsets(core.mu),
        "index": ix,
    }


def _episode_draws3d(env: Any) -> dict[str, float]:
    from flexrocket_env.records import EPISODE_3D

    d = env.unwrapped.core.D[0]
    names = {
        "WPK": "wind_peak_mps",
        "WAZ": "wind_azimuth_rad",
        "WH": "wind_peak_height_m",
        "WSIG": "wind_width_m",
        "GAMP": "gust_amplitude_mps",
        "GAZ": "gust_azimuth_rad",
        "GT0": "gust_start_s",
        "GDUR": "gust_duration_s",
        "NG": "gyro_noise_radps",
        "NA": "attitude_noise_rad",
        "NF": "accel_noise_mps2",
        "FLOW": "flow_factor",
        "EI": "ei_factor",
    }
    return {k: float(d[EPISODE_3D.index(n)]) for k, n in names.items()}


def _observe(env: Any) -> tuple[np.ndarray, dict[str, float]]:
    """Re-measure the (single) rocket at its current state: (observation, info by name)."""
    core = env.unwrapped.core
    core.model.observe_rows(np.array([0]), *core._args)
    return core.obs[0].copy(), dict(zip(core.info_record.names, core.info[0].tolist()))


def _reward_kernel(env: Any, **q: float) -> tuple[int, dict[str, float], float]:
    """The env's reward/end rule on given quantities (to feed it NaN): (end reason, terms,
    reward)."""
    from flexrocket_env.envs import _kernels as K
    from flexrocket_env.records import END_REASONS, REWARDS

    tm = np.zeros(len(REWARDS))
    C = env.unwrapped.core.C
    code, r = K.reward_and_end(
        q.get("ok", True),
        q["err"],
        q["qalpha"],
        K.bending_ratio(q["mroot"], np.zeros(3), C),  # the v0 ratio |M_root| / limit
        q["effort2"],
        q.get("height", 100.0),
        q.get("t", 10.0),
        env.unwrapped.core.C,
        tm,
    )
    return END_REASONS[code], dict(zip(REWARDS.names, tm.tolist())), r


# -- shared flights ------------------------------------------------------------------------
def _pid(env: Any, config: Any = None) -> Any:
    """The PID autopilot of the env (one row: ``act(obs[None])[0]`` is one action)."""
    from agents.controllers import PID3DController, PIDController

    cls = PID3DController if env.action_space.shape == (2,) else PIDController
    return cls.from_env(env, config)


def _fly(env: Any, seed: int, n: int, actions: Any = None) -> tuple[list, list, list]:
    """(actions, infos, results) of ``n`` steps, PID-flown unless ``actions`` are given."""
    obs, info = env.reset(seed=seed)
    ctrl = None
    if actions is None:
        ctrl = _pid(env)
        ctrl.reset()
    acts, infos, res = [], [info], []
    for k in range(n):
        a = ctrl.act(obs[None])[0] if ctrl is not None else actions[k]
        obs, r, te, tr, info = env.step(a)
        acts.append(np.asarray(a, dtype=np.float32))
        infos.append(info)
        res.append((obs, r, te, tr))
        if te or tr:
            break
    return acts, infos, res


WEIGHTS = dict(
    w_tracking=0.7,
    tracking_scale_deg=0.1,
    w_load=1.3,
    w_bending=2.1,
    w_effort=0.37,
    w_success=42.0,
    qalpha_limit_Pa_rad=5000.0,
    bending_limit_Nm=1.2e5,
    torque_limit_Nm=3.0e4,
)


def _expected_terms(info: dict[str, Any], kw: dict[str, float], success: bool) -> dict[str, float]:
    """The reward terms of the docstring, from the info values."""
    e = info["pitch_error_rad"] if "attitude_error_rad" not in info else info["attitude_error_rad"]
    track = kw["w_tracking"] * math.exp(-((e / math.radians(kw["tracking_scale_deg"])) ** 2))
    load = -kw["w_load"] * min(info["qalpha_Pa_rad"] / kw["qalpha_limit_Pa_rad"], 10.0) ** 2
    bend = -kw["w_bending"] * min(abs(info["root_moment_Nm"]) / kw["bending_limit_Nm"], 10.0) ** 2
    tau2 = info["gimbal_torque_Nm"] ** 2 + info.get("yaw_gimbal_torque_Nm", 0.0) ** 2
    effort = -kw["w_effort"] * min(math.sqrt(tau2) / kw["torque_limit_Nm"], 10.0) ** 2
    return {
        "reward_tracking": track,
        "reward_load": load,
        "reward_bending": bend,
        "reward_effort": effort,
        "reward_success": kw["w_success"] if success else 0.0,
    }


def _check_terms(info: dict[str, Any], r: float, kw: dict[str, float], success: bool) -> None:
    exp = _expected_terms(info, kw, success)
    for name, v in exp.items():
        assert info[name] == pytest.approx(v, rel=1e-12, abs=1e-15), name
    assert r == pytest.approx(sum(exp.values()), rel=1e-12, abs=1e-14)


# -- rewards -------------------------------------------------------------------------------
@pytest.mark.parametrize("action_mode", ["torque", "angle"])
def test_reward_terms_follow_their_formulas_to_burnout(action_mode):
    """Each term against its docstring formula with non-default weights, every step of a
    PID flight to burnout; the success weight exactly once, on the burnout step (t = 70 s)."""
    env = gym.make(ENV, action_mode=action_mode, **WEIGHTS)
    acts, infos, res = _fly(env, seed=3, n=4000)
    assert len(res) == 3500  # 70 s at 50 Hz, not one step more or less
    seen = np.zeros(4)
    for k, ((_, r, te, tr), info) in enumerate(zip(res, infos[1:])):
        last = k == len(res) - 1
        assert te == last and not tr
        if action_mode == "torque":  # the mean torque over the step is the commanded one
            tau = float(np.clip(acts[k][0], -1, 1)) * WEIGHTS["torque_limit_Nm"]
            assert info["gimbal_torque_Nm"] == pytest.approx(tau, rel=1e-12, abs=1e-9)
        # the true pitch error is the reference minus theta1 (docstring)
        assert info["pitch_error_rad"] == pytest.approx(
            info["pitch_ref_rad"] - info["theta1_rad"], abs=1e-15
        )
        _check_terms(info, r, WEIGHTS, success=last)
        seen += [
            info["reward_tracking"] < 0.95 * WEIGHTS["w_tracking"],
            info["reward_load"] < -1e-3,
            info["reward_bending"] < -1e-4,
            info["reward_effort"] < -1e-6,
        ]
    assert infos[-1]["termination_reason"] == "burnout" and infos[-1]["is_success"]
    assert infos[-1]["time_s"] == pytest.approx(70.0, abs=1e-9)
    # every term was exercised away from its trivial value on many steps
    assert (seen > 20).all(), seen


def test_3d_reward_terms_follow_their_formulas():
    """3-D: e = sqrt(e_pitch^2 + e_yaw^2), the resultant root moment sqrt(M_p^2 + M_y^2), the
    effort on both axes, with non-default weights, every step of a PID flight with wind."""
    env = gym.make(ENV3, **WEIGHTS)
    _, infos, res = _fly(env, seed=2, n=900)
    assert len(res) == 900
    for (_, r, te, _), info in zip(res, infos[1:]):
        assert not te
        assert info["attitude_error_rad"] == pytest.approx(
            math.hypot(info["pitch_error_rad"], info["yaw_error_rad"]), rel=1e-14
        )
        assert info["root_moment_Nm"] == pytest.approx(
            math.hypot(info["root_moment_pitch_Nm"], info["root_moment_yaw_Nm"]), rel=1e-14
        )
        _check_terms(info, r, WEIGHTS, success=False)
    yaw = np.array([i["yaw_error_rad"] for i in infos[1:]])
    tauy = np.array([i["yaw_gimbal_torque_Nm"] for i in infos[1:]])
    assert np.abs(yaw).max() > 1e-4 and np.abs(tauy).max() > 1.0  # the yaw plane was flown


def test_reward_ratios_are_capped_at_ten():
    """Load and bending ratios beyond 10 count as 10 (the reward stays finite); checked on a
    step whose ratios are far beyond the cap (tiny limits end the episode on that step)."""
    kw = dict(WEIGHTS, qalpha_limit_Pa_rad=1e-9)
    env = gym.make(ENV, dispersion="nominal", **kw)
    _, infos, res = _fly(env, seed=1, n=400)
    info, r = infos[-1], res[-1][1]
    assert info["termination_reason"] == "aero_load_limit"
    assert info["qalpha_Pa_rad"] / kw["qalpha_limit_Pa_rad"] > 10.0
    assert info["reward_load"] == -kw["w_load"] * 100.0
    _check_terms(info, r, kw, success=False)
    kw = dict(WEIGHTS, bending_limit_Nm=1e-9)
    env = gym.make(ENV, **kw)
    _, infos, res = _fly(env, seed=1, n=400)
    info = infos[-1]
    assert info["termination_reason"] == "bending_moment_limit"
    assert info["reward_bending"] == -kw["w_bending"] * 100.0
    _check_terms(info, res[-1][1], kw, success=False)


def test_caps_at_their_boundary():
    """The caps on the kernel's own inputs: a ratio of 10 - 1 ulp counts as itself, 10 and
    beyond as 10 (effort: its square 100)."""
    env = gym.make(ENV, **WEIGHTS)
    env.reset(seed=0)
    qa, ml = WEIGHTS["qalpha_limit_Pa_rad"], WEIGHTS["bending_limit_Nm"]
    below = np.nextafter(10.0, 0.0)
    for x in (below, 10.0, np.nextafter(10.0, 11.0), 1e6):
        _, terms, _ = _reward_kernel(
            env, err=0.0, qalpha=x * qa, mroot=-x * ml, effort2=x * x, height=100.0
        )
        c = min(x, 10.0)
        assert terms["reward_load"] == pytest.approx(-WEIGHTS["w_load"] * c * c, rel=1e-15)
        assert terms["reward_bending"] == pytest.approx(-WEIGHTS["w_bending"] * c * c, rel=1e-15)
        assert terms["reward_effort"] == pytest.approx(-WEIGHTS["w_effort"] * c * c, rel=1e-15)


def test_nan_quantities_give_a_finite_reward():
    """A NaN attitude error earns no tracking reward; NaN load, moment or effort count as the
    capped ratio; the reward stays finite (docstring: 'the reward is always finite')."""
    env = gym.make(ENV, **WEIGHTS)
    env.reset(seed=0)
    nan = math.nan
    reason, terms, r = _reward_kernel(env, err=nan, qalpha=nan, mroot=nan, effort2=nan)
    assert terms == {
        "reward_tracking": 0.0,
        "reward_load": -WEIGHTS["w_load"] * 100.0,
        "reward_bending": -WEIGHTS["w_bending"] * 100.0,
        "reward_effort": -WEIGHTS["w_effort"] * 100.0,
        "reward_success": 0.0,
    }
    assert math.isfinite(r) and r == pytest.approx(sum(terms.values()), rel=1e-15)
    reason, terms, r = _reward_kernel(env, ok=False, err=0.0, qalpha=0.0, mroot=0.0, effort2=0.0)
    assert reason == "diverged" and r == WEIGHTS["w_tracking"]


def test_end_rule_at_every_boundary_and_in_the_documented_order():
    """The end rule on its own inputs: each limit at its value (not ended: strict '>', '<'),
    one ulp beyond (ended, with its reason), both signs of the moment and the error; burnout
    when t reaches t_burn; where several hold, the first of the docstring's list wins; the
    success weight only with burnout."""
    env = gym.make(ENV, **WEIGHTS)
    env.reset(seed=0)
    t = env.unwrapped.task
    ml, qa, el = t.bending_limit_Nm, t.qalpha_limit_Pa_rad, math.radians(t.attitude_error_limit_deg)
    tb = load_vehicle(t.vehicle).propulsion.burn_time_s
    calm = dict(err=0.0, qalpha=0.0, mroot=0.0, effort2=0.0, height=100.0, t=10.0)

    def reason(**kw: float) -> str:
        why, terms, _ = _reward_kernel(env, **dict(calm, **kw))
        assert terms["reward_success"] == (WEIGHTS["w_success"] if why == "burnout" else 0.0)
        return why

    up = np.nextafter
    assert reason() == ""
    for sign in (1.0, -1.0):
        assert reason(mroot=sign * ml) == ""
        assert reason(mroot=sign * up(ml, np.inf)) == "bending_moment_limit"
        assert reason(err=sign * el) == ""
        assert reason(err=sign * up(el, np.inf)) == "attitude_error_limit"
    assert reason(qalpha=qa) == ""
    assert reason(qalpha=up(qa, np.inf)) == "aero_load_limit"
    assert reason(height=-1.0) == ""
    assert reason(height=up(-1.0, -np.inf)) == "ground_impact"
    assert reason(t=tb) == "burnout" and reason(t=tb + 0.02) == "burnout"
    assert reason(t=tb - 1e-6) == ""
    # the documented tolerance of the burnout test, t >= t_burn - 1e-9, at its boundary (the
    # env's clock is a sum of 0.02 s steps, so it lands within rounding of t_burn)
    assert reason(t=tb - 1e-9) == "burnout" and reason(t=up(tb - 1e-9, -np.inf)) == ""
    big = dict(mroot=2 * ml, qalpha=2 * qa, err=2 * el, height=-5.0, t=tb)
    order = ["bending_moment_limit", "aero_load_limit", "attitude_error_limit"]
    order += ["ground_impact", "burnout"]
    keys = ["mroot", "qalpha", "err", "height", "t"]
    for i, why in enumerate(order):
        assert reason(**{k: big[k] for k in keys[i:]}) == why
    assert reason(ok=False, **big) == "diverged"
    # the terms inside the limits, at round ratios of the scales (docstring formulas)
    sc = math.radians(t.tracking_scale_deg)
    why, terms, r = _reward_kernel(
        env, err=-0.5 * sc, qalpha=0.5 * qa, mroot=-0.25 * ml, effort2=0.09, height=9.0, t=tb
    )
    exp = {
        "reward_tracking": WEIGHTS["w_tracking"] * math.exp(-0.25),
        "reward_load": -WEIGHTS["w_load"] * 0.25,
        "reward_bending": -WEIGHTS["w_bending"] * 0.0625,
        "reward_effort": -WEIGHTS["w_effort"] * 0.09,
        "reward_success": WEIGHTS["w_success"],
    }
    assert why == "burnout"
    for k, v in exp.items():
        assert terms[k] == pytest.approx(v, rel=1e-14), k
    assert r == pytest.approx(sum(exp.values()), rel=1e-14)


# -- termination limits --------------------------------------------------------------------
def _record_steps(x: np.ndarray) -> list[int]:
    """Steps whose |x| is larger than at every earlier step (a limit set there is first
    crossed there): the last three of each sign."""
    out, best = [], -1.0
    for k, v in enumerate(x):
        if abs(v) > best:
            best = abs(v)
            out.append(k)
    pos = [k for k in out if x[k] > 0]
    neg = [k for k in out if x[k] < 0]
    return pos[-3:] + neg[-3:]


def _end_at(
    kwargs: dict[str, Any], seed: int, acts: list, k: int, env_id: str = ENV
) -> tuple[bool, str]:
    """Replay ``acts`` up to step ``k``: (terminated at step k, reason); no end before."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=seed)
    for j in range(k + 1):
        _, _, te, _, info = env.step(acts[j])
        if j < k:
            assert not te, (j, info["termination_reason"])
    return te, info["termination_reason"]


LIMITS = [
    (ENV, "bending_limit_Nm", "root_moment_Nm", "bending_moment_limit", 1.0),
    (ENV, "qalpha_limit_Pa_rad", "qalpha_Pa_rad", "aero_load_limit", 1.0),
    (ENV, "attitude_error_limit_deg", "pitch_error_rad", "attitude_error_limit", None),
    # 3-D: the resultant root moment, the total angle of attack, the pitch-and-yaw error
    (ENV3, "bending_limit_Nm", "root_moment_Nm", "bending_moment_limit", 1.0),
    (ENV3, "qalpha_limit_Pa_rad", "qalpha_Pa_rad", "aero_load_limit", 1.0),
    (ENV3, "attitude_error_limit_deg", "attitude_error_rad", "attitude_error_limit", None),
]


@pytest.mark.parametrize("env_id, kw, key, reason, unit", LIMITS)
def test_limits_are_strict_at_their_boundary(env_id, kw, key, reason, unit):
    """The limit set to a value the flight reaches: not ended at the value (the docstring's
    comparisons are strict, '>'), ended one ulp below it, not ended one ulp above; on both
    signs of the quantity where the flight has both."""
    base = dict(dispersion="nominal", action_mode="torque")
    seed, n = 5, 1750 if env_id == ENV else 900  # past max-q and the gust (planar)
    acts, infos, _ = _fly(gym.make(env_id, **base), seed, n)
    assert len(acts) == n
    x = np.array([i[key] for i in infos[1:]])
    ks = _record_steps(x)
    assert ks, key
    exact = 0
    for k in ks:
        v = abs(x[k])
        if unit is not None:
            cands = [np.nextafter(v, 0.0), v, np.nextafter(v, np.inf)]
            conv = cands
        else:  # degrees in the keyword; the docstring's threshold is radians(limit)
            d = math.degrees(v)
            while math.radians(d) > v:
                d = np.nextafter(d, 0.0)
            while math.radians(np.nextafter(d, np.inf)) <= v:
                d = np.nextafter(d, np.inf)
            cands = [np.nextafter(d, 0.0), d, np.nextafter(d, np.inf)]
            conv = [math.radians(c) for c in cands]
        for c, lim in zip(cands, conv):
            te, why = _end_at(dict(base, **{kw: float(c)}), seed, acts, k, env_id)
            assert te == (v > lim), (k, c, lim, v, why)
            if te:
                assert why == reason
            exact += lim == v
    assert exact >= 1  # the boundary itself was exercised (strict versus non-strict)


def test_ground_impact_below_minus_one_metre():
    """Almost no thrust: the rocket falls from the pad and ends 'ground_impact' on the first
    step below -1 m, not before."""
    env = gym.make(ENV, dispersion="off")
    env.reset(seed=0, options={"dispersion": {"mass_flow_factor": 0.01, "isp_factor": 0.01}})
    heights = []
    for _ in range(200):
        _, r, te, _, info = env.step(np.zeros(1, np.float32))
        heights.append(info["altitude_m"])
        assert te == (info["altitude_m"] < -1.0)
        if te:
            break
    assert info["termination_reason"] == "ground_impact" and not info["is_success"]
    assert heights[-2] >= -1.0 > heights[-1]
    # free fall from rest: h = -g t^2 / 2 within the tiny thrust's share
    assert heights[-1] == pytest.approx(-0.5 * G0 * info["time_s"] ** 2, rel=2e-3)


def test_diverged_returns_the_last_valid_observation():
    """RK4 beyond its stability limit (one substep on the low-flex vehicle, whose bending
    modes need 23): the episode ends 'diverged' with the last valid, finite observation."""
    big = dict(bending_limit_Nm=1e30, qalpha_limit_Pa_rad=1e30, attitude_error_limit_deg=180.0)
    env = gym.make(ENV, vehicle="paper_low_flex", substeps=1, dispersion="off", **big)
    obs, _ = env.reset(seed=0)
    a = np.zeros(1, np.float32)
    for _ in range(500):
        prev = obs
        obs, r, te, _, info = env.step(a)
        if te:
            break
    assert info["termination_reason"] == "diverged"
    assert np.isfinite(obs).all() and math.isfinite(r)
    np.testing.assert_array_equal(obs, prev)  # the state before the failed step, re-measured


# -- sensors -------------------------------------------------------------------------------
def _rot(th: float) -> np.ndarray:
    """Columns: body axes x1, y1 in inertial (X, Y) coordinates."""
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s], [s, c]])


def _planar_sensors(env: Any, info: dict, torque: float, task: Any) -> np.ndarray:
    """The 11 sensors entries (unclipped, unscaled SI) from the true state by an independent
    calculation (no noise)."""
    v = load_vehicle(task.vehicle)
    s = _true_state(env)
    mu, L = s["mu"], v.body.length_m
    xs = task.sensor_station * L
    modes = cantilever_modes(mu, L)
    q = np.array([s[f"q{i + 1}_m"] for i in range(mu)])
    qd = np.array([s[f"q{i + 1}_rate_mps"] for i in range(mu)])
    dy = _state_derivative(env, torque, info["wind_mps"])
    qdd = np.array([dy[f"q{i + 1}_rate_mps"] for i in range(mu)])
    slope = modes.phi(np.array([xs]), deriv=1)[0]
    phi = modes.phi(np.array([xs]))[0]
    th1, w = s["theta1_rad"], s["theta1_rate_radps"]
    att = th1 + slope @ q
    gyro = w + slope @ qd
    # specific force at the IMU (x_s, d) in body axes: a_O + alpha x r + w x (w x r) + 2 w x
    # r_dot + r_ddot - g, its y1 component; a_O = du/dt + w x u (body-axis velocity)
    d, dd = phi @ q, phi @ qdd
    u = np.array([s["u1_mps"], s["u2_mps"], 0.0])
    wv = np.array([0.0, 0.0, w])
    aO = np.array([dy["u1_mps"], dy["u2_mps"], 0.0]) + np.cross(wv, u)
    r = np.array([xs, d, 0.0])
    al = np.array([0.0, 0.0, dy["theta1_rate_radps"]])
    acc = aO + np.cross(al, r) + np.cross(wv, np.cross(wv, r)) + np.array([0.0, dd, 0.0])
    acc += 2 * np.cross(wv, np.array([0.0, phi @ qd, 0.0]))
    grav_body = _rot(th1).T @ np.array([0.0, -v.gravity_mps2])
    fy = acc[1] - grav_body[1]
    # air data: wind +X, Eq. (73) density
    vel = _rot(th1) @ np.array([s["u1_mps"], s["u2_mps"]])
    rho = v.atmosphere.rho0_kgpm3 * math.exp(-v.atmosphere.decay_per_m * s["y_m"])
    qbar = 0.5 * rho * float(np.sum((vel - [info["wind_mps"], 0.0]) ** 2))
    ref = info["pitch_ref_rad"]
    tb = v.propulsion.burn_time_s
    return np.array(
        [
            att / (math.pi / 2),
            gyro / 0.1,
            fy / G0,
            s["y_m"] / 5e4,
            math.hypot(s["u1_mps"], s["u2_mps"]) / 2e3,
            qbar / 6e4,
            s["theta2_rad"] / math.radians(task.theta2_limit_deg),
            s["theta2_rate_radps"] / math.radians(task.rate_limit_degps),
            ref / (math.pi / 2),
            (ref - att) / 0.1,
            (tb - s["t"]) / tb,
        ]
    )


def _pitch_reference(t: float, task: Any, tb: float) -> float:
    """The docstring's pitch program."""
    th0, thk = math.pi / 2, math.pi / 2 - math.radians(task.pitch_kick_deg)
    if t < task.pitch_vertical_s:
        return th0
    if t < task.pitch_kick_end_s:
        f = (t - task.pitch_vertical_s) / (task.pitch_kick_end_s - task.pitch_vertical_s)
        return th0 - math.radians(task.pitch_kick_deg) * f
    s = (t - task.pitch_kick_end_s) / (tb - task.pitch_kick_end_s)
    return thk + (math.radians(task.pitch_final_deg) - thk) * s**task.pitch_shape


@pytest.mark.parametrize("station", [0.5, 0.42])
def test_planar_sensors_against_the_true_state(station):
    """Every sensors entry against the true state (no noise at dispersion 'off'), torque
    mode, a PID flight with wind (so qbar, alpha and the accelerometer see it) and a
    non-default pitch program and sensor station."""
    kw = dict(
        dispersion="off",
        sensor_station=station,
        pitch_kick_deg=4.0,
        pitch_final_deg=65.0,
        pitch_shape=1.3,
        theta2_limit_deg=5.0,
        rate_limit_degps=25.0,
    )
    env = gym.make(ENV, **kw)
    task = env.unwrapped.task
    tb = load_vehicle(task.vehicle).propulsion.burn_time_s
    ov = {"wind_peak_mps": 25.0, "wind_peak_height_m": 2000.0, "wind_width_m": 3000.0}
    obs, info = env.reset(seed=0, options={"dispersion": ov})
    ctrl = _pid(env)
    worst = np.zeros(11)
    checked = 0
    for k in range(1500):
        a = ctrl.act(obs[None])[0]
        obs, _, te, _, info = env.step(a)
        if te:  # the PID's filter is tuned for the IMU at 0.5 L; the check needs no success
            break
        if k % 50 == 7 or k < 5:
            checked += 1
            exp = _planar_sensors(env, info, float(a[0]) * task.torque_limit_Nm, task)
            assert info["pitch_ref_rad"] == pytest.approx(
                _pitch_reference(info["time_s"], task, tb), abs=1e-14
            )
            # float32 observation: relative 2^-24 of the value, 1e-7 of the scale near 0
            np.testing.assert_allclose(obs, np.clip(exp, -10, 10), rtol=2e-7, atol=1e-6)
            worst = np.maximum(worst, np.abs(exp))
    # every entry was away from 0 somewhere (else the check above could not see a bug)
    assert checked >= 15 and (worst > 1e-3).all(), (checked, worst)


def test_planar_full_state_observation():
    env = gym.make(ENV, observation_mode="full_state", dispersion="nominal")
    obs, _ = env.reset(seed=2)
    for _ in range(300):
        obs, _, te, _, info = env.step(np.array([0.05], np.float32))
        if te:  # stepping on after the end raises ResetNeeded
            break
    s = _true_state(env)
    task = env.unwrapped.task
    mu = s["mu"]
    lim, rl = math.radians(task.theta2_limit_deg), math.radians(task.rate_limit_degps)
    exp = [s["x_m"] / 5e4, s["y_m"] / 5e4, s["theta1_rad"] / (math.pi / 2), s["u1_mps"] / 2e3]
    exp += [s["u2_mps"] / 100, s["theta1_rate_radps"] / 0.1, s["theta2_rad"] / lim]
    exp += [s["theta2_rate_radps"] / rl]
    exp += [s[f"q{i + 1}_m"] / 0.1 for i in range(mu)]
    exp += [s[f"q{i + 1}_rate_mps"] for i in range(mu)]
    ref = info["pitch_ref_rad"]
    exp += [ref / (math.pi / 2), (ref - s["theta1_rad"]) / 0.1, (70.0 - s["t"]) / 70.0]
    np.testing.assert_allclose(obs, np.clip(exp, -10, 10), rtol=2e-7, atol=1e-7)


@pytest.mark.parametrize(
    "level, factor",
    # 1,200 steps with an independent sensor model in Python each (~18 s idle): the dispersed
    # level's doubled sigmas in the slow run
    [("nominal", 1.0), pytest.param("dispersed", 2.0, marks=pytest.mark.slow)],
)
def test_sensor_noise_has_the_stated_sigma(level, factor):
    """obs - truth on the gyro and attitude: zero mean, 1 sigma 1e-3 (x 2 dispersed); the
    accelerometer's 0.05 m/s^2.  Over n = 1200 samples the sample sigma has a relative
    standard error 1/sqrt(2 n) = 2 %, so 10 % is 5 standard errors."""
    env = gym.make(ENV, dispersion=level)
    task = env.unwrapped.task
    obs, info = env.reset(seed=4, options={"dispersion": {"sensor_station": 0.5}})
    ctrl = _pid(env)
    res = []
    for _ in range(1200):
        a = ctrl.act(obs[None])[0]
        obs, _, te, _, info = env.step(a)
        exp = _planar_sensors(env, info, float(a[0]) * task.torque_limit_Nm, task)
        res.append((obs[:3] - exp[:3]) * [math.pi / 2, 0.1, G0])
    res = np.array(res)
    sig = np.array([1e-3, 1e-3, 0.05]) * factor
    np.testing.assert_allclose(res.std(axis=0), sig, rtol=0.1)
    assert (np.abs(res.mean(axis=0)) < 5 * sig / math.sqrt(len(res))).all()
    # independent channels
    assert abs(np.corrcoef(res[:, 0], res[:, 1])[0, 1]) < 5 / math.sqrt(len(res))


def test_3d_sensors_against_the_true_state():
    """The 3-D sensors' rigid-body entries against the true state (scipy's rotation vector
    for the attitude errors), and their elastic parts against a rocket held undeformed."""
    env = gym.make(ENV3, dispersion="off")
    task = env.unwrapped.task
    from agents.controllers import PID3DController

    ov = {"wind_peak_mps": 25.0, "wind_azimuth_rad": 1.2, "wind_peak_height_m": 1500.0}
    obs, info = env.reset(seed=0, options={"dispersion": dict(ov, wind_width_m=3000.0)})
    ctrl = PID3DController.from_env(env)
    ctrl.reset()
    for _ in range(600):
        obs, _, te, _, info = env.step(ctrl.act(obs[None])[0])
        assert not te
    # undeform the rocket: the elastic terms vanish and the rigid ones remain
    core = env.unwrapped.core
    from flexrocket_env.dynamics import layout3d as lx

    y = core.Y[0].copy()
    y[lx.NQ0 :] = 0.0
    core.Y[0] = y
    obs, info = _observe(env)
    q = y[lx.QUAT : lx.QUAT + 4]  # scalar first
    Cm = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    t = float(core.T[0])
    v3 = core.vehicle
    tb = v3.propulsion.burn_time_s
    ref = _pitch_reference(t, task, tb)
    phi = Rotation.from_matrix(Rotation.from_euler("z", ref).as_matrix().T @ Cm).as_rotvec()
    vel = y[lx.VEL : lx.VEL + 3]
    w = y[lx.OMG : lx.OMG + 3]
    lim, rl = math.radians(task.theta2_limit_deg), math.radians(task.rate_limit_degps)
    exp = {
        0: (ref + phi[2]) / (math.pi / 2),
        1: w[2] / 0.1,
        3: y[lx.POS + 1] / 5e4,
        4: np.linalg.norm(vel) / 2e3,
        6: y[lx.GPITCH] / lim,
        7: y[lx.GPITCHD] / rl,
        8: ref / (math.pi / 2),
        9: -phi[2] / 0.1,
        10: (tb - t) / tb,
        11: phi[1] / 0.1,
        12: w[1] / 0.1,
        14: y[lx.GYAW] / lim,
        15: y[lx.GYAWD] / rl,
        16: w[0] / 0.1,
    }
    for i, v in exp.items():
        assert obs[i] == pytest.approx(v, rel=2e-7, abs=2e-7), i
    assert info["attitude_error_rad"] == pytest.approx(math.hypot(phi[1], phi[2]), rel=1e-9)
    assert abs(phi[1]) > 1e-4 and abs(w[1]) > 1e-4  # the yaw channel was exercised


def test_3d_sensors_with_elastic_terms_against_an_independent_calculation():
    """All 17 sensors entries of FlexRocket3D-v0 in flight, the rocket bent in both planes,
    from the true state by an independent calculation: attitude errors from scipy's rotation
    vector; the elastic parts from the modal table's station shapes and slopes interpolated
    here (numpy) at the burn time, modal accelerations from ``dynamics.kernel3d.rhs3d``;
    the specific force at the deflected station r = (x_s, d1, d2) in body axes as
    a_O + alpha x r + w x (w x r) + 2 w x r_dot + r_ddot - g (with the Coriolis term the
    kernel leaves out: 2 w_x d_dot, under 1e-5 m/s^2 here since roll stays free and slow);
    dynamic pressure from Eq. (73)'s density; no noise at dispersion 'off'."""
    from flexrocket_env.config import load_vehicle3d
    from flexrocket_env.dynamics import layout3d as lx
    from flexrocket_env.dynamics.kernel3d import rhs3d
    from flexrocket_env.dynamics.modal3d import modal_source
    from flexrocket_env.dynamics.modal_table3d import modal_table
    from flexrocket_env.dynamics.params import model_options

    env = gym.make(ENV3, dispersion="off")
    task, core = env.unwrapped.task, env.unwrapped.core
    v = load_vehicle3d(task.vehicle)
    opts = model_options(task.model)
    xs = task.sensor_station * v.beam.length_m
    tab = modal_table(modal_source(v, opts), 33, station_m=xs, damping_add=task.structural_damping)
    tb = v.propulsion.burn_time_s
    obs, _ = env.reset(seed=0)
    ctrl = _pid(env)
    worst, elastic = np.zeros(17), np.zeros(6)
    for k in range(900):
        a = ctrl.act(obs[None])[0] + np.float32([0.0, 0.3 * math.sin(0.05 * k)])
        obs, _, te, _, info = env.step(a)
        assert not te
        if k % 150 != 149:
            continue
        y, t = core.Y[0].copy(), float(core.T[0])
        mu = (y.size - lx.NQ0) // 2
        q, qd = y[lx.NQ0 : lx.NQ0 + mu], y[lx.NQ0 + mu :]
        sb = min(max(t, 0.0), tb)

        def at(arr: np.ndarray, sb: float = sb) -> np.ndarray:
            flat = arr.reshape(arr.shape[0], -1)
            return np.array([np.interp(sb, tab.times, flat[:, c]) for c in range(flat.shape[1])])

        md = at(tab.flat)
        phi, slope = at(tab.station_phi).reshape(3, mu), at(tab.station_slope).reshape(3, mu)
        dy, tq = np.empty_like(y), np.empty(2)
        u = np.array([a[1], a[0]], dtype=float) * task.torque_limit_Nm
        rhs3d(t, y, core.P[0], md, lx.MODE_TORQUE, u, np.zeros(3), dy, tq)
        qdd = dy[lx.NQ0 + mu :]
        qv = y[lx.QUAT : lx.QUAT + 4]  # scalar first
        Cm = Rotation.from_quat([qv[1], qv[2], qv[3], qv[0]]).as_matrix()
        ref = _pitch_reference(t, task, tb)
        rv = Rotation.from_matrix(Rotation.from_euler("z", ref).as_matrix().T @ Cm).as_rotvec()
        w, vel = y[lx.OMG : lx.OMG + 3], y[lx.VEL : lx.VEL + 3]
        att_p, gyro_p = ref + rv[2] + slope[1] @ q, w[2] + slope[1] @ qd
        att_y, gyro_y = rv[1] - slope[2] @ q, w[1] - slope[2] @ qd
        r = np.array([xs, phi[1] @ q, phi[2] @ q])
        rd = np.array([0.0, phi[1] @ qd, phi[2] @ qd])
        rdd = np.array([0.0, phi[1] @ qdd, phi[2] @ qdd])
        acc = dy[lx.VEL : lx.VEL + 3] + np.cross(w, vel)
        acc += np.cross(dy[lx.OMG : lx.OMG + 3], r) + np.cross(w, np.cross(w, r)) + rdd
        coriolis = 2 * np.cross(w, rd)
        f = acc + coriolis - Cm.T @ np.array([0.0, -v.gravity_mps2, 0.0])
        assert np.abs(coriolis[1:]).max() < 1e-5
        rho = v.atmosphere.rho0_kgpm3 * math.exp(-v.atmosphere.decay_per_m * y[lx.POS + 1])
        lim, rl = math.radians(task.theta2_limit_deg), math.radians(task.rate_limit_degps)
        exp = np.array(
            [
                att_p / (math.pi / 2),
                gyro_p / 0.1,
                f[1] / G0,
                y[lx.POS + 1] / 5e4,
                np.linalg.norm(vel) / 2e3,
                0.5 * rho * vel @ vel / 6e4,
                y[lx.GPITCH] / lim,
                y[lx.GPITCHD] / rl,
                ref / (math.pi / 2),
                (ref - att_p) / 0.1,
                (tb - t) / tb,
                att_y / 0.1,
                gyro_y / 0.1,
                f[2] / G0,
                y[lx.GYAW] / lim,
                y[lx.GYAWD] / rl,
                w[0] / 0.1,
            ]
        )
        # float32 observation; 2e-6 absolute covers the omitted Coriolis term (< 1e-5 / G0)
        np.testing.assert_allclose(obs, np.clip(exp, -10, 10), rtol=2e-7, atol=2e-6, err_msg=k)
        worst = np.maximum(worst, np.abs(exp))
        el = np.abs([slope[1] @ q, slope[2] @ q, slope[1] @ qd, slope[2] @ qd, r[1], r[2]])
        elastic = np.maximum(elastic, el)
    # every entry and every elastic term was away from 0 somewhere (else a bug could hide)
    assert (worst[[0, 1, 2, 5, 9, 11, 12, 13]] > 1e-3).all(), worst
    assert (elastic > 1e-5).all(), elastic  # bent in both planes


# -- one step against the integrator -------------------------------------------------------
def test_env_step_is_substeps_rk4_steps_of_the_dynamics():
    """One torque-mode control step equals ``substeps`` RK4 steps of the dynamics with the
    torque held and the rate saturated after each (docstring: 4 for paper_high_flex), and
    differs from 3 or 5."""
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.dynamics.integrators import rk4_step

    env = gym.make(ENV, dispersion="off")
    task = env.unwrapped.task
    p = _planar_params(task)
    obs, info = env.reset(seed=0)
    ctrl = _pid(env)
    for _ in range(600):
        obs, _, _, _, info = env.step(ctrl.act(obs[None])[0])
    s0 = _true_state(env)
    np.testing.assert_array_equal(s0["p"], p)  # dispersion off: the nominal vehicle
    rl = math.radians(task.rate_limit_degps)

    def run(nsub: int, a: float) -> np.ndarray:
        y, out, k = s0["y"].copy(), np.empty_like(s0["y"]), np.empty((5, s0["y"].size))
        h = task.dt / nsub
        for j in range(nsub):
            u = a * task.torque_limit_Nm
            rk4_step(s0["t"] + j * h, y, p, ix.MODE_TORQUE, u, u, u, 0.0, h, out, k)
            y = out.copy()
            y[ix.TH2D] = min(max(y[ix.TH2D], -rl), rl)
        return y

    for a in (0.3, 1.0):  # 1.0 saturates the rate inside the step
        _set_state(env, s0["y"])
        env.unwrapped.core.T[0] = s0["t"]
        env.step(np.array([a], np.float32))
        y = _true_state(env)["y"]
        a32 = float(np.float32(a))  # the env's action space is float32
        np.testing.assert_allclose(y, run(4, a32), rtol=1e-13, atol=1e-13)
        for n in (3, 5):
            assert np.max(np.abs(y - run(n, a32))) > 1e-9
    assert abs(y[ix.TH2D]) == pytest.approx(rl, rel=1e-15)  # saturated
    assert _true_state(env)["t"] == pytest.approx(s0["t"] + task.dt, abs=1e-12)


def test_3d_env_step_is_substeps_rk4_steps_of_the_dynamics():
    """One torque-mode control step of FlexRocket3D-v0 equals ``substeps`` classical RK4
    steps of ``dynamics.kernel3d.rhs3d`` written out here, with the modal data interpolated
    (numpy, per entry, in the burn time) from a table sampled from ``dynamics.modal3d`` at
    each stage time, both torques held, the quaternion renormalised and the rate limit and
    stop applied after each step; and it differs from 3 or 5 steps."""
    from agents.controllers import PID3DController
    from flexrocket_env.config import load_vehicle3d
    from flexrocket_env.dynamics import layout3d as lx
    from flexrocket_env.dynamics.kernel3d import rhs3d
    from flexrocket_env.dynamics.modal3d import modal_source
    from flexrocket_env.dynamics.modal_table3d import modal_table
    from flexrocket_env.dynamics.params import model_options

    env = gym.make(ENV3, dispersion="off")
    task = env.unwrapped.task
    core = env.unwrapped.core
    v = load_vehicle3d(task.vehicle)
    opts = model_options(task.model)
    p = lx.pack3d(v, opts)
    np.testing.assert_array_equal(core.P[0], p)  # dispersion off: the nominal vehicle
    tab = modal_table(
        modal_source(v, opts),
        33,  # the docstring's 33 sample times over the burn
        station_m=task.sensor_station * v.beam.length_m,
        damping_add=task.structural_damping,
    )
    tb = v.propulsion.burn_time_s

    def md(t: float) -> np.ndarray:
        s = min(max(t, 0.0), tb)
        return np.array([np.interp(s, tab.times, tab.flat[:, k]) for k in range(tab.flat.shape[1])])

    obs, _ = env.reset(seed=0)
    ctrl = PID3DController.from_env(env)
    ctrl.reset()
    for _ in range(400):  # 8 s: both axes in use, modes excited
        obs, _, te, _, _ = env.step(ctrl.act(obs[None])[0] + np.float32([0.0, 0.2]))
        assert not te
    y0, t0 = core.Y[0].copy(), float(core.T[0])
    lim, rl = math.radians(task.theta2_limit_deg), math.radians(task.rate_limit_degps)
    nq = slice(lx.QUAT, lx.QUAT + 4)

    def f(t: float, y: np.ndarray, u: np.ndarray) -> np.ndarray:
        dy, tau = np.empty_like(y), np.empty(2)
        rhs3d(t, y, p, md(t), lx.MODE_TORQUE, u, np.zeros(3), dy, tau)
        return dy

    def run(nsub: int, a: np.ndarray) -> np.ndarray:
        y, h = y0.copy(), task.dt / nsub
        u = np.array([a[1], a[0]]) * task.torque_limit_Nm  # kernel order: yaw, pitch
        for j in range(nsub):
            t = t0 + j * h
            k1 = f(t, y, u)
            k2 = f(t + h / 2, y + h / 2 * k1, u)
            k3 = f(t + h / 2, y + h / 2 * k2, u)
            k4 = f(t + h, y + h * k3, u)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            y[nq] /= np.linalg.norm(y[nq])
            for g, gd in ((lx.GYAW, lx.GYAWD), (lx.GPITCH, lx.GPITCHD)):
                y[gd] = min(max(y[gd], -rl), rl)
                if abs(y[g]) > lim:
                    y[g] = math.copysign(lim, y[g])
                    if y[gd] * y[g] > 0:
                        y[gd] = 0.0
        return y

    from flexrocket_env.records import TASK

    assert int(core.C[TASK.index("substeps")]) == 4
    for a in (np.float32([0.3, -0.2]), np.float32([1.0, -1.0])):  # full torque: rate limit
        core.Y[0], core.T[0] = y0, t0
        env.step(a)
        y = core.Y[0].copy()
        want = run(4, a.astype(float))
        np.testing.assert_allclose(y, want, rtol=1e-12, atol=1e-12 * np.abs(y0).max())
        for n in (3, 5):
            assert np.max(np.abs(y - run(n, a.astype(float)))) > 1e-9
    assert abs(y[lx.GPITCHD]) == pytest.approx(rl, rel=1e-15)  # saturated
    assert float(core.T[0]) == pytest.approx(t0 + task.dt, abs=1e-12)


# -- gain schedules ------------------------------------------------------------------------
def _yaml(name: str) -> dict:
    """The built-in baseline config file, read with yaml (not through the config classes)."""
    from flexrocket_env.config import builtin_config_dir

    return yaml.safe_load((builtin_config_dir("baselines") / name).read_text())


def _lerp(x: float, xs: list, ys: list) -> float:
    """Linear interpolation held at the ends, written out."""
    if x <= xs[0]:
        return ys[0]
    for j in range(len(xs) - 1):
        if x <= xs[j + 1]:
            f = (x - xs[j]) / (xs[j + 1] - xs[j])
            return ys[j] + f * (ys[j + 1] - ys[j])
    return ys[-1]


def _schedule_points(xs: list) -> list[float]:
    pts = list(xs)
    for a, b in zip(xs[:-1], xs[1:]):
        pts += [a + 0.25 * (b - a), 0.5 * (a + b), a + 0.8 * (b - a)]
    return sorted(pts) + [xs[0] - 0.1, xs[-1] + 0.1]


def _sensor_obs(s: float, e: float = 0.0, gyro: float = 0.0, accel: float = 0.0) -> np.ndarray:
    o = np.zeros(11, np.float32)
    o[0] = 1.0  # attitude pi/2
    o[1], o[2], o[9], o[10] = gyro / 0.1, accel / G0, e / 0.1, 1.0 - s
    return o


@pytest.mark.parametrize("batch", [False, True])
def test_pid_gain_schedule_at_and_between_breakpoints(batch):
    """The PID law in angle mode, filters off: its action at burn fraction s is
    -(kp(s) + ki(s) dt) e / limit on an error alone and kd(s) g / limit on a rate alone, with
    kp, ki, kd interpolated linearly from configs/baselines/pid.yaml (held at the ends)."""
    from agents.controllers import PIDConfig, PIDController

    tab = _yaml("pid.yaml")
    cfg = PIDConfig.load(filter_type="none", filter_attitude=False)
    env = gym.make(ENV, action_mode="angle")
    task = env.unwrapped.task
    lim, dt = math.radians(task.theta2_limit_deg), task.dt
    xs = tab["schedule_burn_fraction"]
    pts = [s for s in _schedule_points(xs) if 0.0 <= s <= 1.0]
    e, g = 0.01, 0.05
    obs_e = np.array([_sensor_obs(s, e=e) for s in pts])
    obs_g = np.array([_sensor_obs(s, gyro=g) for s in pts])
    if batch:
        from agents.controllers import Actuator

        def acts(obs: np.ndarray) -> np.ndarray:
            c = PIDController(cfg, Actuator.from_task(task), dt, len(obs))
            return c.act(obs)[:, 0]
    else:

        def acts(obs: np.ndarray) -> np.ndarray:
            out = []
            for o in obs:
                c = _pid(env, cfg)
                c.reset()
                out.append(c.act(o[None])[0, 0])
            return np.array(out)

    ae, ag = acts(obs_e), acts(obs_g)
    for j, s in enumerate(pts):
        s32 = 1.0 - float(np.float32(1.0 - s))  # the controller reads s from float32 obs 10
        kp, ki, kd = (_lerp(s32, xs, tab[k]) for k in ("kp", "ki", "kd"))
        e32, g32 = float(obs_e[j, 9]) * 0.1, float(obs_g[j, 1]) * 0.1
        assert ae[j] == pytest.approx(-(kp * e32 + ki * e32 * dt) / lim, rel=1e-6), s
        assert ag[j] == pytest.approx(kd * g32 / lim, rel=1e-6), s


@pytest.mark.parametrize("mode", ["torque", "angle"])
def test_batch_pid_equals_scalar_pids_with_filters_and_partial_resets(mode):
    """agents.controllers.pid: N rows are N one-row PIDs bit for bit (module docstring), with the
    bending filters on, load relief, saturation, and a reset of some rows mid-way."""
    from agents.controllers import Actuator, PIDConfig, PIDController

    task = gym.make(ENV, action_mode=mode).unwrapped.task
    cfg = PIDConfig.load(load_relief_gain=0.003)
    act = Actuator.from_task(task)
    n = 5
    batch = PIDController(cfg, act, task.dt, n)
    batch.reset(np.array([True, False, False, False, True]))  # before any act: allowed
    np.testing.assert_array_equal(batch.last_cmd, np.zeros(n))
    ones = [PIDController(cfg, act, task.dt, 1) for _ in range(n)]
    rng = np.random.default_rng(0)
    base = rng.uniform(-1, 1, (n, 11)).astype(np.float32)
    base[:, 10] = np.linspace(0.95, 0.05, n)
    for k in range(60):
        if k == 25:
            mask = np.array([True, False, True, False, False])
            batch.reset(mask)
            for j in np.flatnonzero(mask):
                ones[j].reset()
        obs = (base + 0.3 * rng.standard_normal((n, 11))).astype(np.float32)
        if k % 10 == 3:
            obs[:, 9] = 30.0  # saturating error: the anti-windup path
        a = batch.act(obs)
        assert a.shape == (n, 1) and a.dtype == np.float32
        exp = np.concatenate([c.act(o[None]) for c, o in zip(ones, obs)])
        np.testing.assert_array_equal(a, exp)
        np.testing.assert_array_equal(batch.xi, np.concatenate([c.xi for c in ones]))


def test_pid_load_relief_gain_and_schedule_ends():
    """cmd += k_lr a_f on the accelerometer alone; beyond the table the gains are held."""
    from agents.controllers import PIDConfig

    env = gym.make(ENV, action_mode="angle")
    lim = math.radians(env.unwrapped.task.theta2_limit_deg)
    cfg = PIDConfig.load(filter_type="none", filter_attitude=False, load_relief_gain=0.004)
    c = _pid(env, cfg)
    for s in (0.0, 0.4, 1.0):
        c.reset()
        o = _sensor_obs(s, accel=3.0)
        assert c.act(o[None])[0, 0] == pytest.approx(0.004 * float(o[2]) * G0 / lim, rel=1e-6)
    tab = _yaml("pid.yaml")
    assert cfg.gains(-0.5) == (tab["kp"][0], tab["ki"][0], tab["kd"][0])
    assert cfg.gains(1.5) == (tab["kp"][-1], tab["ki"][-1], tab["kd"][-1])


@pytest.fixture(scope="module")
def lqr_angle():
    from agents.controllers import LQRController

    env = gym.make(ENV, action_mode="angle", observation_mode="full_state", dispersion="off")
    return env, LQRController.from_env(env)


def test_lqr_gain_schedule_at_and_between_breakpoints(lqr_angle):
    """The design times are the YAML's, moved inside [0.5 s, t_burn - 0.1 s] (module
    docstring); the gain used at time t is the design gain at a design time and the linear
    interpolation between them, held beyond; the controller's action uses that gain."""
    from flexrocket_env.dynamics import layout as ix

    env, c = lqr_angle
    tab = _yaml("lqr.yaml")
    times = sorted({min(max(t, 0.5), 69.9) for t in tab["schedule_times_s"]})
    np.testing.assert_allclose(c.times, times, rtol=1e-12)
    G = c.gains
    for t in _schedule_points(times):
        exp = np.array([_lerp(t, times, list(G[:, i])) for i in range(G.shape[1])])
        np.testing.assert_allclose(c.gain_at(t), exp, rtol=1e-13, atol=1e-15)
    # the action at time t is theta2_nom - K(t) dx - K_z z (module docstring), dx on theta1
    obs, _ = env.reset(seed=0)
    task = env.unwrapped.task
    lim = math.radians(task.theta2_limit_deg)
    for t in (5.0, 12.5, 33.0):
        y = c.nominal.state_at(t).copy()
        ref = _pitch_reference(t, task, 70.0)
        y[ix.TH1] = ref + 0.01  # a pitch deviation of 0.01 rad only
        o = np.zeros(env.observation_space.shape, np.float32)
        mu = c.mu
        o[:8] = [
            y[ix.X] / 5e4,
            y[ix.Y] / 5e4,
            y[ix.TH1] / (math.pi / 2),
            y[ix.U1] / 2e3,
            y[ix.U2] / 100,
            y[ix.W] / 0.1,
            y[ix.TH2] / lim,
            y[ix.TH2D] / math.radians(task.rate_limit_degps),
        ]
        o[8 : 8 + 2 * mu] = np.concatenate(
            [y[ix.NQ0 : ix.NQ0 + mu] / 0.1, y[ix.NQ0 + mu : ix.NQ0 + 2 * mu]]
        )
        o[8 + 2 * mu :] = [ref / (math.pi / 2), -0.1, (70.0 - t) / 70.0]
        c.reset()
        yr, refr, tr = (v[0] for v in c.state_from_obs(o[None]))
        k = np.array([_lerp(tr, times, list(G[:, i])) for i in range(G.shape[1])])
        ynom = c.nominal.state_at(tr)
        dx = yr[c._kernel_idx] - ynom[c._kernel_idx]
        dx[0] = yr[ix.TH1] - refr
        z = c.dt * dx[0]
        cmd = min(max(ynom[ix.TH2] - k[:-1] @ dx - k[-1] * z, -lim), lim)
        assert c.act(o[None])[0, 0] == pytest.approx(cmd / lim, rel=1e-6, abs=1e-7)


# -- dispersion draws ----------------------------------------------------------------------
N_DRAWS = 1500
# KS tests at alpha = 1e-4 (fixed seeds, so each is deterministic; a correct draw passes a
# random seed with probability 1 - 1e-4, while a range wrong by 5 % of its width shifts the
# KS distance by ~0.05 against a critical value 1.9 / sqrt(1500) = 0.05 and a range wrong by
# 10 % fails surely); means within 4.5 standard errors; the sign of the wind and gust is a
# fair coin (binomial, 4.5 sigma).
ALPHA = 1e-4


def _uniform_ok(x: np.ndarray, lo: float, hi: float) -> None:
    x = np.asarray(x)
    assert x.min() >= lo and x.max() <= hi, (x.min(), x.max(), lo, hi)
    assert stats.kstest(x, stats.uniform(lo, hi - lo).cdf).pvalue > ALPHA, (lo, hi)
    se = (hi - lo) / math.sqrt(12 * len(x))
    assert abs(x.mean() - 0.5 * (lo + hi)) < 4.5 * se


def _fair_sign(x: np.ndarray) -> None:
    n = len(x)
    assert abs((x > 0).sum() - n / 2) < 4.5 * math.sqrt(n / 4)


def _draws(level: str, n: int = N_DRAWS) -> list[dict]:
    env = gym.make(ENV, dispersion=level)
    env.reset(seed=123)
    out = [_episode_draws(env)]
    for _ in range(n - 1):
        env.reset()
        out.append(_episode_draws(env))
    return out


@pytest.mark.parametrize("level, gain", [("nominal", 1.0), ("dispersed", 1.5)])
def test_planar_wind_and_gust_draws(level, gain):
    """task.py docstring: wind peak U(0.5, 1) x 20 m/s (x 1.5 dispersed), random sign,
    height U(8, 14) km, width 4 km; gust U(0.5, 1) x 10 m/s, random sign, start U(30, 36) s,
    duration U(2, 4) s; sensor noise 1e-3, 1e-3, 0.05 (x 2 dispersed)."""
    d = _draws(level)
    col = {k: np.array([x[k] for x in d]) for k in d[0] if k not in ("p", "p0", "offsets", "index")}
    _uniform_ok(np.abs(col["wind_peak_mps"]), 10.0 * gain, 20.0 * gain)
    _fair_sign(col["wind_peak_mps"])
    _uniform_ok(col["wind_peak_height_m"], 8e3, 14e3)
    assert (col["wind_width_m"] == 4e3).all()
    _uniform_ok(np.abs(col["gust_amplitude_mps"]), 5.0 * gain, 10.0 * gain)
    _fair_sign(col["gust_amplitude_mps"])
    _uniform_ok(col["gust_start_s"], 30.0, 36.0)
    _uniform_ok(col["gust_duration_s"], 2.0, 4.0)
    noise = 2.0 if level == "dispersed" else 1.0
    assert (col["gyro_noise_radps"] == 1e-3 * noise).all()
    assert (col["attitude_noise_rad"] == 1e-3 * noise).all()
    assert (col["accel_noise_mps2"] == 0.05 * noise).all()
    # the signs are independent of each other
    both = np.sign(col["wind_peak_mps"]) * np.sign(col["gust_amplitude_mps"])
    _fair_sign(both)


def test_planar_vehicle_dispersions():
    """At 'dispersed': EI x U(0.85, 1.15) (every modal stiffness by the same factor), modal
    damping + U(0, 0.02) per mode on top of the structural 1 %, mass flow and Isp x U(0.98,
    1.02) (thrust by their product), (cy_alpha, cm_alpha) x one U(0.85, 1.15), (cx0, cx_alpha)
    x one U(0.9, 1.1), sensor station 0.5 L + U(-0.03, 0.03) L; at 'nominal' none of these."""
    d = _draws("dispersed")
    ix = d[0]["index"]
    o = d[0]["offsets"]
    p0 = d[0]["p0"]
    P = np.array([x["p"] for x in d])
    k = P[:, o["K"]] / p0[o["K"]]
    np.testing.assert_allclose(k[:, 1], k[:, 0], rtol=1e-14)
    _uniform_ok(k[:, 0], 0.85, 1.15)
    zeta0 = p0[o["ZETA"]] + 0.01
    for i in range(P[:, o["ZETA"]].shape[1]):
        _uniform_ok(P[:, o["ZETA"]][:, i] - zeta0[i], 0.0, 0.02)
    flow = P[:, ix.MFLOW] / p0[ix.MFLOW]
    _uniform_ok(flow, 0.98, 1.02)
    _uniform_ok(P[:, ix.THRUST] / p0[ix.THRUST] / flow, 0.98, 1.02)  # Isp
    cn = P[:, ix.CYA] / p0[ix.CYA]
    np.testing.assert_allclose(P[:, ix.CMA] / p0[ix.CMA], cn, rtol=1e-14)
    _uniform_ok(cn, 0.85, 1.15)
    ca = P[:, ix.CX0] / p0[ix.CX0]
    np.testing.assert_allclose(P[:, ix.CXA] / p0[ix.CXA], ca, rtol=1e-14)
    _uniform_ok(ca, 0.9, 1.1)
    L = load_vehicle("paper_high_flex").body.length_m
    _uniform_ok(np.array([x["sensor_station_m"] for x in d]) / L, 0.47, 0.53)
    # every drawn quantity is drawn independently of every other (one uniform each): all
    # pairwise correlations within 4.5 standard errors 1 / sqrt(n) of 0
    zadd = P[:, o["ZETA"]] - zeta0
    cols = [k[:, 0], zadd[:, 0], zadd[:, 1], flow, P[:, ix.THRUST] / p0[ix.THRUST] / flow]
    cols += [cn, ca, np.array([x["sensor_station_m"] for x in d])]
    cols += [np.array([x[n] for x in d]) for n in ("wind_peak_mps", "gust_start_s")]
    r = np.corrcoef(np.array(cols))
    off = np.abs(r[~np.eye(len(cols), dtype=bool)])
    assert off.max() < 4.5 / math.sqrt(len(d)), off.max()
    # nominal: the vehicle is the nominal one plus the structural damping
    dn = _draws("nominal", 50)
    pn = p0.copy()
    pn[o["ZETA"]] += 0.01
    for x in dn:
        np.testing.assert_array_equal(x["p"], pn)
        assert x["sensor_station_m"] == 0.5 * L


@pytest.mark.parametrize(
    "value, ok", [(0.0, True), (1.0, True), (-1e-300, False), (np.nextafter(1.0, 2.0), False)]
)
def test_modal_damping_override_range_is_closed(value, ok):
    """``modal_damping_add_<i>`` accepts [0, 1], both ends included (task.py)."""
    env = gym.make(ENV, dispersion="off")
    ov = {"dispersion": {"modal_damping_add_2": value}}
    if ok:
        env.reset(seed=0, options=ov)
    else:
        with pytest.raises(ValueError, match=r"modal_damping_add_2: .* out of range, allowed \[0"):
            env.reset(seed=0, options=ov)


@pytest.mark.parametrize(
    "ov, match",
    [
        ({"gust_amplitude": 1.0}, r"'gust_amplitude': unknown; allowed: \['wind_peak_mps'"),
        ({"wind_peak_mps": True}, r"wind_peak_mps: must be a number, got True"),
        ({"wind_peak_mps": "5"}, r"wind_peak_mps: must be a number, got '5'"),
        ({"wind_peak_mps": np.nextafter(200.0, 300.0)}, r"out of range, allowed \[-200.0, 200.0\]"),
        ({"wind_peak_mps": np.nextafter(-200.0, -300.0)}, r"out of range, allowed \[-200.0"),
        ({"wind_peak_mps": math.nan}, r"wind_peak_mps: nan is out of range"),
        (
            {"stiffness_factor": 0.0},
            r"stiffness_factor: 0.0 is out of range, allowed \(0.0, 10.0\]",
        ),
        ({"modal_damping_add_3": 0.0}, r"'modal_damping_add_3': unknown"),  # mu = 2
        ([("wind_peak_mps", 1.0)], r"must be a mapping of episode parameters, got list"),
    ],
)
def test_episode_override_errors(ov, match):
    """reset(options={"dispersion": ...}): the key or value at fault and the allowed range."""
    env = gym.make(ENV)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options={"dispersion": ov})
    for ok in (200.0, -200.0, 0.0):  # both ends of a closed range are allowed
        env.reset(seed=0, options={"dispersion": {"wind_peak_mps": ok}})
    env.reset(seed=0, options={"dispersion": {"stiffness_factor": 10.0}})


@pytest.mark.parametrize("name", ["stiffness", "modal_damping_add_x", "abcdefghijklmnopqr12"])
def test_unknown_episode_parameter_names_are_errors(name):
    """The range lookup the Monte Carlo specs use (``task.parameter_range``): an unknown name
    (also one shaped like ``modal_damping_add_<i>`` without the prefix or the number) raises,
    naming it and the allowed names."""
    from flexrocket_env.envs.task import parameter_range

    with pytest.raises(ValueError, match=rf"{name}: unknown episode parameter; allowed: \['wind"):
        parameter_range(name)
    assert parameter_range("modal_damping_add_7") == (0.0, 1.0, False)
    assert parameter_range("isp_factor") == (0.0, 2.0, True)
    assert parameter_range("wind_peak_mps") == (-200.0, 200.0, False)


def test_3d_draws():
    """task3d.py docstring: azimuths U(0, 360) deg, magnitudes U(0.5, 1) x (20, 10) m/s
    (positive: the azimuth carries the direction), at 'dispersed' x 1.5, and mass flow x
    U(0.98, 1.02), EI x U(0.85, 1.15)."""
    env = gym.make(ENV3, dispersion="dispersed")
    env.reset(seed=7)
    rows = [_episode_draws3d(env)]
    for _ in range(N_DRAWS - 1):
        env.reset()
        rows.append(_episode_draws3d(env))
    c = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    _uniform_ok(c["WAZ"], 0.0, 2 * math.pi)
    _uniform_ok(c["GAZ"], 0.0, 2 * math.pi)
    _uniform_ok(c["WPK"], 15.0, 30.0)
    _uniform_ok(c["GAMP"], 7.5, 15.0)
    _uniform_ok(c["WH"], 8e3, 14e3)
    _uniform_ok(c["GT0"], 30.0, 36.0)
    _uniform_ok(c["GDUR"], 2.0, 4.0)
    _uniform_ok(c["FLOW"], 0.98, 1.02)
    _uniform_ok(c["EI"], 0.85, 1.15)
    assert (c["NG"] == 2e-3).all() and (c["NA"] == 2e-3).all() and (c["NF"] == 0.1).all()
    r = np.corrcoef(np.array([v for k, v in c.items() if k not in ("NG", "NA", "NF", "WSIG")]))
    assert np.abs(r[~np.eye(len(r), dtype=bool)]).max() < 4.5 / math.sqrt(N_DRAWS)


# -- the controllers' output stage -----------------------------------------------------------
def test_servo_torque_and_output_stage_follow_the_documented_law():
    """README: tau = J2 wn^2 (cmd - theta2) - 2 zeta J2 wn theta2_dot, as a scaled action
    clipped to [-1, 1] (torque mode); cmd / limit in angle mode.  Non-default wn, zeta, J2
    and limits, values inside and beyond the clip, both signs, arrays."""
    from dataclasses import replace

    from agents.controllers.common import Actuator, output_stage, servo_torque
    from flexrocket_env.envs.task import make_task

    act = replace(
        Actuator.from_task(make_task(action_mode="torque")),
        nozzle_inertia_kgm2=37.0,
        torque_limit_Nm=1500.0,
        theta2_limit_rad=0.09,
    )
    wn, zeta = 31.0, 0.55
    cmd = np.array([0.01, -0.02, 0.05, -0.05, 0.0, 0.003])
    th2 = np.array([0.004, 0.01, -0.04, 0.04, 0.0, -0.001])
    th2d = np.array([0.02, -0.1, 0.3, -0.3, 0.05, 0.0])
    tau = 37.0 * 31.0**2 * (cmd - th2) - 2 * 0.55 * 37.0 * 31.0 * th2d
    want = np.clip(tau / 1500.0, -1.0, 1.0)
    assert (np.abs(tau / 1500.0) > 1).any() and (np.abs(tau / 1500.0) < 1).any()
    np.testing.assert_allclose(servo_torque(cmd, th2, th2d, act, wn, zeta), want, rtol=1e-14)
    np.testing.assert_allclose(output_stage(cmd, th2, th2d, act, wn, zeta), want, rtol=1e-14)
    angle = replace(act, action_mode="angle")
    np.testing.assert_allclose(output_stage(cmd, th2, th2d, angle, wn, zeta), cmd / 0.09)
    # exactly at the clip: the limit itself
    at = 1500.0 / (37.0 * 31.0**2)
    assert servo_torque(at, 0.0, 0.0, act, wn, zeta) == pytest.approx(1.0, rel=1e-15)


def test_pid_bending_filter_per_action_mode():
    """configs/baselines/pid.yaml: the angle mode filters at filter_hz / filter_zeta, the
    torque mode at torque_mode_filter_hz / _zeta (2nd-order low-pass, |H(j wn)| = 1 / (2
    zeta), Tustin at 50 Hz prewarped at the corner); a notch's depth is |H| at its centre."""
    from agents.controllers import PIDConfig
    from agents.controllers.pid import bending_filter

    def gain(tf, hz: float, dt: float = 0.02) -> float:
        return float(abs(tf(np.exp(2j * math.pi * hz * dt))))

    cfg = PIDConfig.load()
    raw = _yaml("pid.yaml")
    fa, fz = raw["filter_hz"], raw["filter_zeta"]
    ta, tz = raw["torque_mode_filter_hz"], raw["torque_mode_filter_zeta"]
    assert (fa, fz) != (ta, tz)
    angle, torque = bending_filter(cfg, 0.02, "angle"), bending_filter(cfg, 0.02, "torque")
    assert gain(angle, fa) == pytest.approx(1 / (2 * fz), rel=1e-6)
    assert gain(torque, ta) == pytest.approx(1 / (2 * tz), rel=1e-6)
    assert gain(angle, 0.0) == pytest.approx(1.0) and gain(torque, 0.0) == pytest.approx(1.0)
    notch = PIDConfig.load(filter_type="notch", notch_depth=0.25)
    assert gain(bending_filter(notch, 0.02, "angle"), fa) == pytest.approx(0.25, rel=1e-6)


def test_pid_integrates_when_not_saturated_and_holds_only_into_saturation():
    """Conditional integration: unsaturated, xi moves by ki e dt each step, either sign of
    e; saturated, it holds when integrating further into the stop."""
    from agents.controllers import PIDConfig, PIDController
    from agents.controllers.common import Actuator
    from flexrocket_env.envs.task import make_task

    cfg = PIDConfig.load(filter_attitude=False, integrator_limit_deg=30.0)
    c = PIDController(cfg, Actuator.from_task(make_task(action_mode="angle")), 0.02)
    s = 0.4
    ki = float(np.interp(s, cfg.schedule_burn_fraction, cfg.ki))
    assert ki > 0
    for e in (0.002, -0.002):  # well inside the 6 deg stop
        c.reset()
        xi0 = c.xi[0]
        c.command(_sensor_obs(s, e=e)[None])
        assert c.xi[0] - xi0 == pytest.approx(ki * e * 0.02, rel=1e-6)
    # saturated positive (e < 0 gives a positive command): winding on is held ...
    c.reset()
    c.xi[:] = -0.02  # integrator state pushing the command up
    cmd = c.command(_sensor_obs(s, e=-0.5)[None])
    assert cmd[0] == pytest.approx(math.radians(6.0)) and c.xi[0] == -0.02
    # ... and an error of the other sign (off the stop) integrates again
    c.command(_sensor_obs(s, e=0.001)[None])
    assert c.xi[0] == pytest.approx(-0.02 + ki * 0.001 * 0.02, rel=1e-9)
