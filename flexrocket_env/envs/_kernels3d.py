"""JIT-compiled per-rocket work of one control step of ``FlexRocket3D-v0``.

The 3-D counterpart of :mod:`._kernels`: actuator (two axes), RK4 over the 3-D order-n kernel
(:func:`flexrocket_env.dynamics.kernel3d.rhs3d`, modal data interpolated from a
:class:`~flexrocket_env.dynamics.modal_table3d.ModalTable`), sensors, reward and end, for one
rocket (:func:`_step_one3`), run over the rows of a batch by :func:`step3d_serial` /
:func:`step3d_parallel`.  The pitch program, the angle servo and the noise generator are the
planar env's (:mod:`._kernels`), so the task constants ``C`` keep the planar indices and add
:data:`X_NT`, :data:`X_XS` after them.

Gimbal stops in torque mode: after every RK4 step an axis beyond its stop is put back on it
with its outward rate removed (an inelastic stop), as the rate limit is applied; in angle mode
the servo's acceleration keeps each axis inside (as in the planar env).

Tables (float64): ``TAB`` (nt, modal_size) packed modal rows; ``ROOT`` (nt, mu) root moment per
unit q; ``SPHI``, ``SSLP``, ``TIP`` (nt, 3 mu) station shapes, station slopes and nose shapes
(C-ordered (3, mu) rows).
"""

from __future__ import annotations

import math

import numpy as np

from ..dynamics import layout as ix
from ..dynamics import layout3d as lx
from ..dynamics._jit import njit, prange
from ..dynamics.kernel3d import rhs3d
from ..dynamics.kinematics3d import quat_to_dcm
from ..dynamics.loads3d import air_data3d
from ..dynamics.modal_table3d import table_coordinate, table_row
from . import _kernels as K
from ._kernels import _finite_row, _gauss, _servo_accel, pitch_reference, reward_and_end

# -- task constants: the planar ones, then
X_NT, X_XS, NC3 = K.NC, K.NC + 1, K.NC + 2

# -- per-rocket episode constants D (then mu added damping ratios)
(
    D_WPK,
    D_WAZ,
    D_WH,
    D_WSIG,
    D_GAMP,
    D_GAZ,
    D_GT0,
    D_GDUR,
    D_NG,
    D_NA,
    D_NF,
    D_FLOW,
    D_EI,
    ND3,
) = range(14)

# -- diagnostics (info) ----------------------------------------------------------------------
INFO_NAMES3 = (
    "time_s",
    "theta1_rad",
    "pitch_ref_rad",
    "pitch_error_rad",
    "yaw_rad",
    "yaw_error_rad",
    "roll_rad",
    "roll_rate_radps",
    "attitude_error_rad",
    "qbar_Pa",
    "alpha_rad",
    "qalpha_Pa_rad",
    "root_moment_Nm",
    "root_moment_pitch_Nm",
    "root_moment_yaw_Nm",
    "gimbal_torque_Nm",
    "yaw_gimbal_torque_Nm",
    "theta2_rad",
    "theta2_rate_radps",
    "yaw_gimbal_rad",
    "yaw_gimbal_rate_radps",
    "altitude_m",
    "speed_mps",
    "wind_mps",
    "wind_x_mps",
    "wind_z_mps",
    "tip_deflection_m",
    "tip_deflection_z_m",
    "downrange_m",
    "crossrange_m",
)
(
    I_T,
    I_TH1,
    I_REF,
    I_ERR,
    I_YAW,
    I_YERR,
    I_ROLL,
    I_ROLLR,
    I_AERR,
    I_QBAR,
    I_ALPHA,
    I_QALPHA,
    I_MROOT,
    I_MP,
    I_MY,
    I_TAU,
    I_TAUY,
    I_TH2,
    I_TH2D,
    I_D1,
    I_D1D,
    I_ALT,
    I_SPEED,
    I_WIND,
    I_WX,
    I_WZ,
    I_TIP,
    I_TIPZ,
    I_XDOWN,
    I_ZCROSS,
    NI3,
) = range(31)

#: observation size in ``sensors`` mode
N_OBS_SENSORS3 = 17


def n_obs_full3(mu: int) -> int:
    """Length of the ``full_state`` observation for ``mu`` modes."""
    return 21 + 2 * mu


@njit
def wind3(height: float, t: float, d: np.ndarray, out: np.ndarray) -> None:
    """Inertial wind (m/s) into ``out`` (3,): the planar profile and gust of
    :func:`._kernels.wind_speed`, each blowing along its own azimuth (cos psi, 0, sin psi)."""
    w = 0.0
    if d[D_WSIG] > 0.0:
        z = (height - d[D_WH]) / d[D_WSIG]
        w = d[D_WPK] * math.exp(-0.5 * z * z)
    out[0] = w * math.cos(d[D_WAZ])
    out[1] = 0.0
    out[2] = w * math.sin(d[D_WAZ])
    dt = t - d[D_GT0]
    if d[D_GDUR] > 0.0 and 0.0 <= dt < d[D_GDUR]:
        g = d[D_GAMP] * 0.5 * (1.0 - math.cos(2.0 * math.pi * dt / d[D_GDUR]))
        out[0] += g * math.cos(d[D_GAZ])
        out[2] += g * math.sin(d[D_GAZ])


@njit
def modal_at(
    t: float, p: np.ndarray, d: np.ndarray, C: np.ndarray, TAB: np.ndarray, md: np.ndarray
) -> tuple[int, float]:
    """Modal data of rocket (p, d) at time t into ``md``: the table row interpolated at the
    rocket's nominal burn time, its EI factor on the stiffness block (damping x sqrt), its
    added damping ratios on the diagonal.  Returns the table coordinate (j, f)."""
    j, f = table_coordinate(t, C[K.C_TB], d[D_FLOW], int(C[X_NT]))
    table_row(TAB, j, f, md)
    mu = int(p[lx.MU3])
    o = lx.modal_offsets(mu)
    fe = d[D_EI]
    if fe != 1.0:
        sf = math.sqrt(fe)
        for k in range(mu * mu):
            md[o[9] + k] *= fe
            md[o[10] + k] *= sf
    for i in range(mu):
        dz = d[ND3 + i]
        if dz != 0.0:
            kii = md[o[9] + i * mu + i]
            eii = md[o[6] + i * mu + i]
            md[o[10] + i * mu + i] += 2.0 * dz * math.sqrt(max(kii * eii, 0.0))
    return j, f


@njit
def _lerp(tab: np.ndarray, j: int, f: float, k: int) -> float:
    return tab[j, k] + f * (tab[j + 1, k] - tab[j, k])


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
) -> None:
    """One classical RK4 step of the 3-D kernel (input held); ``tacc`` += the step's
    RK4-weighted gimbal torques."""
    n = y.shape[0]
    tmp = k[4]
    modal_at(t, p, d, C, TAB, md)
    rhs3d(t, y, p, md, mode, u, wind, k[0], tq)
    tacc[0] += tq[0] / 6.0
    tacc[1] += tq[1] / 6.0
    modal_at(t + 0.5 * h, p, d, C, TAB, md)
    for s in range(1, 3):
        for j in range(n):
            tmp[j] = y[j] + 0.5 * h * k[s - 1, j]
        rhs3d(t + 0.5 * h, tmp, p, md, mode, u, wind, k[s], tq)
        tacc[0] += tq[0] / 3.0
        tacc[1] += tq[1] / 3.0
    for j in range(n):
        tmp[j] = y[j] + h * k[2, j]
    modal_at(t + h, p, d, C, TAB, md)
    rhs3d(t + h, tmp, p, md, mode, u, wind, k[3], tq)
    tacc[0] += tq[0] / 6.0
    tacc[1] += tq[1] / 6.0
    for j in range(n):
        ynew[j] = y[j] + h / 6.0 * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])


@njit
def _measure3(
    r: int,
    Y: np.ndarray,
    Tm: np.ndarray,
    P: np.ndarray,
    D: np.ndarray,
    TAB: np.ndarray,
    ROOT: np.ndarray,
    SPHI: np.ndarray,
    SSLP: np.ndarray,
    TIP: np.ndarray,
    seeds: np.ndarray,
    steps: np.ndarray,
    C: np.ndarray,
    u: np.ndarray,
    tau: np.ndarray,
    wind: np.ndarray,
    dy: np.ndarray,
    md: np.ndarray,
    obs: np.ndarray,
    info: np.ndarray,
) -> None:
    """Observation and diagnostics of rocket ``r`` at its current state (dy, md: scratch)."""
    y, p, d = Y[r], P[r], D[r]
    t = Tm[r]
    mu = int(p[lx.MU3])
    q0, qd0 = lx.NQ0, lx.NQ0 + mu
    mode = lx.MODE_ACCEL if C[K.C_ANGLE] != 0.0 else lx.MODE_TORQUE
    j, f = modal_at(t, p, d, C, TAB, md)
    tq = np.empty(2)
    # a non-finite state (only one set from outside) gives a non-finite dy, never an
    # exception: the kernel's solvers do not raise (dynamics/_small_linalg.py)
    rhs3d(t, y, p, md, mode, u, wind, dy, tq)
    Cm = quat_to_dcm(y[lx.QUAT : lx.QUAT + 4])
    ref = pitch_reference(t, C)
    # attitude error: Re = Rz(ref)^t C = I + skew(phi) for small errors (phi: body relative
    # to the reference attitude; phi_z = pitch - ref, phi_y = yaw, phi_x = roll)
    cr, sr = math.cos(ref), math.sin(ref)
    Re = np.empty((3, 3))
    for c in range(3):
        Re[0, c] = cr * Cm[0, c] + sr * Cm[1, c]
        Re[1, c] = -sr * Cm[0, c] + cr * Cm[1, c]
        Re[2, c] = Cm[2, c]
    vx = 0.5 * (Re[2, 1] - Re[1, 2])
    vy = 0.5 * (Re[0, 2] - Re[2, 0])
    vz = 0.5 * (Re[1, 0] - Re[0, 1])
    sa = math.sqrt(vx * vx + vy * vy + vz * vz)
    ang = math.atan2(sa, 0.5 * (Re[0, 0] + Re[1, 1] + Re[2, 2] - 1.0))
    sc = ang / sa if sa > 1e-12 else 1.0
    phy, phz = vy * sc, vz * sc
    e_p, e_y = -phz, -phy
    qbar, alpha, _n2, _n3 = air_data3d(Cm, y[lx.VEL : lx.VEL + 3], y[lx.POS + 1], p, wind)
    # elastic station quantities (deflection d, its acceleration, section rotations)
    n_p = mu // 2
    dv1 = dv2 = da1 = da2 = 0.0
    rz = rzd = ry = ryd = 0.0
    mp = my = 0.0
    tip1 = tip2 = 0.0
    for i in range(mu):
        qi, qdi, qddi = y[q0 + i], y[qd0 + i], dy[qd0 + i]
        ph1, ph2 = _lerp(SPHI, j, f, mu + i), _lerp(SPHI, j, f, 2 * mu + i)
        sl1, sl2 = _lerp(SSLP, j, f, mu + i), _lerp(SSLP, j, f, 2 * mu + i)
        dv1 += ph1 * qi
        dv2 += ph2 * qi
        da1 += ph1 * qddi
        da2 += ph2 * qddi
        rz += sl1 * qi  # rotation about z1: + d(w_y)/dx
        rzd += sl1 * qdi
        ry -= sl2 * qi  # rotation about y1: - d(w_z)/dx
        ryd -= sl2 * qdi
        m = _lerp(ROOT, j, f, i) * d[D_EI] * qi
        if i < n_p:
            mp += m
        else:
            my += m
        tip1 += _lerp(TIP, j, f, mu + i) * qi
        tip2 += _lerp(TIP, j, f, 2 * mu + i) * qi
    mroot = math.sqrt(mp * mp + my * my)
    w0, w1, w2 = y[lx.OMG], y[lx.OMG + 1], y[lx.OMG + 2]
    k = int(steps[r])
    s = seeds[r]
    att_p = ref + phz + rz + d[D_NA] * _gauss(s, k, 0)
    gyro_p = w2 + rzd + d[D_NG] * _gauss(s, k, 1)
    att_y = phy + ry + d[D_NA] * _gauss(s, k, 3)
    gyro_y = w1 + ryd + d[D_NG] * _gauss(s, k, 4)
    # specific force at the station r = (x_s, d1, d2): a^O + alpha x r + w x (w x r) + d_ddot - g
    v0, v1, v2 = y[lx.VEL], y[lx.VEL + 1], y[lx.VEL + 2]
    a1 = dy[lx.VEL + 1] + (w2 * v0 - w0 * v2)
    a2 = dy[lx.VEL + 2] + (w0 * v1 - w1 * v0)
    al0, al1, al2 = dy[lx.OMG], dy[lx.OMG + 1], dy[lx.OMG + 2]
    rx, r1, r2 = C[X_XS], dv1, dv2
    c0 = w1 * r2 - w2 * r1  # w x r
    c1 = w2 * rx - w0 * r2
    c2 = w0 * r1 - w1 * rx
    g = p[ix.G]
    fy = a1 + (al2 * rx - al0 * r2) + (w2 * c0 - w0 * c2) + da1 + g * Cm[1, 1]
    fz = a2 + (al0 * r1 - al1 * rx) + (w0 * c1 - w1 * c0) + da2 + g * Cm[1, 2]
    fy += d[D_NF] * _gauss(s, k, 2)
    fz += d[D_NF] * _gauss(s, k, 5)
    speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    lim, rl, tb = C[K.C_TH2LIM], C[K.C_RATELIM], C[K.C_TB]
    if C[K.C_FULL] == 0.0:
        obs[0] = att_p / (0.5 * math.pi)
        obs[1] = gyro_p / 0.1
        obs[2] = fy / 9.80665
        obs[3] = y[lx.POS + 1] / 5.0e4
        obs[4] = speed / 2.0e3
        obs[5] = qbar / 6.0e4
        obs[6] = y[lx.GPITCH] / lim
        obs[7] = y[lx.GPITCHD] / rl
        obs[8] = ref / (0.5 * math.pi)
        obs[9] = (ref - att_p) / 0.1
        obs[10] = (tb - t) / tb
        obs[11] = att_y / 0.1
        obs[12] = gyro_y / 0.1
        obs[13] = fz / 9.80665
        obs[14] = y[lx.GYAW] / lim
        obs[15] = y[lx.GYAWD] / rl
        obs[16] = w0 / 0.1
        nobs = N_OBS_SENSORS3
    else:
        for a in range(3):
            obs[a] = y[lx.POS + a] / 5.0e4
        for a in range(4):
            obs[3 + a] = y[lx.QUAT + a]
        obs[7] = v0 / 2.0e3
        obs[8] = v1 / 100.0
        obs[9] = v2 / 100.0
        obs[10] = w0 / 0.1
        obs[11] = w1 / 0.1
        obs[12] = w2 / 0.1
        obs[13] = y[lx.GPITCH] / lim
        obs[14] = y[lx.GYAW] / lim
        obs[15] = y[lx.GPITCHD] / rl
        obs[16] = y[lx.GYAWD] / rl
        for i in range(mu):
            obs[17 + i] = y[q0 + i] / 0.1
            obs[17 + mu + i] = y[qd0 + i] / 1.0
        jj = 17 + 2 * mu
        obs[jj] = ref / (0.5 * math.pi)
        obs[jj + 1] = e_p / 0.1
        obs[jj + 2] = e_y / 0.1
        obs[jj + 3] = (tb - t) / tb
        nobs = jj + 4
    clip = C[K.C_CLIP]
    for jj in range(nobs):
        v = obs[jj]
        if v != v:  # never expected (states are checked finite); keep the space's contract
            v = 0.0
        obs[jj] = min(max(v, -clip), clip)
    info[I_T] = t
    info[I_TH1] = math.atan2(Cm[1, 0], Cm[0, 0])
    info[I_REF] = ref
    info[I_ERR] = e_p
    info[I_YAW] = -math.asin(max(-1.0, min(1.0, Cm[2, 0])))
    info[I_YERR] = e_y
    info[I_ROLL] = math.atan2(Cm[2, 1], Cm[2, 2])
    info[I_ROLLR] = w0
    info[I_AERR] = math.sqrt(e_p * e_p + e_y * e_y)
    info[I_QBAR] = qbar
    info[I_ALPHA] = alpha
    info[I_QALPHA] = qbar * abs(alpha)
    info[I_MROOT] = mroot
    info[I_MP] = mp
    info[I_MY] = my
    info[I_TAU] = tau[1]
    info[I_TAUY] = tau[0]
    info[I_TH2] = y[lx.GPITCH]
    info[I_TH2D] = y[lx.GPITCHD]
    info[I_D1] = y[lx.GYAW]
    info[I_D1D] = y[lx.GYAWD]
    info[I_ALT] = y[lx.POS + 1]
    info[I_SPEED] = speed
    info[I_WIND] = math.sqrt(wind[0] * wind[0] + wind[2] * wind[2])
    info[I_WX] = wind[0]
    info[I_WZ] = wind[2]
    info[I_TIP] = tip1
    info[I_TIPZ] = tip2
    info[I_XDOWN] = y[lx.POS]
    info[I_ZCROSS] = y[lx.POS + 2]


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


@njit
def _step_one3(
    r: int,
    action: np.ndarray,
    Y: np.ndarray,
    Tm: np.ndarray,
    P: np.ndarray,
    D: np.ndarray,
    TAB: np.ndarray,
    ROOT: np.ndarray,
    SPHI: np.ndarray,
    SSLP: np.ndarray,
    TIP: np.ndarray,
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
    mu = int(p[lx.MU3])
    k = np.empty((5, n))
    ynew = np.empty(n)
    md = np.empty(TAB.shape[1])
    tq = np.empty(2)
    tacc = np.zeros(2)
    ysave = y.copy()
    t0 = Tm[r]
    ap = min(max(action[r, 0], -1.0), 1.0)  # pitch axis (delta_2)
    ayw = min(max(action[r, 1], -1.0), 1.0)  # yaw axis (delta_1)
    wind = np.empty(3)
    wind3(y[lx.POS + 1], t0, d, wind)
    u = np.empty(2)  # kernel order: (delta_1 yaw, delta_2 pitch)
    lim, rl = C[K.C_TH2LIM], C[K.C_RATELIM]
    torque = C[K.C_ANGLE] == 0.0
    if torque:
        mode = lx.MODE_TORQUE
        u[0] = ayw * C[K.C_TAUMAX]
        u[1] = ap * C[K.C_TAUMAX]
    else:
        mode = lx.MODE_ACCEL
        u[0] = _servo_accel(y[lx.GYAW], y[lx.GYAWD], ayw * lim, C)
        u[1] = _servo_accel(y[lx.GPITCH], y[lx.GPITCHD], ap * lim, C)
    h = C[K.C_H]
    nsub = int(C[K.C_NSUB])
    ok = True
    for st in range(nsub):
        _rk4(t0 + st * h, y, p, d, C, TAB, mode, u, wind, h, ynew, k, md, tq, tacc)
        if not _finite_row(ynew):
            ok = False
            break
        for jj in range(n):
            y[jj] = ynew[jj]
        _normalise_quat(y)
        if torque:
            _clamp_gimbal(y, lim, rl)
    tau = np.empty(2)
    tau[0] = tacc[0] / nsub
    tau[1] = tacc[1] / nsub
    if ok:
        for i in range(mu):  # small-deflection validity of the modal model
            if abs(y[lx.NQ0 + i]) > p[ix.L]:
                ok = False
    if not ok:
        for jj in range(n):
            y[jj] = ysave[jj]
        for a in range(2):
            if not math.isfinite(tau[a]):
                tau[a] = 0.0
    else:
        Tm[r] = t0 + C[K.C_DT]
    steps[r] += 1
    _measure3(
        r, Y, Tm, P, D, TAB, ROOT, SPHI, SSLP, TIP, seeds, steps, C, u, tau, wind, ynew, md,
        obs[r], info[r],
    )  # fmt: skip
    inf = info[r]
    tmax2 = C[K.C_TAUMAX] * C[K.C_TAUMAX]
    code[r], reward[r] = reward_and_end(
        ok,
        inf[I_AERR],
        inf[I_QALPHA],
        inf[I_MROOT],
        (tau[0] * tau[0] + tau[1] * tau[1]) / tmax2,
        y[lx.POS + 1],
        Tm[r],
        C,
        terms[r],
    )


@njit
def step3d_serial(
    action, Y, Tm, P, D, TAB, ROOT, SPHI, SSLP, TIP, seeds, steps, C, obs, info, terms, reward, code
):  # noqa: ANN001, E501
    """One control step of every rocket, one thread."""
    for r in range(Y.shape[0]):
        _step_one3(
            r, action, Y, Tm, P, D, TAB, ROOT, SPHI, SSLP, TIP, seeds, steps, C, obs, info,
            terms, reward, code,
        )  # fmt: skip


@njit(parallel=True)
def step3d_parallel(
    action, Y, Tm, P, D, TAB, ROOT, SPHI, SSLP, TIP, seeds, steps, C, obs, info, terms, reward, code
):  # noqa: ANN001, E501
    """One control step of every rocket, numba threads over the rows."""
    for r in prange(Y.shape[0]):
        _step_one3(
            r, action, Y, Tm, P, D, TAB, ROOT, SPHI, SSLP, TIP, seeds, steps, C, obs, info,
            terms, reward, code,
        )  # fmt: skip


@njit
def observe_rows3(rows, Y, Tm, P, D, TAB, ROOT, SPHI, SSLP, TIP, seeds, steps, C, obs, info):  # noqa: ANN001
    """Observation and diagnostics of the given rows at their current state (after reset)."""
    n = Y.shape[1]
    dy = np.empty(n)
    md = np.empty(TAB.shape[1])
    u = np.zeros(2)
    tau = np.zeros(2)
    wind = np.empty(3)
    for j in range(rows.shape[0]):
        r = rows[j]
        wind3(Y[r, lx.POS + 1], Tm[r], D[r], wind)
        _measure3(
            r, Y, Tm, P, D, TAB, ROOT, SPHI, SSLP, TIP, seeds, steps, C, u, tau, wind, dy, md,
            obs[r], info[r],
        )  # fmt: skip
