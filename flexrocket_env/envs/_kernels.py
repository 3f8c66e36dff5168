"""JIT-compiled per-rocket work of one control step: actuator, RK4, sensors, reward, end.

Everything the env does per step for one rocket is :func:`_step_one`; :func:`step_serial` and
:func:`step_parallel` run it over the rows of the batch (the parallel one with numba threads),
so the single env (N = 1, serial) and the vector env (parallel) run the same code.  The
dynamics are :func:`flexrocket_env.dynamics.integrators.rk4_stages` (the order-n kernel,
:func:`flexrocket_env.dynamics.kernel.rhs`): nothing here is a copy of the physics, only the
env's adapter (actuator model, wind, sensor model, reward and termination) around it.

Array layouts are declared in :mod:`flexrocket_env.records` and read here through the
generated index namedtuples (numba freezes them as constants): ``C`` task constants
(:data:`~flexrocket_env.records.TASK`, index ``T``), ``D`` per-rocket episode constants drawn
at reset (:data:`~flexrocket_env.records.EPISODE`, ``E``), ``info`` diagnostics
(:data:`~flexrocket_env.records.INFO`, ``I``), ``terms`` reward terms
(:data:`~flexrocket_env.records.REWARDS`, ``R``), observations
(:data:`~flexrocket_env.records.SENSORS`, :data:`~flexrocket_env.records.FULL_STATE`) and end
codes (:data:`~flexrocket_env.records.ENDS`).  The batch travels as one :class:`Batch`.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from ..dynamics import layout as ix
from ..dynamics._jit import njit, prange
from ..dynamics.integrators import rk4_stages
from ..dynamics.kernel import rhs
from ..dynamics.loads import aero_air_data, air_data
from ..dynamics.section_loads import max_load, station_moments
from ..records import (
    END_REASONS,
    ENDS,
    EPISODE,
    FULL_STATE,
    INFO,
    INFO_V1,
    REWARDS,
    SENSORS,
    TASK,
)

__all__ = [
    "Batch",
    "Stations",
    "END_REASONS",
    "INFO_NAMES",
    "REWARD_NAMES",
    "N_OBS_SENSORS",
    "n_obs_full",
]

# generated indices (records): C[T.dt_s], D[E.wind_peak_mps], info[IN.time_s], terms[R...]
T, E, IN, R, END = TASK.at, EPISODE.at, INFO.at, REWARDS.at, ENDS.at
IN1 = INFO_V1.at  # the v1 row: the v0 row, then the station loads
EB = EPISODE.blocks
OS, OS_SCALE = SENSORS.at, SENSORS.scale  # sensors observation: index, numeric scale
OF, OF_SCALE, OFB = FULL_STATE.at, FULL_STATE.scale, FULL_STATE.blocks
OF_END = FULL_STATE.size_poly
NR = len(REWARDS)
bs = ix.block_start

INFO_NAMES = INFO.names
REWARD_NAMES = REWARDS.names

#: observation sizes
N_OBS_SENSORS = len(SENSORS)


def n_obs_full(mu: int) -> int:
    """Length of the ``full_state`` observation for ``mu`` modes."""
    return FULL_STATE.size(mu)


#: the per-rocket arrays of a batch of N rockets (one argument to the step kernels)
Batch = namedtuple(  # noqa: PYI024
    "Batch", ("Y", "T", "P", "D", "seeds", "steps", "obs", "info", "terms", "reward", "code")
)


#: the station-load tables of a planar core (after the Batch in the step kernels): ``STAB``
#: (K, :func:`~flexrocket_env.dynamics.section_loads.station_columns`) per-station integrals
#: (:func:`~flexrocket_env.dynamics.section_loads.station_table`), ``ALLOW`` (K,) allowable
#: moments (N m).  K = 0 (v0): no station loads.
Stations = namedtuple("Stations", ("STAB", "ALLOW"))  # noqa: PYI024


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
    tv, tk, tb = C[T.pitch_vertical_s], C[T.pitch_kick_end_s], C[T.burn_time_s]
    th0 = 0.5 * math.pi
    thk = th0 - C[T.pitch_kick_rad]
    if t < tv:
        return th0
    if t < tk:
        return th0 - C[T.pitch_kick_rad] * (t - tv) / (tk - tv)
    s = min((t - tk) / (tb - tk), 1.0) if tb > tk else 1.0
    return thk + (C[T.pitch_final_rad] - thk) * s ** C[T.pitch_shape]


@njit
def wind_speed(height: float, t: float, d: np.ndarray) -> float:
    """Horizontal wind (m/s, +X): Gaussian-in-height profile plus a 1-cosine gust in time."""
    w = 0.0  # a width of 0 means no wind profile (as a gust duration of 0 means no gust)
    if d[E.wind_width_m] > 0.0:
        z = (height - d[E.wind_peak_height_m]) / d[E.wind_width_m]
        w = d[E.wind_peak_mps] * math.exp(-0.5 * z * z)
    dt = t - d[E.gust_start_s]
    if d[E.gust_duration_s] > 0.0 and 0.0 <= dt < d[E.gust_duration_s]:
        gd = d[E.gust_duration_s]
        w += d[E.gust_amplitude_mps] * 0.5 * (1.0 - math.cos(2.0 * math.pi * dt / gd))
    return w


@njit
def _servo_accel(th2: float, th2d: float, cmd: float, C: np.ndarray) -> float:
    """theta2_ddot of the angle servo, held over one control step (rad/s^2).

    Critically damped second order towards ``cmd`` (natural frequency
    ``servo_bandwidth_radps``), then limited in acceleration, in the rate reached at the end
    of the step, and so that the angle at the end of the step stays inside the stops.
    """
    dt, wn = C[T.dt_s], C[T.servo_bandwidth_radps]
    a = wn * wn * (cmd - th2) - 2.0 * wn * th2d
    amax = C[T.servo_accel_limit_radps2]
    a = min(max(a, -amax), amax)
    rl = C[T.rate_limit_radps]
    a = min(max(a, (-rl - th2d) / dt), (rl - th2d) / dt)
    lim = C[T.theta2_limit_rad]
    hi = 2.0 * (lim - th2 - th2d * dt) / (dt * dt)
    lo = 2.0 * (-lim - th2 - th2d * dt) / (dt * dt)
    return min(max(a, lo), hi)


@njit
def _measure(
    y: np.ndarray,
    p: np.ndarray,
    d: np.ndarray,
    t: float,
    seed: np.uint64,
    k: int,
    obs: np.ndarray,
    info: np.ndarray,
    C: np.ndarray,
    u: float,
    tau: float,
    wind: float,
    dy: np.ndarray,
    loads: np.ndarray,
) -> None:
    """Observation ``obs`` and diagnostics ``info`` of one rocket (the rows ``y``, ``p``,
    ``d`` of the batch) at time ``t`` after ``k`` control steps (``seed``: its noise seed);
    ``dy`` is scratch; ``loads`` (3,): the step's station-load maxima (:func:`max_load`; v1
    info only).  The rows come as arguments, not as a :class:`Batch` and a row number: numba
    counts the references of an array taken out of a tuple at every use, about 10 % of this
    function's time."""
    mu = int(p[ix.MU])
    q0, qd0 = ix.NQ0, ix.NQ0 + mu
    mode = ix.MODE_ACCEL if C[T.angle_mode] != 0.0 else ix.MODE_TORQUE
    # state derivative at the sample for the accelerometer, with the input held over the step
    rhs(t, y, p, mode, u, wind, dy)
    qbar, alpha, _a1, _a2 = air_data(y, p, wind)  # flight dynamic pressure at O
    qbar_a = qbar
    if p[ix.ALPHA_CP] != 0.0:  # v1: the aerodynamic force's air data at the deformed cp
        qbar_a, alpha = aero_air_data(y, p, wind)
    slope = 0.0
    slope_rate = 0.0
    defl = 0.0
    defl_acc = 0.0
    mroot = 0.0
    tip = 0.0
    oS, oP, oM = E.station_slope, bs(EB.station_phi, mu), bs(EB.root_moment_per_q, mu)
    oT = bs(ix.PB.phi_tip, mu)
    for i in range(mu):
        slope += d[oS + i] * y[q0 + i]
        slope_rate += d[oS + i] * y[qd0 + i]
        defl += d[oP + i] * y[q0 + i]
        defl_acc += d[oP + i] * dy[qd0 + i]
        mroot += d[oM + i] * y[q0 + i]
        tip += p[oT + i] * y[q0 + i]
    th1, w = y[ix.TH1], y[ix.W]
    ref = pitch_reference(t, C)
    s = seed
    att = th1 + slope + d[E.attitude_noise_rad] * _gauss(s, k, 0)
    gyro = w + slope_rate + d[E.gyro_noise_radps] * _gauss(s, k, 1)
    # lateral specific force at the station: a_O2 + alpha x_s - w^2 d + d_ddot - g_y1
    aO2 = dy[ix.U2] + w * y[ix.U1]
    fy = (
        aO2
        + dy[ix.W] * d[E.sensor_station_m]
        - w * w * defl
        + defl_acc
        + p[ix.G] * math.cos(th1)
        + d[E.accel_noise_mps2] * _gauss(s, k, 2)
    )
    if C[T.accel_deformed_axis] != 0.0:
        # v1: along the deformed local lateral axis (-sin, cos)(slope) at the station, the
        # axial specific force a_O1 - alpha d - w^2 x_s - 2 w d_dot - g_x1 (Eq. 10) tilts in
        aO1 = dy[ix.U1] - w * y[ix.U2]
        defl_rate = 0.0
        for i in range(mu):
            defl_rate += d[oP + i] * y[qd0 + i]
        fx = (
            aO1
            - dy[ix.W] * defl
            - w * w * d[E.sensor_station_m]
            - 2.0 * w * defl_rate
            + p[ix.G] * math.sin(th1)
        )
        fy = math.cos(slope) * fy - math.sin(slope) * fx
    speed = math.sqrt(y[ix.U1] * y[ix.U1] + y[ix.U2] * y[ix.U2])
    clip = C[T.clip]
    if C[T.full_state] == 0.0:
        o, sc = OS, OS_SCALE
        obs[o.attitude_at_sensor] = att / sc.attitude_at_sensor
        obs[o.rate_gyro_at_sensor] = gyro / sc.rate_gyro_at_sensor
        obs[o.lateral_accelerometer] = fy / sc.lateral_accelerometer
        obs[o.altitude] = y[ix.Y] / sc.altitude
        obs[o.speed] = speed / sc.speed
        obs[o.dynamic_pressure] = qbar / sc.dynamic_pressure
        obs[o.nozzle_angle] = y[ix.TH2] / C[T.theta2_limit_rad]
        obs[o.nozzle_rate] = y[ix.TH2D] / C[T.rate_limit_radps]
        obs[o.pitch_reference] = ref / sc.pitch_reference
        obs[o.pitch_error_measured] = (ref - att) / sc.pitch_error_measured
        obs[o.time_to_burnout_fraction] = (C[T.burn_time_s] - t) / C[T.burn_time_s]
        nobs = N_OBS_SENSORS
    else:
        f, sf = OF, OF_SCALE
        obs[f.x] = y[ix.X] / sf.x
        obs[f.y] = y[ix.Y] / sf.y
        obs[f.theta1] = th1 / sf.theta1
        obs[f.u1] = y[ix.U1] / sf.u1
        obs[f.u2] = y[ix.U2] / sf.u2
        obs[f.theta1_rate] = w / sf.theta1_rate
        obs[f.theta2] = y[ix.TH2] / C[T.theta2_limit_rad]
        obs[f.theta2_rate] = y[ix.TH2D] / C[T.rate_limit_radps]
        oqd = bs(OFB.q_rate, mu)
        for i in range(mu):
            obs[f.q + i] = y[q0 + i] / sf.q
            obs[oqd + i] = y[qd0 + i] / sf.q_rate
        obs[bs(OFB.pitch_reference, mu)] = ref / sf.pitch_reference
        obs[bs(OFB.pitch_error, mu)] = (ref - th1) / sf.pitch_error
        tb = C[T.burn_time_s]
        obs[bs(OFB.time_to_burnout_fraction, mu)] = (tb - t) / tb
        nobs = bs(OF_END, mu)
    for j in range(nobs):
        v = obs[j]
        if v != v:  # never expected (states are checked finite); keep the space's contract
            v = 0.0
        obs[j] = min(max(v, -clip), clip)
    info[IN.time_s] = t
    info[IN.theta1_rad] = th1
    info[IN.pitch_ref_rad] = ref
    info[IN.pitch_error_rad] = ref - th1
    info[IN.qbar_Pa] = qbar
    info[IN.alpha_rad] = alpha
    info[IN.qalpha_Pa_rad] = qbar_a * abs(alpha)
    info[IN.root_moment_Nm] = mroot
    info[IN.gimbal_torque_Nm] = tau
    info[IN.theta2_rad] = y[ix.TH2]
    info[IN.theta2_rate_radps] = y[ix.TH2D]
    info[IN.altitude_m] = y[ix.Y]
    info[IN.speed_mps] = speed
    info[IN.wind_mps] = wind
    info[IN.tip_deflection_m] = tip
    info[IN.downrange_m] = y[ix.X]
    if info.shape[0] > IN1.bending_load_frac:  # the v1 row
        info[IN1.bending_moment_max_Nm] = loads[0]
        info[IN1.bending_moment_station_m] = loads[1]
        info[IN1.bending_load_frac] = loads[2]


@njit
def _finite_row(y: np.ndarray) -> bool:
    for j in range(y.shape[0]):
        if not math.isfinite(y[j]):
            return False
    return True


@njit
def _capped(x: float, cap: float) -> float:
    """min(x, cap), a NaN counting as the cap."""
    x = min(x, cap)
    return cap if x != x else x


@njit
def _penalty(w: float, ratio: float, cap: float) -> float:
    """-w min(ratio, cap)^2 (a NaN ratio counts as the cap)."""
    x = _capped(ratio, cap)
    return -w * x * x


@njit
def reward_and_end(
    ok: bool,
    err: float,
    qalpha: float,
    bend: float,
    effort2: float,
    height: float,
    t: float,
    C: np.ndarray,
    tm: np.ndarray,
) -> tuple[int, float]:
    """Reward terms (into ``tm``), end code and reward of one step (planar and 3-D env).

    ``err``: attitude error (rad); ``qalpha`` (Pa rad); ``bend``: the bending load ratio
    (v0: |root moment| / ``bending_limit_Nm``; v1: ``bending_load_frac`` /
    ``bending_load_limit``);
    ``effort2``: sum over the gimbal axes of (tau / torque limit)^2; ``height`` (m) and ``t``
    (s) after the step; ``ok``: False if the step diverged.  The load and bending ratios are
    capped at 10 (the effort at 100) and a NaN error earns no tracking reward, so the reward
    is finite whatever the state.
    """
    c = END.none
    if not ok:
        c = END.diverged
    elif bend > 1.0:
        c = END.bending
    elif qalpha > C[T.qalpha_limit_Pa_rad]:
        c = END.load
    elif abs(err) > C[T.attitude_error_limit_rad]:
        c = END.attitude
    elif height < -1.0:
        c = END.ground
    elif t >= C[T.burn_time_s] - 1e-9:
        c = END.success
    # one line per declared term (records.REWARDS), the weight the term's task constant
    e = err / C[T.tracking_scale_rad]
    tm[R.reward_tracking] = C[T.w_tracking] * math.exp(-e * e) if e == e else 0.0
    tm[R.reward_load] = _penalty(C[T.w_load], qalpha / C[T.qalpha_limit_Pa_rad], 10.0)
    tm[R.reward_bending] = _penalty(C[T.w_bending], bend, 10.0)
    tm[R.reward_effort] = -C[T.w_effort] * _capped(effort2, 100.0)
    tm[R.reward_success] = C[T.w_success] if c == END.success else 0.0
    total = 0.0
    for j in range(NR):  # the reward is the sum over the declared terms
        total += tm[j]
    return c, total


@njit
def bending_ratio(mroot: float, loads: np.ndarray, C: np.ndarray) -> float:
    """The bending load ratio of the limit and the reward: v0 |M_root| / limit, v1
    bending_load_frac / bending_load_limit."""
    if C[T.station_loads] != 0.0:
        return loads[2] / C[T.bending_load_limit]
    return abs(mroot) / C[T.bending_limit_Nm]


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
    obs: np.ndarray,
    info: np.ndarray,
    terms: np.ndarray,
    reward: np.ndarray,
    code: np.ndarray,
    STAB: np.ndarray,
    ALLOW: np.ndarray,
    C: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    k3: np.ndarray,
    k4: np.ndarray,
    yt: np.ndarray,
    ynew: np.ndarray,
    ysave: np.ndarray,
    M: np.ndarray,
    loads: np.ndarray,
    keep: np.ndarray,
) -> None:
    """One control step of rocket ``r``: the :class:`Batch` fields, the :class:`Stations`
    fields, ``C``, then the :class:`Scratch` fields (of :func:`_scratch`, shared by the rows
    one thread steps), each as an argument (see :func:`_measure`)."""
    y, p, d = Y[r], P[r], D[r]
    n = y.shape[0]
    mu = int(p[ix.MU])
    nsub = int(C[T.substeps])
    nkeep = keep.shape[0]
    for j in range(n):
        ysave[j] = y[j]
    loads[:] = 0.0  # max |M| (N m), its station (m), max |M| / M_allow
    t0 = Tm[r]
    a = min(max(action[r, 0], -1.0), 1.0)
    wind = wind_speed(y[ix.Y], t0, d)
    if C[T.angle_mode] != 0.0:
        mode = ix.MODE_ACCEL
        u = _servo_accel(y[ix.TH2], y[ix.TH2D], a * C[T.theta2_limit_rad], C)
    else:
        mode = ix.MODE_TORQUE
        u = a * C[T.torque_limit_Nm]
    h = C[T.substep_s]
    rl = C[T.rate_limit_radps]
    acc = 0.0
    ok = True
    done = 0
    for s in range(nsub):
        acc += rk4_stages(t0 + s * h, y, p, mode, u, u, u, wind, h, ynew, k1, k2, k3, k4, yt)
        done += 1
        if nkeep:  # v1: the substep's start state and rhs k1 for the station loads below
            for j in range(n):
                keep[s, j] = y[j]
                keep[s, n + j] = k1[j]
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
    # station loads at every substep's start (k1 = rhs there, with the step's input); out
    # of the substep loop, which stays as lean as v0's
    for s in range(done if nkeep else 0):
        station_moments(t0 + s * h, keep[s, :n], keep[s, n:], p, wind, STAB, math.nan, M)
        max_load(M, ALLOW, STAB, loads)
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
        Tm[r] = t0 + C[T.dt_s]
    steps[r] += 1
    inf = info[r]
    _measure(y, p, d, Tm[r], seeds[r], int(steps[r]), obs[r], inf, C, u, tau, wind, ynew, loads)
    x = abs(tau) / C[T.torque_limit_Nm]
    code[r], reward[r] = reward_and_end(
        ok,
        inf[IN.pitch_error_rad],
        inf[IN.qalpha_Pa_rad],
        bending_ratio(inf[IN.root_moment_Nm], loads, C),
        x * x,
        y[ix.Y],
        Tm[r],
        C,
        terms[r],
    )


#: the scratch arrays of a rocket-step (:func:`_scratch`): RK4 stages ``k1``-``k4`` and the
#: stage state ``yt`` (n each, :func:`~flexrocket_env.dynamics.integrators.rk4_stages`), the new
#: and the saved state (n each), the station moments ``M`` (K), the step's load maxima
#: ``loads`` (3) and (v1) each substep's start state and rhs ``keep`` (substeps, 2 n)
Scratch = namedtuple(  # noqa: PYI024
    "Scratch", ("k1", "k2", "k3", "k4", "yt", "ynew", "ysave", "M", "loads", "keep")
)  # noqa: PYI024

#: rows per scratch block of the parallel step: one allocation per block, not per row, and
#: blocks enough for the threads at the smallest parallel batch (core.PARALLEL_MIN_ROWS = 64)
SCRATCH_ROWS = 16


@njit
def _scratch(n: int, nst: int, C: np.ndarray) -> Scratch:
    """Scratch for stepping rockets of ``n`` states with ``nst`` load stations, one block."""
    nkeep = int(C[T.substeps]) if nst else 0
    work = np.empty(7 * n + nst + 3 + 2 * n * nkeep)
    return Scratch(
        work[:n],
        work[n : 2 * n],
        work[2 * n : 3 * n],
        work[3 * n : 4 * n],
        work[4 * n : 5 * n],
        work[5 * n : 6 * n],
        work[6 * n : 7 * n],
        work[7 * n : 7 * n + nst],
        work[7 * n + nst : 7 * n + nst + 3],
        work[7 * n + nst + 3 :].reshape((nkeep, 2 * n)),
    )


# numba's dispatcher types a namedtuple argument in Python (a few us per call), so the entry
# points take the Batch fields positionally (splat by the core), and pass them on as arrays
@njit
def step_serial(action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, STAB, ALLOW, C):  # noqa: ANN001, E501
    """One control step of every rocket, one thread (small batches, the single env)."""
    sc = _scratch(Y.shape[1], STAB.shape[0], C)
    k1, k2, k3, k4, yt, ynew, ysave, M, loads, keep = sc
    for r in range(Y.shape[0]):
        _step_one(
            r, action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, STAB, ALLOW, C,
            k1, k2, k3, k4, yt, ynew, ysave, M, loads, keep,
        )  # fmt: skip


@njit(parallel=True)
def step_parallel(action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, STAB, ALLOW, C):  # noqa: ANN001, E501
    """One control step of every rocket, numba threads over blocks of rows."""
    N = Y.shape[0]
    for blk in prange((N + SCRATCH_ROWS - 1) // SCRATCH_ROWS):
        sc = _scratch(Y.shape[1], STAB.shape[0], C)
        k1, k2, k3, k4, yt, ynew, ysave, M, loads, keep = sc
        for r in range(blk * SCRATCH_ROWS, min(N, (blk + 1) * SCRATCH_ROWS)):
            _step_one(
                r, action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, STAB,
                ALLOW, C, k1, k2, k3, k4, yt, ynew, ysave, M, loads, keep,
            )  # fmt: skip


@njit
def observe_rows(rows, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, C):  # noqa: ANN001
    """Observation and diagnostics of the given rows at their current state (after reset)."""
    dy = np.empty(Y.shape[1])
    loads = np.zeros(3)  # no step yet: the station-load maxima start at 0
    for j in range(rows.shape[0]):
        r = rows[j]
        y, d = Y[r], D[r]
        wind = wind_speed(y[ix.Y], T[r], d)
        t, p = T[r], P[r]
        _measure(y, p, d, t, seeds[r], int(steps[r]), obs[r], info[r], C, 0.0, 0.0, wind, dy, loads)


@njit
def observe_rows_st(rows, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, STAB, ALLOW, C):  # noqa: ANN001, E501
    """:func:`observe_rows` with the core's argument list (the station tables are not used:
    the step's load maxima start at 0)."""
    observe_rows(rows, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, C)
