"""JIT-compiled per-rocket work of one control step: actuator, RK4, sensors, reward, end.

Everything the env does per step for one rocket is :func:`_step_one`; :func:`step_serial` and
:func:`step_parallel` run it over the rows of the batch (the parallel one with numba threads),
so the single env (N = 1, serial) and the vector env (parallel) run the same code.  The
dynamics are :func:`flexrocket_env.dynamics.integrators.rk4_step` (the order-n kernel,
:func:`flexrocket_env.dynamics.kernel.rhs`): nothing here is a copy of the physics, only the
env's adapter (actuator model, wind, sensor model, reward and termination) around it.

Array layouts (indices below): ``C`` task constants (float64), ``D`` per-rocket episode
constants drawn at reset (float64, (N, nd)), ``info`` per-rocket diagnostics (float64,
(N, NI)), ``terms`` reward terms (float64, (N, NR)).
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import layout as ix
from ..dynamics._jit import njit, prange
from ..dynamics.integrators import rk4_step
from ..dynamics.kernel import rhs
from ..dynamics.loads import air_data

# -- task constants C ------------------------------------------------------------------------
(
    C_DT,
    C_H,
    C_NSUB,
    C_ANGLE,
    C_TAUMAX,
    C_TH2LIM,
    C_RATELIM,
    C_WN,
    C_ACCMAX,
    C_TV,
    C_TK,
    C_KICK,
    C_THF,
    C_PSHAPE,
    C_TB,
    C_QALIM,
    C_MLIM,
    C_ELIM,
    C_WTRACK,
    C_ESCALE,
    C_WLOAD,
    C_WBEND,
    C_WEFF,
    C_WSUCC,
    C_FULL,
    C_CLIP,
    NC,
) = range(27)

# -- per-rocket episode constants D (then 3 blocks of mu: slope, phi, root-moment coefficient)
(D_WPK, D_WH, D_WSIG, D_GAMP, D_GT0, D_GDUR, D_XS, D_NG, D_NA, D_NF, ND0) = range(11)

# -- diagnostics ---------------------------------------------------------------------------
(
    I_T,
    I_TH1,
    I_REF,
    I_ERR,
    I_QBAR,
    I_ALPHA,
    I_QALPHA,
    I_MROOT,
    I_TAU,
    I_TH2,
    I_TH2D,
    I_ALT,
    I_SPEED,
    I_WIND,
    I_TIP,
    I_XDOWN,
    NI,
) = range(17)
INFO_NAMES = (
    "time_s",
    "theta1_rad",
    "pitch_ref_rad",
    "pitch_error_rad",
    "qbar_Pa",
    "alpha_rad",
    "qalpha_Pa_rad",
    "root_moment_Nm",
    "gimbal_torque_Nm",
    "theta2_rad",
    "theta2_rate_radps",
    "altitude_m",
    "speed_mps",
    "wind_mps",
    "tip_deflection_m",
    "downrange_m",
)

# -- reward terms --------------------------------------------------------------------------
R_TRACK, R_LOAD, R_BEND, R_EFFORT, R_SUCCESS, NR = range(6)
REWARD_NAMES = (
    "reward_tracking",
    "reward_load",
    "reward_bending",
    "reward_effort",
    "reward_success",
)

# -- end codes -----------------------------------------------------------------------------
END_NONE, END_SUCCESS, END_BENDING, END_LOAD, END_ATTITUDE, END_GROUND, END_DIVERGED = range(7)
END_REASONS = (
    "",
    "burnout",
    "bending_moment_limit",
    "aero_load_limit",
    "attitude_error_limit",
    "ground_impact",
    "diverged",
)

#: observation sizes
N_OBS_SENSORS = 11


def n_obs_full(mu: int) -> int:
    """Length of the ``full_state`` observation for ``mu`` modes."""
    return ix.state_size(mu) + 3


# -- counter-based Gaussian noise (reproducible, independent of the batch layout) ---------
@njit
def _mix64(z: np.uint64) -> np.uint64:
    # splitmix64 finaliser
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit
def _uniform(seed: np.uint64, counter: np.uint64) -> float:
    z = _mix64(seed + counter * np.uint64(0x9E3779B97F4A7C15))
    return (float(z >> np.uint64(11)) + 0.5) * (1.0 / 9007199254740992.0)


@njit
def _gauss(seed: np.uint64, step: int, channel: int) -> float:
    """Standard normal sample number ``channel`` of control step ``step`` (Box-Muller)."""
    base = np.uint64(step) * np.uint64(16) + np.uint64(2 * channel)
    u1 = _uniform(seed, base)
    u2 = _uniform(seed, base + np.uint64(1))
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


# -- task pieces ---------------------------------------------------------------------------
@njit
def pitch_reference(t: float, C: np.ndarray) -> float:
    """Pitch program theta_ref(t) (rad): vertical, linear kick, then a power-law turn."""
    tv, tk, tb = C[C_TV], C[C_TK], C[C_TB]
    th0 = 0.5 * math.pi
    thk = th0 - C[C_KICK]
    if t < tv:
        return th0
    if t < tk:
        return th0 - C[C_KICK] * (t - tv) / (tk - tv)
    s = min((t - tk) / (tb - tk), 1.0) if tb > tk else 1.0
    return thk + (C[C_THF] - thk) * s ** C[C_PSHAPE]


@njit
def wind_speed(height: float, t: float, d: np.ndarray) -> float:
    """Horizontal wind (m/s, +X): Gaussian-in-height profile plus a 1-cosine gust in time."""
    w = 0.0  # a width of 0 means no wind profile (as a gust duration of 0 means no gust)
    if d[D_WSIG] > 0.0:
        z = (height - d[D_WH]) / d[D_WSIG]
        w = d[D_WPK] * math.exp(-0.5 * z * z)
    dt = t - d[D_GT0]
    if d[D_GDUR] > 0.0 and 0.0 <= dt < d[D_GDUR]:
        w += d[D_GAMP] * 0.5 * (1.0 - math.cos(2.0 * math.pi * dt / d[D_GDUR]))
    return w


@njit
def _servo_accel(th2: float, th2d: float, cmd: float, C: np.ndarray) -> float:
    """theta2_ddot of the angle servo, held over one control step (rad/s^2).

    Critically damped second order towards ``cmd`` (natural frequency C_WN), then limited in
    acceleration, in the rate reached at the end of the step, and so that the angle at the end
    of the step stays inside the stops.
    """
    dt, wn = C[C_DT], C[C_WN]
    a = wn * wn * (cmd - th2) - 2.0 * wn * th2d
    amax = C[C_ACCMAX]
    a = min(max(a, -amax), amax)
    rl = C[C_RATELIM]
    a = min(max(a, (-rl - th2d) / dt), (rl - th2d) / dt)
    lim = C[C_TH2LIM]
    hi = 2.0 * (lim - th2 - th2d * dt) / (dt * dt)
    lo = 2.0 * (-lim - th2 - th2d * dt) / (dt * dt)
    return min(max(a, lo), hi)


@njit
def _measure(
    r: int,
    Y: np.ndarray,
    Tm: np.ndarray,
    P: np.ndarray,
    D: np.ndarray,
    seeds: np.ndarray,
    steps: np.ndarray,
    C: np.ndarray,
    u: float,
    tau: float,
    wind: float,
    dy: np.ndarray,
    obs: np.ndarray,
    info: np.ndarray,
) -> None:
    """Observation and diagnostics of rocket ``r`` at its current state; ``dy`` is scratch."""
    y, p, d = Y[r], P[r], D[r]
    t = Tm[r]
    mu = int(p[ix.MU])
    q0, qd0 = ix.NQ0, ix.NQ0 + mu
    mode = ix.MODE_ACCEL if C[C_ANGLE] != 0.0 else ix.MODE_TORQUE
    # state derivative at the sample for the accelerometer, with the input held over the step
    rhs(t, y, p, mode, u, wind, dy)
    qbar, alpha, _a1, _a2 = air_data(y, p, wind)
    slope = 0.0
    slope_rate = 0.0
    defl = 0.0
    defl_acc = 0.0
    mroot = 0.0
    tip = 0.0
    for i in range(mu):
        slope += d[ND0 + i] * y[q0 + i]
        slope_rate += d[ND0 + i] * y[qd0 + i]
        defl += d[ND0 + mu + i] * y[q0 + i]
        defl_acc += d[ND0 + mu + i] * dy[qd0 + i]
        mroot += d[ND0 + 2 * mu + i] * y[q0 + i]
        tip += p[ix.P0 + 4 * mu + i] * y[q0 + i]
    th1, w = y[ix.TH1], y[ix.W]
    ref = pitch_reference(t, C)
    k = int(steps[r])
    s = seeds[r]
    att = th1 + slope + d[D_NA] * _gauss(s, k, 0)
    gyro = w + slope_rate + d[D_NG] * _gauss(s, k, 1)
    # lateral specific force at the station: a_O2 + alpha x_s - w^2 d + d_ddot - g_y1
    aO2 = dy[ix.U2] + w * y[ix.U1]
    fy = (
        aO2
        + dy[ix.W] * d[D_XS]
        - w * w * defl
        + defl_acc
        + p[ix.G] * math.cos(th1)
        + d[D_NF] * _gauss(s, k, 2)
    )
    speed = math.sqrt(y[ix.U1] * y[ix.U1] + y[ix.U2] * y[ix.U2])
    clip = C[C_CLIP]
    if C[C_FULL] == 0.0:
        obs[0] = att / (0.5 * math.pi)
        obs[1] = gyro / 0.1
        obs[2] = fy / 9.80665
        obs[3] = y[ix.Y] / 5.0e4
        obs[4] = speed / 2.0e3
        obs[5] = qbar / 6.0e4
        obs[6] = y[ix.TH2] / C[C_TH2LIM]
        obs[7] = y[ix.TH2D] / C[C_RATELIM]
        obs[8] = ref / (0.5 * math.pi)
        obs[9] = (ref - att) / 0.1
        obs[10] = (C[C_TB] - t) / C[C_TB]
        nobs = N_OBS_SENSORS
    else:
        obs[0] = y[ix.X] / 5.0e4
        obs[1] = y[ix.Y] / 5.0e4
        obs[2] = th1 / (0.5 * math.pi)
        obs[3] = y[ix.U1] / 2.0e3
        obs[4] = y[ix.U2] / 100.0
        obs[5] = w / 0.1
        obs[6] = y[ix.TH2] / C[C_TH2LIM]
        obs[7] = y[ix.TH2D] / C[C_RATELIM]
        for i in range(mu):
            obs[8 + i] = y[q0 + i] / 0.1
            obs[8 + mu + i] = y[qd0 + i] / 1.0
        j = 8 + 2 * mu
        obs[j] = ref / (0.5 * math.pi)
        obs[j + 1] = (ref - th1) / 0.1
        obs[j + 2] = (C[C_TB] - t) / C[C_TB]
        nobs = j + 3
    for j in range(nobs):
        v = obs[j]
        if v != v:  # never expected (states are checked finite); keep the space's contract
            v = 0.0
        obs[j] = min(max(v, -clip), clip)
    info[I_T] = t
    info[I_TH1] = th1
    info[I_REF] = ref
    info[I_ERR] = ref - th1
    info[I_QBAR] = qbar
    info[I_ALPHA] = alpha
    info[I_QALPHA] = qbar * abs(alpha)
    info[I_MROOT] = mroot
    info[I_TAU] = tau
    info[I_TH2] = y[ix.TH2]
    info[I_TH2D] = y[ix.TH2D]
    info[I_ALT] = y[ix.Y]
    info[I_SPEED] = speed
    info[I_WIND] = wind
    info[I_TIP] = tip
    info[I_XDOWN] = y[ix.X]


@njit
def _finite_row(y: np.ndarray) -> bool:
    for j in range(y.shape[0]):
        if not math.isfinite(y[j]):
            return False
    return True


@njit
def reward_and_end(
    ok: bool,
    err: float,
    qalpha: float,
    mroot: float,
    effort2: float,
    height: float,
    t: float,
    C: np.ndarray,
    tm: np.ndarray,
) -> tuple[int, float]:
    """Reward terms (into ``tm``), end code and reward of one step (planar and 3-D env).

    ``err``: attitude error (rad); ``qalpha`` (Pa rad); ``mroot``: root bending moment (N m);
    ``effort2``: sum over the gimbal axes of (tau / torque limit)^2; ``height`` (m) and ``t``
    (s) after the step; ``ok``: False if the step diverged.  The load and bending ratios are
    capped at 10 (the effort at 100) and a NaN error earns no tracking reward, so the reward
    is finite whatever the state.
    """
    e = err / C[C_ESCALE]
    tm[R_TRACK] = C[C_WTRACK] * math.exp(-e * e) if e == e else 0.0
    x = min(qalpha / C[C_QALIM], 10.0)
    if x != x:
        x = 10.0
    tm[R_LOAD] = -C[C_WLOAD] * x * x
    x = min(abs(mroot) / C[C_MLIM], 10.0)
    if x != x:
        x = 10.0
    tm[R_BEND] = -C[C_WBEND] * x * x
    x = min(effort2, 100.0)
    if x != x:
        x = 100.0
    tm[R_EFFORT] = -C[C_WEFF] * x
    c = END_NONE
    if not ok:
        c = END_DIVERGED
    elif abs(mroot) > C[C_MLIM]:
        c = END_BENDING
    elif qalpha > C[C_QALIM]:
        c = END_LOAD
    elif abs(err) > C[C_ELIM]:
        c = END_ATTITUDE
    elif height < -1.0:
        c = END_GROUND
    elif t >= C[C_TB] - 1e-9:
        c = END_SUCCESS
    tm[R_SUCCESS] = C[C_WSUCC] if c == END_SUCCESS else 0.0
    return c, tm[R_TRACK] + tm[R_LOAD] + tm[R_BEND] + tm[R_EFFORT] + tm[R_SUCCESS]


@njit
def _step_one(
    r: int,
    action: np.ndarray,
    Y: np.ndarray,
    Tm: np.ndarray,
    P: np.ndarray,
    D: np.ndarray,
    seeds: np.ndarray,
    steps: np.ndarray,
    C: np.ndarray,
    obs: np.ndarray,
    info: np.ndarray,
    terms: np.ndarray,
    reward: np.ndarray,
    code: np.ndarray,
) -> None:
    y, p, d = Y[r], P[r], D[r]
    n = y.shape[0]
    mu = int(p[ix.MU])
    k = np.empty((5, n))
    ynew = np.empty(n)
    ysave = y.copy()
    t0 = Tm[r]
    a = min(max(action[r], -1.0), 1.0)
    wind = wind_speed(y[ix.Y], t0, d)
    if C[C_ANGLE] != 0.0:
        mode = ix.MODE_ACCEL
        u = _servo_accel(y[ix.TH2], y[ix.TH2D], a * C[C_TH2LIM], C)
    else:
        mode = ix.MODE_TORQUE
        u = a * C[C_TAUMAX]
    h = C[C_H]
    nsub = int(C[C_NSUB])
    rl = C[C_RATELIM]
    acc = 0.0
    ok = True
    for s in range(nsub):
        acc += rk4_step(t0 + s * h, y, p, mode, u, u, u, wind, h, ynew, k)
        if not _finite_row(ynew):
            ok = False
            break
        for j in range(n):
            y[j] = ynew[j]
        if mode == ix.MODE_TORQUE:  # actuator rate saturation (inelastic, like the stop)
            if y[ix.TH2D] > rl:
                y[ix.TH2D] = rl
            elif y[ix.TH2D] < -rl:
                y[ix.TH2D] = -rl
    tau = acc / nsub
    if ok:
        for i in range(mu):  # small-deflection validity of the modal model
            if abs(y[ix.NQ0 + i]) > p[ix.L]:
                ok = False
    if not ok:
        for j in range(n):
            y[j] = ysave[j]
        if not math.isfinite(tau):
            tau = 0.0
    else:
        Tm[r] = t0 + C[C_DT]
    steps[r] += 1
    _measure(r, Y, Tm, P, D, seeds, steps, C, u, tau, wind, ynew, obs[r], info[r])
    inf = info[r]
    x = abs(tau) / C[C_TAUMAX]
    code[r], reward[r] = reward_and_end(
        ok, inf[I_ERR], inf[I_QALPHA], inf[I_MROOT], x * x, y[ix.Y], Tm[r], C, terms[r]
    )


@njit
def step_serial(action, Y, Tm, P, D, seeds, steps, C, obs, info, terms, reward, code):  # noqa: ANN001
    """One control step of every rocket, one thread (small batches, the single env)."""
    for r in range(Y.shape[0]):
        _step_one(r, action, Y, Tm, P, D, seeds, steps, C, obs, info, terms, reward, code)


@njit(parallel=True)
def step_parallel(action, Y, Tm, P, D, seeds, steps, C, obs, info, terms, reward, code):  # noqa: ANN001
    """One control step of every rocket, numba threads over the rows."""
    for r in prange(Y.shape[0]):
        _step_one(r, action, Y, Tm, P, D, seeds, steps, C, obs, info, terms, reward, code)


@njit
def observe_rows(rows, Y, Tm, P, D, seeds, steps, C, obs, info):  # noqa: ANN001
    """Observation and diagnostics of the given rows at their current state (after reset)."""
    n = Y.shape[1]
    dy = np.empty(n)
    for j in range(rows.shape[0]):
        r = rows[j]
        wind = wind_speed(Y[r, ix.Y], Tm[r], D[r])
        _measure(r, Y, Tm, P, D, seeds, steps, C, 0.0, 0.0, wind, dy, obs[r], info[r])
