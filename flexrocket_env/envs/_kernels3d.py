"""JIT-compiled per-rocket work of one control step of ``FlexRocket3D-v0``.

The 3-D counterpart of :mod:`._kernels`: actuator (two axes), RK4 over the 3-D order-n kernel
(:func:`flexrocket_env.dynamics.kernel3d.rhs3d`, modal data interpolated from a
:class:`~flexrocket_env.dynamics.modal_table3d.ModalTable`), sensors, reward and end, for one
rocket (:func:`_step_one3`), run over the rows of a batch by :func:`step3d_serial` /
:func:`step3d_parallel`.  The pitch program, the angle servo and the noise generator are the
planar env's (:mod:`._kernels`), so the task constants ``C`` keep the planar indices and add
:data:`T3.table_rows`, :data:`T3.sensor_station_m` after them.

Gimbal stops in torque mode: after every RK4 step an axis beyond its stop is put back on it
with its outward rate removed (an inelastic stop), as the rate limit is applied; in angle mode
the servo's acceleration keeps each axis inside (as in the planar env).

Tables (float64): ``TAB`` (nt, modal_size) packed modal rows; ``ROOT`` (nt, mu) root moment per
unit q; ``SPHI``, ``SSLP``, ``TIP`` (nt, 3 mu) station shapes, station slopes and nose shapes
(C-ordered (3, mu) rows).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from ..dynamics import layout as ix
from ..dynamics import layout3d as lx
from ..dynamics._jit import njit, prange
from ..dynamics.gimbal_stop3d import MODE_TORQUE_STOP, rhs3d_stop_ws
from ..dynamics.kernel3d import Work3, rhs3d_ws, work3d
from ..dynamics.kernel3d_batch import rhs3d_batch, uniform_block, work3d_batch
from ..dynamics.kinematics3d import quat_to_dcm_into
from ..dynamics.loads3d import air_data3d, air_data3d_at, cp_state
from ..dynamics.modal_table3d import table_coordinate, table_row
from ..dynamics.section_loads3d import LoadTables3D, max_load3d, station_moments3d
from ..records import (
    EPISODE_3D,
    EPISODE_3D_V1,
    FULL_STATE_3D,
    INFO_3D,
    INFO_3D_V1,
    SENSORS_3D,
    TASK_3D,
)
from . import _kernels as K
from ._kernels import (
    Batch,
    _finite_row,
    _gauss,
    _servo_accel,
    bending_ratio,
    pitch_reference,
    reward_and_end,
)

# generated indices (records): task constants, episode draws, info row, observations
T, T3 = K.T, TASK_3D.at
E3, E3B = EPISODE_3D.at, EPISODE_3D.blocks
IN = INFO_3D.at
IN1 = INFO_3D_V1.at  # the v1 row: the v0 row, then the station loads
E3B1 = EPISODE_3D_V1.blocks  # the v1 episode row: the v0 row, then the IMU station
OS, OS_SCALE = SENSORS_3D.at, SENSORS_3D.scale
OF, OF_SCALE, OFB, OF_END = (
    FULL_STATE_3D.at,
    FULL_STATE_3D.scale,
    FULL_STATE_3D.blocks,
    FULL_STATE_3D.size_poly,
)
bs = K.bs

INFO_NAMES3 = INFO_3D.names

#: observation size in ``sensors`` mode
N_OBS_SENSORS3 = len(SENSORS_3D)


def n_obs_full3(mu: int) -> int:
    """Length of the ``full_state`` observation for ``mu`` modes."""
    return FULL_STATE_3D.size(mu)


#: the modal tables of a 3-D core (one argument to the step kernels)
Tables = namedtuple("Tables", ("TAB", "ROOT", "SPHI", "SSLP", "TIP"))  # noqa: PYI024


@njit
def wind3(height: float, t: float, d: np.ndarray, out: np.ndarray) -> None:
    """Inertial wind (m/s) into ``out`` (3,): the planar profile and gust of
    :func:`._kernels.wind_speed`, each blowing along its own azimuth (cos psi, 0, sin psi)."""
    w = 0.0
    if d[E3.wind_width_m] > 0.0:
        z = (height - d[E3.wind_peak_height_m]) / d[E3.wind_width_m]
        w = d[E3.wind_peak_mps] * math.exp(-0.5 * z * z)
    out[0] = w * math.cos(d[E3.wind_azimuth_rad])
    out[1] = 0.0
    out[2] = w * math.sin(d[E3.wind_azimuth_rad])
    dt = t - d[E3.gust_start_s]
    if d[E3.gust_duration_s] > 0.0 and 0.0 <= dt < d[E3.gust_duration_s]:
        gd = d[E3.gust_duration_s]
        g = d[E3.gust_amplitude_mps] * 0.5 * (1.0 - math.cos(2.0 * math.pi * dt / gd))
        out[0] += g * math.cos(d[E3.gust_azimuth_rad])
        out[2] += g * math.sin(d[E3.gust_azimuth_rad])


@njit
def modal_at(
    t: float, p: np.ndarray, d: np.ndarray, C: np.ndarray, TAB: np.ndarray, md: np.ndarray
) -> tuple[int, float]:
    """Modal data of rocket (p, d) at time t into ``md``: the table row interpolated at the
    rocket's nominal burn time, its EI factor on the stiffness block (damping x sqrt), its
    added damping ratios on the diagonal.  Returns the table coordinate (j, f)."""
    j, f = table_coordinate(t, C[T.burn_time_s], d[E3.flow_factor], int(C[T3.table_rows]))
    table_row(TAB, j, f, md)
    mu = int(p[lx.MU3])
    o = lx.modal_offsets(mu)
    fe = d[E3.ei_factor]
    if fe != 1.0:
        sf = math.sqrt(fe)
        for k in range(mu * mu):
            md[o.k + k] *= fe
            md[o.c + k] *= sf
    for i in range(mu):
        dz = d[E3.modal_damping_add + i]
        if dz != 0.0:
            kii = md[o.k + i * mu + i]
            eii = md[o.e + i * mu + i]
            md[o.c + i * mu + i] += 2.0 * dz * math.sqrt(max(kii * eii, 0.0))
    return j, f


@njit
def _lerp(tab: np.ndarray, j: int, f: float, k: int) -> float:
    return tab[j, k] + f * (tab[j + 1, k] - tab[j, k])


@njit
def _rhs(
    t: float,
    y: np.ndarray,
    p: np.ndarray,
    md: np.ndarray,
    mode: int,
    u: np.ndarray,
    wind: np.ndarray,
    dy: np.ndarray,
    tq: np.ndarray,
    lim: float,
    ws: Work3,
) -> None:
    """The step's state derivative: :func:`~flexrocket_env.dynamics.kernel3d.rhs3d_ws` on the
    rocket's scratch, or with the v1 stop lock (``MODE_TORQUE_STOP``)
    :func:`~flexrocket_env.dynamics.gimbal_stop3d.rhs3d_stop_ws` (the same values off the stops)."""
    if mode == MODE_TORQUE_STOP:
        rhs3d_stop_ws(t, y, p, md, mode, u, wind, dy, tq, lim, ws)
    else:
        rhs3d_ws(t, y, p, md, mode, u, wind, dy, tq, ws)


@njit
def _rk4(
    t: float,
    y: np.ndarray,
    p: np.ndarray,
    d: np.ndarray,
    C: np.ndarray,
    TAB: np.ndarray,
    mode: int,
    u: np.ndarray,
    wind: np.ndarray,
    h: float,
    ynew: np.ndarray,
    k: np.ndarray,
    md: np.ndarray,
    tq: np.ndarray,
    tacc: np.ndarray,
    ws: Work3,
) -> None:
    """One classical RK4 step of the 3-D kernel (input held); ``tacc`` += the step's
    RK4-weighted gimbal torques (``ws``: the kernel's scratch)."""
    n = y.shape[0]
    tmp = k[4]
    lim = C[T.theta2_limit_rad]
    modal_at(t, p, d, C, TAB, md)
    _rhs(t, y, p, md, mode, u, wind, k[0], tq, lim, ws)
    tacc[0] += tq[0] / 6.0
    tacc[1] += tq[1] / 6.0
    modal_at(t + 0.5 * h, p, d, C, TAB, md)
    for s in range(1, 3):
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k[s - 1, j]
        _rhs(t + 0.5 * h, tmp, p, md, mode, u, wind, k[s], tq, lim, ws)
        tacc[0] += tq[0] / 3.0
        tacc[1] += tq[1] / 3.0
    for j in range(n):
        tmp[j] = y[j] + h * k[2, j]
    modal_at(t + h, p, d, C, TAB, md)
    _rhs(t + h, tmp, p, md, mode, u, wind, k[3], tq, lim, ws)
    tacc[0] += tq[0] / 6.0
    tacc[1] += tq[1] / 6.0
    for j in range(n):
        ynew[j] = y[j] + h / 6.0 * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])


@njit
def _measure3(
    r: int,
    b: K.Batch,
    tabs: Tables,
    C: np.ndarray,
    u: np.ndarray,
    tau: np.ndarray,
    wind: np.ndarray,
    dy: np.ndarray,
    md: np.ndarray,
    lt: LoadTables3D,
    loads: np.ndarray,
    ws: Work3,
) -> None:
    """Observation and diagnostics of rocket ``r`` at its current state (dy, md, ws: scratch);
    ``lt`` the v1 load tables (none in v0), ``loads`` (3,) the step's station-load maxima
    (:func:`~flexrocket_env.dynamics.section_loads3d.max_load3d`; v1 info only): the modal
    row and the kernel evaluation at that state, then :func:`_measure3_at`."""
    y, p, d = b.Y[r], b.P[r], b.D[r]
    t = b.T[r]
    j, f = modal_at(t, p, d, C, tabs.TAB, md)
    tq = np.empty(2)
    # a non-finite state (only one set from outside) gives a non-finite dy, never an
    # exception: the kernel's solvers do not raise (dynamics/_small_linalg.py)
    _rhs(t, y, p, md, _mode3(C), u, wind, dy, tq, C[T.theta2_limit_rad], ws)
    _measure3_at(r, b, tabs, C, tau, wind, dy, j, f, md, lt, loads, ws)


@njit
def _measure3_at(
    r: int,
    b: K.Batch,
    tabs: Tables,
    C: np.ndarray,
    tau: np.ndarray,
    wind: np.ndarray,
    dy: np.ndarray,
    j: int,
    f: float,
    md: np.ndarray,
    lt: LoadTables3D,
    loads: np.ndarray,
    ws: Work3,
) -> None:
    """:func:`_measure3` given the state derivative ``dy`` of rocket ``r`` at its state
    (the kernel evaluated with the step's input and wind) and the table coordinate (j, f) of
    its time; ``md`` the modal row there (read only with the aerodynamic point, v2), ``ws.C``
    is overwritten (the direction cosines)."""
    y, p, d, obs, info = b.Y[r], b.P[r], b.D[r], b.obs[r], b.info[r]
    ROOT, SPHI, SSLP, TIP = tabs.ROOT, tabs.SPHI, tabs.SSLP, tabs.TIP
    t = b.T[r]
    mu = int(p[lx.MU3])
    q0, qd0 = lx.NQ0, lx.NQ0 + mu
    # the IMU station: the task's (v0), or the rocket's dispersed one on the sensor grid (v1)
    v1 = lt.GX.shape[0] > 0
    rx = d[bs(E3B1.sensor_station_m, mu)] if v1 else C[T3.sensor_station_m]
    he, hw = _hermite(lt.GX, rx) if v1 else (0, np.zeros(8))
    Cm = ws.C  # free after the kernel evaluation: no allocation
    quat_to_dcm_into(y[lx.QUAT : lx.QUAT + 4], Cm)
    ref = pitch_reference(t, C)
    # attitude error: Re = Rz(ref)^t C = I + skew(phi) for small errors (phi: body relative
    # to the reference attitude; phi_z = pitch - ref, phi_y = yaw, phi_x = roll); the entries
    # of Re that are read, as scalars (the same expressions)
    cr, sr = math.cos(ref), math.sin(ref)
    re00 = cr * Cm[0, 0] + sr * Cm[1, 0]
    re01 = cr * Cm[0, 1] + sr * Cm[1, 1]
    re02 = cr * Cm[0, 2] + sr * Cm[1, 2]
    re10 = -sr * Cm[0, 0] + cr * Cm[1, 0]
    re11 = -sr * Cm[0, 1] + cr * Cm[1, 1]
    re12 = -sr * Cm[0, 2] + cr * Cm[1, 2]
    re20, re21, re22 = Cm[2, 0], Cm[2, 1], Cm[2, 2]
    vx = 0.5 * (re21 - re12)
    vy = 0.5 * (re02 - re20)
    vz = 0.5 * (re10 - re01)
    sa = math.sqrt(vx * vx + vy * vy + vz * vz)
    ang = math.atan2(sa, 0.5 * (re00 + re11 + re22 - 1.0))
    sc = ang / sa if sa > 1e-12 else 1.0
    phy, phz = vy * sc, vz * sc
    e_p, e_y = -phz, -phy
    qbar, alpha, _n2, _n3 = air_data3d(Cm, y[lx.VEL : lx.VEL + 3], y[lx.POS + 1], p, wind)
    qbar_a = qbar  # flight dynamic pressure at O (observation, info qbar_Pa)
    if p[lx.ALPHA_CP3] != 0.0:  # v2: alpha and q-alpha of the aerodynamic force's air data
        om = lx.modal_offsets(mu)
        cp = cp_state(md, om.phicp, om.slopecp, y, p)
        qbar_a, alpha, _n2, _n3 = air_data3d_at(
            Cm, y[lx.VEL : lx.VEL + 3], y[lx.OMG : lx.OMG + 3], y[lx.POS + 1], p, wind, *cp
        )
    # elastic station quantities (deflection d, its acceleration, section rotations)
    n_p = mu // 2
    dv1 = dv2 = da1 = da2 = vd1 = vd2 = 0.0
    rz = rzd = ry = ryd = 0.0
    mp = my = 0.0
    tip1 = tip2 = 0.0
    for i in range(mu):
        qi, qdi, qddi = y[q0 + i], y[qd0 + i], dy[qd0 + i]
        if v1:
            ph1, ph2, sl1, sl2 = _imu_shapes(lt, j, f, i, mu, he, hw)
        else:
            ph1, ph2 = _lerp(SPHI, j, f, mu + i), _lerp(SPHI, j, f, 2 * mu + i)
            sl1, sl2 = _lerp(SSLP, j, f, mu + i), _lerp(SSLP, j, f, 2 * mu + i)
        dv1 += ph1 * qi
        dv2 += ph2 * qi
        vd1 += ph1 * qdi
        vd2 += ph2 * qdi
        da1 += ph1 * qddi
        da2 += ph2 * qddi
        rz += sl1 * qi  # rotation about z1: + d(w_y)/dx
        rzd += sl1 * qdi
        ry -= sl2 * qi  # rotation about y1: - d(w_z)/dx
        ryd -= sl2 * qdi
        m = _lerp(ROOT, j, f, i) * d[E3.ei_factor] * qi
        if i < n_p:
            mp += m
        else:
            my += m
        tip1 += _lerp(TIP, j, f, mu + i) * qi
        tip2 += _lerp(TIP, j, f, 2 * mu + i) * qi
    mroot = math.sqrt(mp * mp + my * my)
    w0, w1, w2 = y[lx.OMG], y[lx.OMG + 1], y[lx.OMG + 2]
    k = int(b.steps[r])
    s = b.seeds[r]
    att_p = ref + phz + rz + d[E3.attitude_noise_rad] * _gauss(s, k, 0)
    gyro_p = w2 + rzd + d[E3.gyro_noise_radps] * _gauss(s, k, 1)
    att_y = phy + ry + d[E3.attitude_noise_rad] * _gauss(s, k, 3)
    gyro_y = w1 + ryd + d[E3.gyro_noise_radps] * _gauss(s, k, 4)
    # specific force at the station r = (x_s, d1, d2): a^O + alpha x r + w x (w x r) + d_ddot - g
    v0, v1, v2 = y[lx.VEL], y[lx.VEL + 1], y[lx.VEL + 2]
    a1 = dy[lx.VEL + 1] + (w2 * v0 - w0 * v2)
    a2 = dy[lx.VEL + 2] + (w0 * v1 - w1 * v0)
    al0, al1, al2 = dy[lx.OMG], dy[lx.OMG + 1], dy[lx.OMG + 2]
    r1, r2 = dv1, dv2
    c0 = w1 * r2 - w2 * r1  # w x r
    c1 = w2 * rx - w0 * r2
    c2 = w0 * r1 - w1 * rx
    g = p[ix.G]
    fy = a1 + (al2 * rx - al0 * r2) + (w2 * c0 - w0 * c2) + da1 + g * Cm[1, 1]
    fz = a2 + (al0 * r1 - al1 * rx) + (w0 * c1 - w1 * c0) + da2 + g * Cm[1, 2]
    if C[T.accel_deformed_axis] != 0.0:
        fy, fz = _deformed_accel(y, dy, Cm, g, rx, r1, r2, c0, c1, c2, vd1, vd2, fy, fz, rz, ry)
    fy += d[E3.accel_noise_mps2] * _gauss(s, k, 2)
    fz += d[E3.accel_noise_mps2] * _gauss(s, k, 5)
    speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    lim, rl, tb = C[T.theta2_limit_rad], C[T.rate_limit_radps], C[T.burn_time_s]
    if C[T.full_state] == 0.0:
        o, sc = OS, OS_SCALE
        obs[o.attitude_at_sensor] = att_p / sc.attitude_at_sensor
        obs[o.rate_gyro_at_sensor] = gyro_p / sc.rate_gyro_at_sensor
        obs[o.lateral_accelerometer] = fy / sc.lateral_accelerometer
        obs[o.altitude] = y[lx.POS + 1] / sc.altitude
        obs[o.speed] = speed / sc.speed
        obs[o.dynamic_pressure] = qbar / sc.dynamic_pressure
        obs[o.nozzle_angle] = y[lx.GPITCH] / lim
        obs[o.nozzle_rate] = y[lx.GPITCHD] / rl
        obs[o.pitch_reference] = ref / sc.pitch_reference
        obs[o.pitch_error_measured] = (ref - att_p) / sc.pitch_error_measured
        obs[o.time_to_burnout_fraction] = (tb - t) / tb
        obs[o.yaw_attitude_at_sensor] = att_y / sc.yaw_attitude_at_sensor
        obs[o.yaw_rate_gyro_at_sensor] = gyro_y / sc.yaw_rate_gyro_at_sensor
        obs[o.lateral_accelerometer_z] = fz / sc.lateral_accelerometer_z
        obs[o.yaw_nozzle_angle] = y[lx.GYAW] / lim
        obs[o.yaw_nozzle_rate] = y[lx.GYAWD] / rl
        obs[o.roll_rate] = w0 / sc.roll_rate
        nobs = N_OBS_SENSORS3
    else:
        f, sf = OF, OF_SCALE
        for a in range(3):
            obs[f.position + a] = y[lx.POS + a] / sf.position
        for a in range(4):
            obs[f.quat + a] = y[lx.QUAT + a]
        obs[f.u1] = v0 / sf.u1
        obs[f.u2] = v1 / sf.u2
        obs[f.u3] = v2 / sf.u3
        obs[f.omega] = w0 / sf.omega
        obs[f.omega + 1] = w1 / sf.omega
        obs[f.omega + 2] = w2 / sf.omega
        obs[f.theta2] = y[lx.GPITCH] / lim
        obs[f.yaw_gimbal] = y[lx.GYAW] / lim
        obs[f.theta2_rate] = y[lx.GPITCHD] / rl
        obs[f.yaw_gimbal_rate] = y[lx.GYAWD] / rl
        oqd = bs(OFB.q_rate, mu)
        for i in range(mu):
            obs[f.q + i] = y[q0 + i] / sf.q
            obs[oqd + i] = y[qd0 + i] / sf.q_rate
        obs[bs(OFB.pitch_reference, mu)] = ref / sf.pitch_reference
        obs[bs(OFB.pitch_error, mu)] = e_p / sf.pitch_error
        obs[bs(OFB.yaw_error, mu)] = e_y / sf.yaw_error
        obs[bs(OFB.time_to_burnout_fraction, mu)] = (tb - t) / tb
        nobs = bs(OF_END, mu)
    clip = C[T.clip]
    for jj in range(nobs):
        v = obs[jj]
        if v != v:  # never expected (states are checked finite); keep the space's contract
            v = 0.0
        obs[jj] = min(max(v, -clip), clip)
    info[IN.time_s] = t
    info[IN.theta1_rad] = math.atan2(Cm[1, 0], Cm[0, 0])
    info[IN.pitch_ref_rad] = ref
    info[IN.pitch_error_rad] = e_p
    info[IN.yaw_rad] = -math.asin(max(-1.0, min(1.0, Cm[2, 0])))
    info[IN.yaw_error_rad] = e_y
    info[IN.roll_rad] = math.atan2(Cm[2, 1], Cm[2, 2])
    info[IN.roll_rate_radps] = w0
    info[IN.attitude_error_rad] = math.sqrt(e_p * e_p + e_y * e_y)
    info[IN.qbar_Pa] = qbar
    info[IN.alpha_rad] = alpha
    info[IN.qalpha_Pa_rad] = qbar_a * abs(alpha)
    info[IN.root_moment_Nm] = mroot
    info[IN.root_moment_pitch_Nm] = mp
    info[IN.root_moment_yaw_Nm] = my
    info[IN.gimbal_torque_Nm] = tau[1]
    info[IN.yaw_gimbal_torque_Nm] = tau[0]
    info[IN.theta2_rad] = y[lx.GPITCH]
    info[IN.theta2_rate_radps] = y[lx.GPITCHD]
    info[IN.yaw_gimbal_rad] = y[lx.GYAW]
    info[IN.yaw_gimbal_rate_radps] = y[lx.GYAWD]
    info[IN.altitude_m] = y[lx.POS + 1]
    info[IN.speed_mps] = speed
    info[IN.wind_mps] = math.sqrt(wind[0] * wind[0] + wind[2] * wind[2])
    info[IN.wind_x_mps] = wind[0]
    info[IN.wind_z_mps] = wind[2]
    info[IN.tip_deflection_m] = tip1
    info[IN.tip_deflection_z_m] = tip2
    info[IN.downrange_m] = y[lx.POS]
    info[IN.crossrange_m] = y[lx.POS + 2]
    if info.shape[0] > IN1.bending_load_frac:  # the v1 row
        info[IN1.bending_moment_max_Nm] = loads[0]
        info[IN1.bending_moment_station_m] = loads[1]
        info[IN1.bending_load_frac] = loads[2]


# -- v1: station loads, the stop lock, the dispersed IMU station, the deformed-axis reading --
@njit
def _mode3(C: np.ndarray) -> int:
    """Kernel mode: the angle servo, the torque-driven nozzle, or (v1) with the stop lock."""
    if C[T.angle_mode] != 0.0:
        return lx.MODE_ACCEL
    return MODE_TORQUE_STOP if C[T3.gimbal_stop_lock] != 0.0 else lx.MODE_TORQUE


@njit
def _substep_loads(
    t: float,
    y: np.ndarray,
    dy: np.ndarray,
    p: np.ndarray,
    d: np.ndarray,
    C: np.ndarray,
    TAB: np.ndarray,
    wind: np.ndarray,
    lt: LoadTables3D,
    M: np.ndarray,
    loads: np.ndarray,
) -> None:
    """Station moments at (t, y) with the derivative ``dy``, folded into ``loads``."""
    j, f = table_coordinate(t, C[T.burn_time_s], d[E3.flow_factor], int(C[T3.table_rows]))
    station_moments3d(t, y, dy, p, TAB, j, f, wind, lt, M)
    max_load3d(M, lt, loads)


@njit
def _hermite(gx: np.ndarray, x: float) -> tuple[int, np.ndarray]:
    """Element of the sensor grid holding station ``x`` and the cubic Hermite weights of the
    shape (w_e, theta_e, w_e+1, theta_e+1) and of its slope (as :func:`.fe_beam.hermite_at`)."""
    ne = gx.shape[0] - 1
    e = 0
    while e < ne - 1 and x >= gx[e + 1]:
        e += 1
    el = gx[e + 1] - gx[e]
    s = (x - gx[e]) / el
    w = np.empty(8)
    w[0], w[1] = 1.0 - 3.0 * s * s + 2.0 * s**3, el * (s - 2.0 * s * s + s**3)
    w[2], w[3] = 3.0 * s * s - 2.0 * s**3, el * (s**3 - s * s)
    w[4], w[5] = (-6.0 * s + 6.0 * s * s) / el, 1.0 - 4.0 * s + 3.0 * s * s
    w[6], w[7] = (6.0 * s - 6.0 * s * s) / el, 3.0 * s * s - 2.0 * s
    return e, w


@njit
def _imu_shapes(
    lt: LoadTables3D, j: int, f: float, i: int, mu: int, e: int, hw: np.ndarray
) -> tuple[float, float, float, float]:
    """Mode i's lateral shape (y, z) and slope (y, z) at the IMU from the sensor grid."""
    out = np.zeros(4)
    for c in range(2):
        ka = e * 2 * mu + c * mu + i
        kb = ka + 2 * mu
        wa, ta = _lerp(lt.GW, j, f, ka), _lerp(lt.GT, j, f, ka)
        wb, tb = _lerp(lt.GW, j, f, kb), _lerp(lt.GT, j, f, kb)
        out[c] = hw[0] * wa + hw[1] * ta + hw[2] * wb + hw[3] * tb
        out[2 + c] = hw[4] * wa + hw[5] * ta + hw[6] * wb + hw[7] * tb
    return out[0], out[1], out[2], out[3]


@njit
def _deformed_accel(
    y: np.ndarray,
    dy: np.ndarray,
    Cm: np.ndarray,
    g: float,
    rx: float,
    r1: float,
    r2: float,
    c0: float,
    c1: float,
    c2: float,
    vd1: float,
    vd2: float,
    fy: float,
    fz: float,
    rz: float,
    ry: float,
) -> tuple[float, float]:
    """v1 accelerometer: the specific force f at the IMU (Eq. 10 with the Coriolis term 2 w x
    d_dot) along the deformed local lateral axes, R^t f with R = exp(skew(0, ry, rz)) the
    section's elastic rotation (in the pitch plane: cos(s) f_y - sin(s) f_x, as planar v1).
    ``fy, fz``: v0's readings (no Coriolis term); ``c = w x r``."""
    w0, w1, w2 = y[lx.OMG], y[lx.OMG + 1], y[lx.OMG + 2]
    v1, v2 = y[lx.VEL + 1], y[lx.VEL + 2]
    al1, al2 = dy[lx.OMG + 1], dy[lx.OMG + 2]
    a0 = dy[lx.VEL] + (w1 * v2 - w2 * v1)
    fx = a0 + (al1 * r2 - al2 * r1) + (w1 * c2 - w2 * c1) + 2.0 * (w1 * vd2 - w2 * vd1)
    fx += g * Cm[1, 0]
    fy += -2.0 * w0 * vd2
    fz += 2.0 * w0 * vd1
    th2 = ry * ry + rz * rz
    if th2 > 1e-16:
        th = math.sqrt(th2)
        sa, ca = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    else:
        sa, ca = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    # R^t f = f - sa (rho x f) + ca rho x (rho x f), rho = (0, ry, rz)
    x0, x1, x2 = ry * fz - rz * fy, rz * fx, -ry * fx
    xx1, xx2 = rz * x0, -ry * x0
    return fy - sa * x1 + ca * xx1, fz - sa * x2 + ca * xx2


@njit
def _clamp_gimbal(y: np.ndarray, lim: float, rl: float) -> None:
    """Torque mode, after each RK4 step: rate limit, then the inelastic stop, on each axis."""
    for a, ad in ((lx.GYAW, lx.GYAWD), (lx.GPITCH, lx.GPITCHD)):
        if y[ad] > rl:
            y[ad] = rl
        elif y[ad] < -rl:
            y[ad] = -rl
        if y[a] > lim:
            y[a] = lim
            if y[ad] > 0.0:
                y[ad] = 0.0
        elif y[a] < -lim:
            y[a] = -lim
            if y[ad] < 0.0:
                y[ad] = 0.0


@njit
def _normalise_quat(y: np.ndarray) -> None:
    q = y[lx.QUAT : lx.QUAT + 4]
    nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for a in range(4):
        y[lx.QUAT + a] /= nq


#: scratch of :func:`_step_one3`, allocated once per kernel call (serial) or per chunk of
#: rows (parallel) instead of once per rocket step: RK4 stages ``k`` (5, n), ``ynew``,
#: ``ysave`` (n,), modal row ``md``, torques ``tq``, ``tacc``, ``tau``, ``wind`` (3,), input ``u``,
#: station moments ``M`` (n_stations, 3), ``loads`` (3,), the kernel's scratch ``ws``
Step3 = namedtuple(  # noqa: PYI024
    "Step3", ("k", "ynew", "ysave", "md", "tq", "tacc", "tau", "wind", "u", "M", "loads", "ws")
)


@njit
def step_scratch3(n: int, mu: int, n_modal: int, n_stations: int) -> Step3:
    """Fresh :class:`Step3` for states of length ``n``, ``mu`` modes, modal rows of
    ``n_modal`` entries and ``n_stations`` load stations (0 in v0)."""
    return Step3(
        np.empty((5, n)), np.empty(n), np.empty(n), np.empty(n_modal), np.empty(2),
        np.empty(2), np.empty(2), np.empty(3), np.empty(2), np.empty((n_stations, 3)),
        np.empty(3), work3d(mu),
    )  # fmt: skip


@njit
def _scratch_for(b: K.Batch, tabs: Tables, lt: LoadTables3D) -> Step3:
    """:func:`step_scratch3` sized for the rockets of batch ``b``."""
    mu = int(b.P[0, lx.MU3]) if b.P.shape[0] else 0
    return step_scratch3(b.Y.shape[1], mu, tabs.TAB.shape[1], lt.SX.shape[0])


@njit
def _begin_step3(r: int, action: np.ndarray, b: K.Batch, C: np.ndarray, sc: Step3) -> None:
    """Start of a control step of rocket ``r``: its state saved in ``sc.ysave``, the torque
    accumulator cleared, the wind at the step's start in ``sc.wind`` and the kernel input of
    the clipped action in ``sc.u``."""
    y, d = b.Y[r], b.D[r]
    tacc = sc.tacc
    tacc[0] = 0.0
    tacc[1] = 0.0
    ysave = sc.ysave
    for jj in range(y.shape[0]):
        ysave[jj] = y[jj]
    t0 = b.T[r]
    ap = min(max(action[r, 0], -1.0), 1.0)  # pitch axis (delta_2)
    ayw = min(max(action[r, 1], -1.0), 1.0)  # yaw axis (delta_1)
    wind3(y[lx.POS + 1], t0, d, sc.wind)
    u = sc.u  # kernel order: (delta_1 yaw, delta_2 pitch)
    lim = C[T.theta2_limit_rad]
    if C[T.angle_mode] == 0.0:
        u[0] = ayw * C[T.torque_limit_Nm]
        u[1] = ap * C[T.torque_limit_Nm]
    else:
        u[0] = _servo_accel(y[lx.GYAW], y[lx.GYAWD], ayw * lim, C)
        u[1] = _servo_accel(y[lx.GPITCH], y[lx.GPITCHD], ap * lim, C)


@njit
def _end_step3(
    r: int, ok: bool, t0: float, b: K.Batch, tabs: Tables, lt: LoadTables3D, C: np.ndarray,
    sc: Step3,
) -> None:  # fmt: skip
    """End of a control step of rocket ``r`` (its integrated state in ``b.Y[r]``, ``ok``
    False after a non-finite RK4 step; the step's torques ``sc.tacc`` summed, the station-load
    maxima in ``sc.loads``): the small-deflection check, the restore of a failed step, the
    clock, the sensors and info row, the reward and end code."""
    ok = _end_check3(r, ok, t0, b, C, sc)
    _measure3(r, b, tabs, C, sc.u, sc.tau, sc.wind, sc.ynew, sc.md, lt, sc.loads, sc.ws)
    _end_reward3(r, ok, b, C, sc.tau, sc.loads)


@njit
def _end_check3(r: int, ok: bool, t0: float, b: K.Batch, C: np.ndarray, sc: Step3) -> bool:
    """The first part of :func:`_end_step3`: the step's mean torques into ``sc.tau``, the
    small-deflection check, the restore of a failed step, the clock; returns ``ok``."""
    y, p, Tm = b.Y[r], b.P[r], b.T
    mu = int(p[lx.MU3])
    nsub = int(C[T.substeps])
    tau = sc.tau
    tau[0] = sc.tacc[0] / nsub
    tau[1] = sc.tacc[1] / nsub
    if ok:
        for i in range(mu):  # small-deflection validity of the modal model
            if abs(y[lx.NQ0 + i]) > p[ix.L]:
                ok = False
    if not ok:
        ysave = sc.ysave
        for jj in range(y.shape[0]):
            y[jj] = ysave[jj]
        for a in range(2):
            if not math.isfinite(tau[a]):
                tau[a] = 0.0
    else:
        Tm[r] = t0 + C[T.dt_s]
    b.steps[r] += 1
    return ok


@njit
def _end_reward3(
    r: int, ok: bool, b: K.Batch, C: np.ndarray, tau: np.ndarray, loads: np.ndarray
) -> None:
    """The last part of :func:`_end_step3` (after the sensors and info row): reward and end
    code of rocket ``r`` (``tau`` the step's mean torques)."""
    y, Tm = b.Y[r], b.T
    inf = b.info[r]
    tmax2 = C[T.torque_limit_Nm] * C[T.torque_limit_Nm]
    b.code[r], b.reward[r] = reward_and_end(
        ok,
        inf[IN.attitude_error_rad],
        inf[IN.qalpha_Pa_rad],
        bending_ratio(inf[IN.root_moment_Nm], loads, C),
        (tau[0] * tau[0] + tau[1] * tau[1]) / tmax2,
        y[lx.POS + 1],
        Tm[r],
        C,
        b.terms[r],
    )


@njit
def _step_one3(
    r: int,
    action: np.ndarray,
    b: K.Batch,
    tabs: Tables,
    lt: LoadTables3D,
    C: np.ndarray,
    sc: Step3,
) -> None:
    """One control step of rocket ``r`` on the scratch ``sc`` (every entry written before it
    is read: the same values as fresh arrays)."""
    y, p, d = b.Y[r], b.P[r], b.D[r]
    TAB = tabs.TAB
    n = y.shape[0]
    k, ynew, md, tq, ws = sc.k, sc.ynew, sc.md, sc.tq, sc.ws
    _begin_step3(r, action, b, C, sc)
    t0 = b.T[r]
    wind, u, tacc = sc.wind, sc.u, sc.tacc
    lim, rl = C[T.theta2_limit_rad], C[T.rate_limit_radps]
    torque = C[T.angle_mode] == 0.0
    mode = _mode3(C)
    h = C[T.substep_s]
    nsub = int(C[T.substeps])
    ok = True
    nst = lt.SX.shape[0]
    M = sc.M
    loads = sc.loads  # max resultant |M| (N m), its station (m), max |M| / M_allow
    loads[0] = loads[1] = loads[2] = 0.0
    for st in range(nsub):
        _rk4(t0 + st * h, y, p, d, C, TAB, mode, u, wind, h, ynew, k, md, tq, tacc, ws)
        if nst:  # v1 station loads at the substep's start, k[0] = rhs there
            _substep_loads(t0 + st * h, y, k[0], p, d, C, TAB, wind, lt, M, loads)
        if not _finite_row(ynew):
            ok = False
            break
        for jj in range(n):
            y[jj] = ynew[jj]
        _normalise_quat(y)
        if torque:
            _clamp_gimbal(y, lim, rl)
    _end_step3(r, ok, t0, b, tabs, lt, C, sc)


# -- the batch-major path: blocks of BLOCK_ROWS rockets through kernel3d_batch --------------
#: rockets per block of the batch-major kernel (:mod:`~flexrocket_env.dynamics.kernel3d_batch`)
BLOCK_ROWS = 32

#: scratch of :func:`_step_block3`, arrays (quantity, rocket): the block's states ``Y`` (and
#: at the step's start ``YS``), RK4
#: stages ``K`` (5, n, nb), ``YN``, modal rows ``MD``, times ``tv``, ``tt``, step start
#: ``t0``, inputs ``U``, wind ``W``, torques ``TQ``, ``TACC``, ``TACCF`` (frozen at a failed
#: substep), the step's mean torques ``TAUM``, parameters transposed ``PT``, ``ok`` per rocket,
#: the kernel's scratch ``wb``
StepB = namedtuple(  # noqa: PYI024
    "StepB",
    ("Y", "YS", "K", "YN", "MD", "tv", "tt", "t0", "U", "W", "TQ", "TACC", "TACCF", "TAUM", "PT",
     "ok", "wb", "var"),
)  # fmt: skip


@njit
def step_scratch_block(
    n: int, mu: int, n_modal: int, n_params: int, nb: int, var: np.ndarray
) -> StepB:
    """Fresh :class:`StepB` for blocks of ``nb`` rockets (states of length ``n``); ``var`` the
    modal entries :func:`_modal_at_b` interpolates."""
    return StepB(
        np.empty((n, nb)), np.empty((n, nb)), np.empty((5, n, nb)), np.empty((n, nb)),
        np.empty((n_modal, nb)),
        np.empty(nb), np.empty(nb), np.empty(nb), np.empty((2, nb)), np.empty((3, nb)),
        np.empty((2, nb)), np.empty((2, nb)), np.empty((2, nb)), np.empty((2, nb)),
        np.empty((n_params, nb)), np.empty(nb, dtype=np.bool_), work3d_batch(mu, nb), var,
    )  # fmt: skip


@njit
def _modal_variable(b: K.Batch, tabs: Tables) -> np.ndarray:
    """The modal entries :func:`_modal_at_b` interpolates: all but those constant over the
    table (most of the 302 zero entries of ``paper_high_flex_3d``'s 409), whose interpolated
    value ``a + f (a - a)`` is ``a + 0.0`` at every time (f >= 0); the EI-factor and damping
    blocks always (scanned once per kernel call, not per block)."""
    mu = int(b.P[0, lx.MU3]) if b.P.shape[0] else 0
    TAB = tabs.TAB
    o = lx.modal_offsets(mu)
    const = np.ones(TAB.shape[1], dtype=np.bool_)
    for k in range(TAB.shape[1]):
        if o.k <= k < o.k + mu * mu or o.c <= k < o.c + mu * mu:  # EI factor, damping
            const[k] = False
        for j in range(TAB.shape[0]):
            if TAB[j, k] != TAB[0, k] or not math.isfinite(TAB[j, k]):
                const[k] = False
    return np.flatnonzero(~const)


@njit
def _block_scratch_for(b: K.Batch, tabs: Tables, var: np.ndarray) -> StepB:
    """:func:`step_scratch_block` sized for the rockets of batch ``b``, with the modal entries
    that are not in ``var`` (:func:`_modal_variable`) written once as ``a + 0.0``, so
    :func:`_modal_at_b` interpolates only ``var``, bit-identical."""
    mu = int(b.P[0, lx.MU3]) if b.P.shape[0] else 0
    TAB = tabs.TAB
    sb = step_scratch_block(b.Y.shape[1], mu, TAB.shape[1], b.P.shape[1], BLOCK_ROWS, var)
    const = np.ones(TAB.shape[1], dtype=np.bool_)
    for k in var:
        const[k] = False
    for k in range(TAB.shape[1]):
        if const[k]:
            for bb in range(BLOCK_ROWS):
                sb.MD[k, bb] = TAB[0, k] + 0.0
    return sb


@njit
def _block_ok(r0: int, b: K.Batch, lt: LoadTables3D, C: np.ndarray) -> bool:
    """Whether rows ``r0 .. r0 + BLOCK_ROWS`` can take the batch-major path: a full block,
    no v1 station loads or stop lock, the option flags the same (kernel3d_batch.uniform_block)."""
    if r0 + BLOCK_ROWS > b.Y.shape[0] or lt.SX.shape[0] != 0:
        return False
    if _mode3(C) == MODE_TORQUE_STOP:
        return False
    return uniform_block(b.P[r0 : r0 + BLOCK_ROWS])


@njit
def _modal_at_b(
    tv: np.ndarray, P: np.ndarray, D: np.ndarray, C: np.ndarray, TAB: np.ndarray,
    MD: np.ndarray, var: np.ndarray,
) -> None:  # fmt: skip
    """:func:`modal_at` of each rocket of a block into the columns of ``MD`` (same operations)
    for the table columns ``var`` (the others are constant, :func:`_block_scratch_for`)."""
    nb = MD.shape[1]
    mu = int(P[0, lx.MU3])
    o = lx.modal_offsets(mu)
    for bb in range(nb):
        d = D[bb]
        j, f = table_coordinate(tv[bb], C[T.burn_time_s], d[E3.flow_factor], int(C[T3.table_rows]))
        ra, rb = TAB[j], TAB[j + 1]
        for k in var:  # the others are constant (written once, _block_scratch_for)
            MD[k, bb] = ra[k] + f * (rb[k] - ra[k])
        fe = d[E3.ei_factor]
        if fe != 1.0:
            sf = math.sqrt(fe)
            for k in range(mu * mu):
                MD[o.k + k, bb] *= fe
                MD[o.c + k, bb] *= sf
        for i in range(mu):
            dz = d[E3.modal_damping_add + i]
            if dz != 0.0:
                kii = MD[o.k + i * mu + i, bb]
                eii = MD[o.e + i * mu + i, bb]
                MD[o.c + i * mu + i, bb] += 2.0 * dz * math.sqrt(max(kii * eii, 0.0))


@njit
def _rk4_b(
    P: np.ndarray, D: np.ndarray, C: np.ndarray, TAB: np.ndarray, mode: int, h: float,
    sb: StepB,
) -> None:  # fmt: skip
    """:func:`_rk4` of a block (states ``sb.Y`` at times ``sb.tv``, new states into
    ``sb.YN``, torques summed into ``sb.TACC``): the same stage times and updates."""
    Y, K4, YN, MD, tv, tt, TQ, TACC = sb.Y, sb.K, sb.YN, sb.MD, sb.tv, sb.tt, sb.TQ, sb.TACC
    U, W, PT, wb = sb.U, sb.W, sb.PT, sb.wb
    n, nb = Y.shape[0], Y.shape[1]
    tmp = K4[4]
    _modal_at_b(tv, P, D, C, TAB, MD, sb.var)
    rhs3d_batch(tv, Y, P, PT, MD, mode, U, W, K4[0], TQ, wb)
    for a in range(2):
        for bb in range(nb):
            TACC[a, bb] += TQ[a, bb] / 6.0
    for bb in range(nb):
        tt[bb] = tv[bb] + 0.5 * h
    _modal_at_b(tt, P, D, C, TAB, MD, sb.var)
    for s in range(1, 3):
        ks = K4[s - 1]
        for j in range(n):
            for bb in range(nb):
                tmp[j, bb] = Y[j, bb] + 0.5 * h * ks[j, bb]
        rhs3d_batch(tt, tmp, P, PT, MD, mode, U, W, K4[s], TQ, wb)
        for a in range(2):
            for bb in range(nb):
                TACC[a, bb] += TQ[a, bb] / 3.0
    k2 = K4[2]
    for j in range(n):
        for bb in range(nb):
            tmp[j, bb] = Y[j, bb] + h * k2[j, bb]
    for bb in range(nb):
        tt[bb] = tv[bb] + h
    _modal_at_b(tt, P, D, C, TAB, MD, sb.var)
    rhs3d_batch(tt, tmp, P, PT, MD, mode, U, W, K4[3], TQ, wb)
    for a in range(2):
        for bb in range(nb):
            TACC[a, bb] += TQ[a, bb] / 6.0
    k0, k1, k3 = K4[0], K4[1], K4[3]
    for j in range(n):
        for bb in range(nb):
            YN[j, bb] = Y[j, bb] + h / 6.0 * (
                k0[j, bb] + 2.0 * k1[j, bb] + 2.0 * k2[j, bb] + k3[j, bb]
            )


@njit
def _step_block3(
    r0: int,
    action: np.ndarray,
    b: K.Batch,
    tabs: Tables,
    lt: LoadTables3D,
    C: np.ndarray,
    sc: Step3,
    sb: StepB,
) -> None:
    """One control step of the rockets ``r0 .. r0 + BLOCK_ROWS`` (:func:`_block_ok`), the RK4
    steps batch-major (:func:`_rk4_b`), the rest per rocket as :func:`_step_one3`: the same
    values, bit for bit (a rocket whose RK4 step fails keeps its torque sum of that step and
    is not advanced further, as :func:`_step_one3` stops there)."""
    nb = BLOCK_ROWS
    P, D = b.P[r0 : r0 + nb], b.D[r0 : r0 + nb]
    Y, YN, PT, ok, TACC, TACCF = sb.Y, sb.YN, sb.PT, sb.ok, sb.TACC, sb.TACCF
    n = Y.shape[0]
    for bb in range(nb):
        r = r0 + bb
        _begin_step3(r, action, b, C, sc)
        y = b.Y[r]
        for j in range(n):
            Y[j, bb] = y[j]
            sb.YS[j, bb] = y[j]
        for a in range(2):
            sb.U[a, bb] = sc.u[a]
            TACC[a, bb] = 0.0
        for a in range(3):
            sb.W[a, bb] = sc.wind[a]
        for k in range(P.shape[1]):
            PT[k, bb] = P[bb, k]
        sb.t0[bb] = b.T[r]
        ok[bb] = True
    lim, rl = C[T.theta2_limit_rad], C[T.rate_limit_radps]
    torque = C[T.angle_mode] == 0.0
    mode = _mode3(C)
    h = C[T.substep_s]
    nsub = int(C[T.substeps])
    yc = sc.ynew
    for st in range(nsub):
        for bb in range(nb):
            sb.tv[bb] = sb.t0[bb] + st * h
        _rk4_b(P, D, C, tabs.TAB, mode, h, sb)
        alive = False
        for bb in range(nb):
            if not ok[bb]:
                continue
            for j in range(n):
                yc[j] = YN[j, bb]
            if not _finite_row(yc):
                ok[bb] = False
                TACCF[0, bb], TACCF[1, bb] = TACC[0, bb], TACC[1, bb]
                continue
            _normalise_quat(yc)
            if torque:
                _clamp_gimbal(yc, lim, rl)
            for j in range(n):
                Y[j, bb] = yc[j]
            alive = True
        if not alive:
            break
    # the end of the step as _end_step3, with the sensors' kernel evaluation batch-major:
    # the check, restore and clock per rocket, then one block evaluation at every rocket's
    # (state, time) after them with its step's input and wind (the arguments _measure3 gives
    # rhs3d_ws: bit-identical), then the sensors, info row and reward per rocket
    TAUM, tv = sb.TAUM, sb.tv
    for bb in range(nb):
        r = r0 + bb
        y = b.Y[r]
        for j in range(n):
            y[j] = Y[j, bb]
            sc.ysave[j] = sb.YS[j, bb]
        src = TACC if ok[bb] else TACCF
        sc.tacc[0], sc.tacc[1] = src[0, bb], src[1, bb]
        ok[bb] = _end_check3(r, ok[bb], sb.t0[bb], b, C, sc)
        TAUM[0, bb], TAUM[1, bb] = sc.tau[0], sc.tau[1]
        for j in range(n):
            Y[j, bb] = y[j]
        tv[bb] = b.T[r]
    DY = sb.K[0]
    _modal_at_b(tv, P, D, C, tabs.TAB, sb.MD, sb.var)
    rhs3d_batch(tv, Y, P, PT, sb.MD, mode, sb.U, sb.W, DY, sb.TQ, sb.wb)
    dy, tau, loads = sc.ynew, sc.tau, sc.loads
    loads[0] = loads[1] = loads[2] = 0.0  # no v1 station loads on this path (_block_ok)
    nt = int(C[T3.table_rows])
    for bb in range(nb):
        r = r0 + bb
        for j in range(n):
            dy[j] = DY[j, bb]
        tau[0], tau[1] = TAUM[0, bb], TAUM[1, bb]
        for a in range(3):
            sc.wind[a] = sb.W[a, bb]
        jt, ft = table_coordinate(tv[bb], C[T.burn_time_s], D[bb, E3.flow_factor], nt)
        # md: not read (no aerodynamic point on this path, uniform_block)
        _measure3_at(r, b, tabs, C, tau, sc.wind, dy, jt, ft, sc.md, lt, loads, sc.ws)
        _end_reward3(r, ok[bb], b, C, tau, loads)


#: rows per scratch (and per unit of work) of :func:`step3d_parallel`: one block of the
#: batch-major path
CHUNK_ROWS = BLOCK_ROWS


# entry points: the Batch and Tables fields positionally (see _kernels.step_serial)
# fmt: off
@njit
def step3d_rows(
    action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, TAB, ROOT, SPHI, SSLP,
    TIP, LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT, C
):  # noqa: ANN001
# fmt: on
    """One control step of every rocket, one by one (the batches of fewer than
    :data:`BLOCK_ROWS` rows: the single env). The same per-rocket path as
    :func:`step3d_serial`'s rows outside full blocks, without the batch-major block path, so
    that a single env does not compile it (it is most of the 3-D kernels' compile time)."""
    b = Batch(Y, T, P, D, seeds, steps, obs, info, terms, reward, code)
    tabs = Tables(TAB, ROOT, SPHI, SSLP, TIP)
    lt = LoadTables3D(LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT)
    sc = _scratch_for(b, tabs, lt)
    for r in range(Y.shape[0]):
        _step_one3(r, action, b, tabs, lt, C, sc)


# fmt: off
@njit
def step3d_serial(
    action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, TAB, ROOT, SPHI, SSLP,
    TIP, LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT, C
):  # noqa: ANN001
# fmt: on
    """One control step of every rocket, one thread (one scratch for all rows): full blocks
    of :data:`BLOCK_ROWS` rows batch-major where :func:`_block_ok`, other rows one by one."""
    b = Batch(Y, T, P, D, seeds, steps, obs, info, terms, reward, code)
    tabs = Tables(TAB, ROOT, SPHI, SSLP, TIP)
    lt = LoadTables3D(LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT)
    sc = _scratch_for(b, tabs, lt)
    nr = Y.shape[0]
    if nr < BLOCK_ROWS:  # the single env: no block scratch
        for r in range(nr):
            _step_one3(r, action, b, tabs, lt, C, sc)
        return
    sb = _block_scratch_for(b, tabs, _modal_variable(b, tabs))
    r = 0
    while r < nr:
        if _block_ok(r, b, lt, C):
            _step_block3(r, action, b, tabs, lt, C, sc, sb)
            r += BLOCK_ROWS
        else:
            _step_one3(r, action, b, tabs, lt, C, sc)
            r += 1


# fmt: off
@njit(parallel=True)
def step3d_parallel(
    action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, TAB, ROOT, SPHI, SSLP,
    TIP, LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT, C
):  # noqa: ANN001
# fmt: on
    """One control step of every rocket, numba threads over chunks of rows (one scratch per
    chunk of :data:`CHUNK_ROWS`; a full chunk batch-major where :func:`_block_ok`)."""
    b = Batch(Y, T, P, D, seeds, steps, obs, info, terms, reward, code)
    tabs = Tables(TAB, ROOT, SPHI, SSLP, TIP)
    lt = LoadTables3D(LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT)
    nr = Y.shape[0]
    var = _modal_variable(b, tabs) if nr >= BLOCK_ROWS else np.zeros(0, dtype=np.int64)
    for ch in prange((nr + CHUNK_ROWS - 1) // CHUNK_ROWS):
        sc = _scratch_for(b, tabs, lt)
        r0 = ch * CHUNK_ROWS
        if _block_ok(r0, b, lt, C):
            _step_block3(r0, action, b, tabs, lt, C, sc, _block_scratch_for(b, tabs, var))
        else:
            for r in range(r0, min(nr, r0 + CHUNK_ROWS)):
                _step_one3(r, action, b, tabs, lt, C, sc)


# fmt: off
@njit
def observe_rows3(
    rows, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, TAB, ROOT, SPHI, SSLP,
    TIP, LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT, C
):  # noqa: ANN001
# fmt: on
    """Observation and diagnostics of the given rows at their current state (after reset)."""
    b = Batch(Y, T, P, D, seeds, steps, obs, info, terms, reward, code)
    tabs = Tables(TAB, ROOT, SPHI, SSLP, TIP)
    lt = LoadTables3D(LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT)
    loads = np.zeros(3)  # no step yet: the station-load maxima start at 0
    dy = np.empty(Y.shape[1])
    md = np.empty(TAB.shape[1])
    u = np.zeros(2)
    tau = np.zeros(2)
    wind = np.empty(3)
    ws = work3d(int(P[0, lx.MU3]) if P.shape[0] else 0)
    for j in range(rows.shape[0]):
        r = rows[j]
        wind3(Y[r, lx.POS + 1], T[r], D[r], wind)
        _measure3(r, b, tabs, C, u, tau, wind, dy, md, lt, loads, ws)
