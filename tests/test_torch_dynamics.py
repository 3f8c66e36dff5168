"""Differentiable torch dynamics (flexrocket_env.torchdyn, issue 18 item 1).

Two implementations agree: the torch kernel against the numba kernel on random states of
every model option set (both modes, with and without modes, at and away from the angle
stops), after RK4 steps, and in the sensor model; autograd against finite differences
(``torch.autograd.gradcheck``) and against the central-difference Jacobians of
``dynamics.linearize`` at a frozen time of the nominal flight.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch (the 'diff' or 'rl' extra) not installed")

from flexrocket_env import torchdyn as td  # noqa: E402
from flexrocket_env.config import load_vehicle  # noqa: E402
from flexrocket_env.dynamics import integrators, kernel, section_loads  # noqa: E402
from flexrocket_env.dynamics import layout as ix  # noqa: E402
from flexrocket_env.dynamics.basis import planar_basis  # noqa: E402
from flexrocket_env.dynamics.linearize import jacobians  # noqa: E402
from flexrocket_env.dynamics.params import (  # noqa: E402
    ConfigError,
    ModelOptions,
    model_options,
    with_overrides,
)
from flexrocket_env.records import (  # noqa: E402
    ENDS,
    EPISODE,
    INFO,
    INFO_V1,
    PARAMS,
    REWARDS,
    SENSORS,
    STATE,
    TASK,
)
from flexrocket_env.torchdyn import bench  # noqa: E402

ACCEL, TORQUE = ix.MODE_ACCEL, ix.MODE_TORQUE
K_TASK = TASK.at


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """Small element-wise batches: one intra-op thread is much faster on shared cores."""
    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(saved)


LIM = 0.1  # nozzle angle stops (rad) of the random-state batches
RTOL = 1e-12  # the agreement asked for (issue 18)

# every value of every model switch (2 x 3 x 3 x 3 x 2^4 = 864 v0 option sets), with the
# FlexRocket-v1 fidelity switches where they are valid (alpha_point needs aero=normal_force,
# axial_load_drag also geometric_stiffness=axial_load): 864 + 288 + 2 x 96 = 1344 sets
CHOICES = {
    "thrust_path": ("centroid", "gimbal"),
    "geometric_stiffness": ("tip_load", "axial_load", "off"),
    "gravity": ("midpoint", "distributed", "off"),
    "aero": ("printed", "normal_force", "off"),
    "thrust": (True, False),
    "mass_loss": (True, False),
    "modal_damping": (True, False),
    "jet_damping": (False, True),
    "alpha_point": ("gimbal", "center_of_pressure"),
    "axial_load_drag": (False, True),
}


def _valid(combo: tuple) -> ModelOptions | None:
    try:
        return ModelOptions(**dict(zip(CHOICES, combo)))
    except ConfigError:
        return None


ALL_OPTIONS = [o for o in map(_valid, itertools.product(*CHOICES.values())) if o is not None]
V1_OPTIONS = [o for o in ALL_OPTIONS if o.alpha_point != "gimbal" or o.axial_load_drag]
NAMED = ("paper", "physical")


def vehicles() -> dict[str, object]:
    """Rigid, two modes without damping, four damped modes with a per-radian aero table."""
    v4 = with_overrides(
        load_vehicle("paper_high_flex"),
        {
            "body.n_modes": 4,
            "body.modal_damping": [0.02, 0.03, 0.01, 0.05],
            "aero.alpha_unit": "rad",
        },
    )
    return {
        "rigid": load_vehicle("paper_rigid"),
        "low_flex_2": load_vehicle("paper_low_flex"),
        "high_flex_4": v4,
    }


VEHICLES = vehicles()


def random_batch(p_rows: np.ndarray, mode: int, rng: np.random.Generator):
    """Random states, times, inputs and winds over a flight envelope, one per parameter row;
    a quarter of the rows sit on a nozzle stop (the torque mode's lock), a few at rest."""
    N = p_rows.shape[0]
    mu = int(p_rows[0, ix.MU])
    Y = np.zeros((N, ix.state_size(mu)))
    Y[:, ix.X] = rng.normal(0.0, 2e3, N)
    Y[:, ix.Y] = rng.uniform(0.0, 4e4, N)
    Y[:, ix.TH1] = rng.uniform(0.3, 1.7, N)
    Y[:, ix.U1] = rng.uniform(0.0, 1.5e3, N)
    Y[:, ix.U2] = rng.normal(0.0, 30.0, N)
    Y[:, ix.W] = rng.normal(0.0, 0.1, N)
    Y[:, ix.TH2] = rng.uniform(-LIM, LIM, N)
    Y[:, ix.TH2D] = rng.normal(0.0, 0.3, N)
    Y[:, ix.NQ0 : ix.NQ0 + mu] = rng.normal(0.0, 0.02, (N, mu))
    Y[:, ix.NQ0 + mu :] = rng.normal(0.0, 0.2, (N, mu))
    stop = rng.random(N) < 0.25
    side = np.where(rng.random(N) < 0.5, 1.0, -1.0)
    Y[stop, ix.TH2] = side[stop] * LIM
    Y[stop, ix.TH2D] = side[stop] * np.abs(Y[stop, ix.TH2D]) * (rng.random(stop.sum()) < 0.5)
    rest = rng.random(N) < 0.05
    Y[rest, ix.U1] = Y[rest, ix.U2] = 0.0  # at rest: zero airspeed, alpha = 0
    t = rng.uniform(0.0, 80.0, N)  # before and after burnout (70 s)
    t[rng.random(N) < 0.05] = 0.0
    scale = 2.0 if mode == ACCEL else 2e4
    u = rng.normal(0.0, scale, N)
    wind = rng.normal(0.0, 15.0, N)
    wind[rest] = 0.0
    return Y, t, u, wind


def numba_rhs(t, Y, P, mode, u, wind):
    D = np.empty_like(Y)
    tau = np.array([kernel.rhs(t[r], Y[r], P[r], mode, u[r], wind[r], D[r]) for r in range(len(Y))])
    return D, tau


def as_t(*arrays):
    return [torch.as_tensor(a, dtype=torch.float64) for a in arrays]


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Max over entries of |a - b| / max(|b|, rms of b's column over the batch).

    Relative to the entry, floored by the typical size of that quantity: an entry that is the
    small difference of large terms (theta2_ddot = (tau - hinge) / J2 of a torque-mode row
    near balance) carries the round-off of the terms, not of the result.
    """
    if b.ndim == 1:  # one quantity over the batch
        a, b = a[:, None], b[:, None]
    rms = np.sqrt(np.mean(b * b, axis=0))
    d = np.abs(a - b)
    return float(np.max(np.where(d == 0.0, 0.0, d / np.maximum(np.abs(b), rms)), initial=0.0))


def rel_diff_entry(a: np.ndarray, b: np.ndarray) -> float:
    """Max over entries of |a - b| / |b| (reported, not asserted: see :func:`rel_diff`)."""
    d = np.abs(a - b)
    return float(np.max(np.where(d == 0.0, 0.0, d / np.maximum(np.abs(b), 1e-300)), initial=0.0))


_PACKED: dict[tuple[int, ModelOptions], np.ndarray] = {}


def option_rows(vehicle, options) -> np.ndarray:
    """Packed parameter rows, one per option set (packed once per vehicle and option set)."""
    rows = []
    for o in options:
        key = (id(vehicle), o)
        if key not in _PACKED:
            _PACKED[key] = ix.pack(vehicle, o, theta2_limit_rad=LIM)
        rows.append(_PACKED[key])
    return np.stack(rows)


@pytest.mark.parametrize("mode", [ACCEL, TORQUE], ids=["accel", "torque"])
@pytest.mark.parametrize("vname", list(VEHICLES))
def test_rhs_equals_numba_on_every_option_set(vname: str, mode: int) -> None:
    rng = np.random.default_rng(18 + mode)
    v = VEHICLES[vname]
    opts = ALL_OPTIONS + [model_options(n) for n in NAMED] * 8
    P = np.repeat(option_rows(v, opts), 2, axis=0)  # two random states per option set
    Y, t, u, wind = random_batch(P, mode, rng)
    D, tau = numba_rhs(t, Y, P, mode, u, wind)
    Pr = np.array(P, dtype=float)
    dy, tau_t = td.rhs(*as_t(t, Y, Pr), mode, *as_t(u, wind))
    # rows of every option set, mixed in one batch: the switches are chosen per row
    assert rel_diff(dy.numpy(), D) < RTOL and rel_diff(tau_t.numpy(), tau) < RTOL
    if mode == TORQUE:  # the stop lock fired on some rows (dy[TH2] = 0 with a nonzero rate)
        locked = (D[:, ix.TH2] == 0.0) & (Y[:, ix.TH2D] != 0.0)
        assert 10 < locked.sum() < len(Y) // 4
    # one shared parameter vector broadcasts over the batch
    dy1, _ = td.rhs(*as_t(t, Y, Pr[0]), mode, *as_t(u, wind))
    D1, _ = numba_rhs(t, Y, np.broadcast_to(P[0], P.shape), mode, u, wind)
    assert rel_diff(dy1.numpy(), D1) < RTOL


@pytest.mark.parametrize("mode", [ACCEL, TORQUE], ids=["accel", "torque"])
@pytest.mark.parametrize("vname", ["rigid", "high_flex_4"])
def test_rk4_steps_equal_numba(vname: str, mode: int) -> None:
    """50 steps of the env's RK4 (h = 5 ms) from random states, the named option sets, a
    random sample of the other v0 sets and of the v1 sets, inputs varying over the stages:
    same states and torques.  Some random states of the v1 sets are violent enough to diverge
    within the 0.25 s (at high dynamic pressure, the air data of the bending nose section):
    those rows go non-finite in both kernels at the same step, the others agree to 1e-12."""
    rng = np.random.default_rng(7)
    v = VEHICLES[vname]
    v0 = [o for o in ALL_OPTIONS if o not in V1_OPTIONS]
    opts = [model_options(n) for n in NAMED] + [
        v0[i] for i in rng.choice(len(v0), 30, replace=False)
    ]
    n_v0 = len(opts)
    rng1 = np.random.default_rng(8)
    opts += [V1_OPTIONS[i] for i in rng1.choice(len(V1_OPTIONS), 30, replace=False)]
    P = option_rows(v, opts)
    Y, t, u, wind = random_batch(P, mode, rng)
    t = np.minimum(t, 60.0)  # keep the burnout (a step in thrust) out of the 0.25 s window
    h, nsteps = 5e-3, 50
    Pr = np.array(P, dtype=float)
    Yn, Yt = Y.copy(), torch.as_tensor(Y)
    k, out = np.empty((5, Y.shape[1])), np.empty(Y.shape[1])
    for s in range(nsteps):
        u0, uh, u1 = (u * (1.0 + 0.1 * np.sin(s + f)) for f in (0.0, 0.5, 1.0))
        ts = t + s * h
        tau_n = np.empty(len(Y))
        for r in range(len(Y)):
            tau_n[r] = integrators.rk4_step(
                ts[r], Yn[r], P[r], mode, u0[r], uh[r], u1[r], wind[r], h, out, k
            )
            Yn[r] = out
        Yt, tau_t = td.rk4_step(*as_t(ts), Yt, *as_t(Pr), mode, *as_t(u0, uh, u1, wind), h)
        ok = np.isfinite(Yn).all(axis=1)
        assert np.array_equal(np.isfinite(Yt.numpy()).all(axis=1), ok)  # diverged alike
        assert rel_diff(tau_t.numpy()[ok], tau_n[ok]) < RTOL
    assert ok[:n_v0].all() and ok.sum() >= len(ok) - 10
    # the stop held the nozzle inside +-LIM in both
    assert np.all(np.abs(Yn[ok, ix.TH2]) <= LIM) and np.all(np.abs(Yt[ok, ix.TH2].numpy()) <= LIM)
    assert rel_diff(Yt.numpy()[ok], Yn[ok]) < RTOL


def test_rk4_steps_equal_the_batched_numba_integrator() -> None:
    """Inputs held over a control interval: the torch rk4_steps against integrators.rk4_batch."""
    rng = np.random.default_rng(3)
    v = VEHICLES["low_flex_2"]
    P = option_rows(v, [model_options(n) for n in NAMED] * 16)
    for mode in (ACCEL, TORQUE):
        Y, t, u, wind = random_batch(P, mode, rng)
        Yn, tau_n = Y.copy(), np.empty(len(Y))
        integrators.rk4_batch(30.0, Yn, P, mode, u, wind, 4e-3, 5, tau_n)
        Pr = np.array(P, dtype=float)
        Yt, tau_t = td.rk4_steps(30.0, *as_t(Y, Pr), mode, *as_t(u, wind), 4e-3, 5)
        assert rel_diff(Yt.numpy(), Yn) < RTOL and rel_diff(tau_t.numpy(), tau_n) < RTOL


# -- gradients --------------------------------------------------------------------------
CONTINUOUS = (  # parameter entries a fit may adjust (the flags and n_modes are switches)
    "length_m",
    "body_mass_kg",
    "mass_flow_kgps",
    "thrust_N",
    "nozzle_inertia_kgm2",
    "rho0_kgpm3",
    "cy_alpha",
    "cm_alpha",
    "xcp_m",
    "stiffness_Npm",
    "zeta",
    "phi_cp",
    "kg",
)


def _gradcheck_inputs(vname: str, options: str, mode: int):
    rng = np.random.default_rng(11)
    v = VEHICLES[vname]
    P = option_rows(v, [model_options(options, jet_damping=True)] * 3)
    Y, t, u, wind = random_batch(P, mode, rng)
    Y[:, ix.TH2] = rng.uniform(-0.5 * LIM, 0.5 * LIM, 3)  # away from the stops
    Y[:, ix.U1] = np.maximum(Y[:, ix.U1], 50.0)  # moving (alpha is smooth)
    t = rng.uniform(1.0, 60.0, 3)  # away from lift-off and burnout
    p0 = np.array(P[0], dtype=float)
    mu = int(p0[PARAMS.index("n_modes")])
    idx = np.concatenate(
        [np.arange(PARAMS.size(mu))[PARAMS.slice(n, mu)] for n in CONTINUOUS]
    ).tolist()
    return mu, p0, idx, Y, t, u, wind


@pytest.mark.parametrize(
    "vname,options", [("rigid", "paper"), ("high_flex_4", "paper"), ("high_flex_4", "physical")]
)
@pytest.mark.parametrize("mode", [ACCEL, TORQUE], ids=["accel", "torque"])
def test_gradcheck_rhs_rk4_and_sensors(vname: str, options: str, mode: int) -> None:
    """Autograd equals finite differences (gradcheck, float64) with respect to the state, the
    time, the input, the wind and the continuous parameter entries, for the right-hand side,
    an RK4 step and the sensor outputs."""
    mu, p0, idx, Y, t, u, wind = _gradcheck_inputs(vname, options, mode)
    from flexrocket_env.dynamics.linearize import state_scales

    # every input as a dimensionless perturbation z of its base value, x = x0 + s z with
    # s = max(|x0|, typical size): the finite-difference steps eps s are balanced across
    # inputs as in dynamics.linearize (a bare 1e-6 s step in time would drown in rounding)
    T = lambda a: torch.as_tensor(np.asarray(a, dtype=float))  # noqa: E731
    base = T(p0)
    sp = T(np.maximum(np.abs(p0[idx]), 1e-3))
    sy = T(np.maximum(np.abs(Y), state_scales(P_numba_scales(mu))))
    x0 = (T(Y), T(t), T(u), T(wind))
    sx = (sy, T(100.0), T(np.maximum(np.abs(u), 1.0)), T(np.maximum(np.abs(wind), 1.0)))
    zs = [torch.zeros_like(x, requires_grad=True) for x in x0] + [
        torch.zeros(len(idx), dtype=torch.float64, requires_grad=True)
    ]
    d = T(EPISODE.pack(
        mu,
        sensor_station_m=9.0,
        station_slope=np.linspace(0.1, 0.4, mu),
        station_phi=np.linspace(-1.0, 1.0, mu),
        root_moment_per_q=np.linspace(1e6, 4e6, mu),
    ))  # fmt: skip

    def point(zy, zt, zu, zw, zp):
        y, tt, uu, ww = (x + s * z for x, s, z in zip(x0, sx, (zy, zt, zu, zw)))
        return y, tt, uu, ww, base.index_put((torch.tensor(idx),), base[idx] + sp * zp)

    def f_rhs(y, tt, uu, ww, p):
        return td.rhs(tt, y, p, mode, uu, ww)

    def f_rk4(y, tt, uu, ww, p):
        return td.rk4_step(tt, y, p, mode, uu, 1.1 * uu, 0.9 * uu, ww, 0.01)

    def f_meas(y, tt, uu, ww, p):
        m = td.measure(tt, y, p, d, mode, uu, ww)
        return tuple(m[k] for k in td.OUTPUTS)

    for f in (f_rhs, f_rk4, f_meas):
        with torch.no_grad():  # outputs relative to their size at the base point
            out_scale = [torch.clamp_min(o.abs(), 1e-6) for o in f(*point(*zs))]

        def g(*z, f=f, out_scale=out_scale):
            return tuple(o / s for o, s in zip(f(*point(*z)), out_scale))

        assert torch.autograd.gradcheck(g, tuple(zs), eps=1e-6, atol=1e-5, rtol=1e-4)


def P_numba_scales(mu: int) -> np.ndarray:
    """A numba-layout parameter vector of ``mu`` modes (for linearize.state_scales)."""
    p = np.zeros(ix.param_size(mu))
    p[ix.MU] = mu
    return p


def test_no_nan_gradient_at_rest_on_the_pad() -> None:
    """At lift-off the airspeed is zero: alpha is 0 and its gradient finite (no atan2(0, 0))."""
    v = VEHICLES["low_flex_2"]
    p = torch.as_tensor(ix.pack(v, model_options("physical")))
    y = torch.as_tensor(ix.initial_state(2))[None].clone().requires_grad_(True)
    dy, tau = td.rhs(0.0, y, p, ACCEL, 0.0, 0.0)
    (g,) = torch.autograd.grad(dy.sum() + tau.sum(), y)
    assert torch.isfinite(g).all() and dy[0, ix.U1] > 0.0  # thrust over weight lifts it


@pytest.fixture(scope="module")
def nominal():
    from flexrocket_env import linear

    return linear.nominal_trajectory()


@pytest.mark.parametrize("t", [10.0, 34.0, 60.0])
@pytest.mark.parametrize("mode", [ACCEL, TORQUE], ids=["accel", "torque"])
def test_jacobians_equal_linearize(nominal, t: float, mode: int) -> None:
    """State and input Jacobians (and the torque gradient) at a frozen time of the nominal
    flight: autograd against dynamics.linearize.jacobians (central differences with steps
    h_j = eps s_j, s_j = max(|z_j|, scale_j), z = (y, u, wind)).

    Tolerance: an entry is compared in the operating scales, |J_ij - FD_ij| s_j, against
    the row's largest sensitivity max_k |J_ik| s_k.  The central difference errs by
    truncation (~ eps^2) plus rounding (~ eps_mach |terms of f_i| / eps), so this scaled
    error traces a V over eps with its floor near eps = 1e-5; the test asks 1e-8 there and
    1e-7 at linearize's default 1e-6 (measured: 4e-10 and 5e-9), and that the error grows
    again at 1e-7 (rounding): the disagreement is the finite difference's, not the model's.
    """
    from flexrocket_env.dynamics.linearize import operating_steps

    y = nominal.state_at(t)
    p = nominal.p
    u = nominal.theta2_ddot_at(t) if mode == ACCEL else 3.0e3
    pr = torch.as_tensor(np.array(p, dtype=float))

    def f(z):
        dy, tau = td.rhs(t, z[None, :-2], pr, mode, z[-2:-1], z[-1:])
        return torch.cat([dy[0], tau])

    z = torch.as_tensor(np.concatenate([y, [u, 0.0]]))
    J = torch.autograd.functional.jacobian(f, z).numpy()
    s = operating_steps(p, z.numpy(), 1.0)  # the operating scales s_j
    row = np.max(np.abs(J) * s, axis=1, keepdims=True)

    def scaled_error(eps: float) -> float:
        A, B, dtau = jacobians(p, t, y, mode, u, 0.0, eps=eps)
        fd = np.vstack([np.hstack([A, B]), dtau[None]])
        return float(np.max(np.abs(J - fd) * s / row))

    e5, e6, e7 = scaled_error(1e-5), scaled_error(1e-6), scaled_error(1e-7)
    assert e5 < 1e-8 and e6 < 1e-7, (e5, e6)
    assert e7 > 3 * e5  # the finite difference's rounding shows below the V's floor
    # and the Jacobian is far from trivial: the modes, the pitch and the nozzle all couple
    n = y.size
    assert np.linalg.matrix_rank(J[:n, :n]) >= n - 2


def _env_observe(Y, T, P, D, C):
    """The env kernel's float64 observation and info rows at the given states
    (``envs._kernels.observe_rows``: input 0 over the step, wind from the episode profile)."""
    from flexrocket_env.envs import _kernels as K

    N = len(Y)
    rows = np.arange(N)
    seeds, steps = np.zeros(N, np.uint64), np.zeros(N, np.int64)
    obs, info = np.zeros((N, len(SENSORS))), np.zeros((N, len(INFO)))
    if hasattr(K, "Batch"):  # the batch as one record (rd-records)
        extra = (np.zeros((N, len(REWARDS))), np.zeros(N), np.zeros(N, np.int64))
        K.observe_rows(rows, *K.Batch(Y, T, P, D, seeds, steps, obs, info, *extra), C)
    else:
        K.observe_rows(rows, Y, T, P, D, seeds, steps, C, obs, info)
    wind = np.array([K.wind_speed(Y[r, ix.Y], T[r], D[r]) for r in rows])
    return obs, info, wind


def test_sensors_equal_the_env_measurement(nominal) -> None:
    """IMU, root moment, nose deflection and air data against the env kernel (noise off), on
    perturbed states of the nominal flight in a wind, in both modes."""
    from flexrocket_env.envs.task import make_task, task_constants

    rng = np.random.default_rng(5)
    mu = nominal.mu
    d = nominal.d.copy()
    for name in ("gyro_noise_radps", "attitude_noise_rad", "accel_noise_mps2"):
        d[EPISODE.index(name)] = 0.0
    d[EPISODE.index("wind_peak_mps")] = 25.0
    d[EPISODE.index("wind_peak_height_m")] = 8e3
    d[EPISODE.index("wind_width_m")] = 1.5e4
    T = rng.uniform(1.0, 69.0, 12)
    Y = np.stack([nominal.state_at(t) for t in T])
    Y[:, ix.NQ0 :] += rng.normal(0.0, 0.01, (len(T), 2 * mu))
    P, D = np.repeat(nominal.p[None], len(T), axis=0), np.repeat(d[None], len(T), axis=0)
    scales = np.array([0.5 * np.pi, 0.1, 9.80665])  # SENSORS scales of its first 3 entries
    assert SENSORS.names[:3] == td.OUTPUTS[:3]
    for mode, action_mode in ((ACCEL, "angle"), (TORQUE, "torque")):
        task = make_task(dispersion="off", action_mode=action_mode, observation_mode="sensors")
        C = task_constants(task, nominal.p)
        obs, info, wind = _env_observe(Y, T, P, D, C)
        assert np.sum(np.abs(wind) > 5.0) >= 8  # the wind is on
        m = td.measure(*as_t(T, Y, np.array(nominal.p, dtype=float), d), mode, 0.0, *as_t(wind))
        got = np.stack([m[k].numpy() for k in td.OUTPUTS[:3]], axis=1)
        assert rel_diff(got, obs[:, :3] * scales) < RTOL
        for k in td.OUTPUTS[3:]:
            assert rel_diff(m[k].numpy(), info[:, INFO.index(k)]) < RTOL, k
        assert np.all(np.abs(info[:, INFO.index("root_moment_Nm")]) > 0.0)


# -- station loads, sensors, the env's control step (FlexRocket-v1) --------------------
def peak_rel(a: np.ndarray, b: np.ndarray) -> float:
    """Max over a batch of moment rows of |a - b| / max_k |b_k|: the error relative to the
    rocket's peak bending moment.  The moment near O is a small difference of the distributed
    loads (at O it is the gimbal torque), so entry by entry it carries the round-off of those
    loads (torch's and libm's exp/atan2 differ in the last bit), not of itself."""
    return float(np.max(np.abs(a - b) / np.abs(b).max(axis=1, keepdims=True)))


def stations(vehicle, n: int = 41) -> np.ndarray:
    mu = vehicle.body.n_modes
    L = vehicle.body.length_m
    return section_loads.station_table(planar_basis(vehicle.body) if mu else None, L,
                                       np.linspace(0.0, L, n))  # fmt: skip


@pytest.mark.parametrize("mode", [ACCEL, TORQUE], ids=["accel", "torque"])
@pytest.mark.parametrize("vname", list(VEHICLES))
def test_station_loads_equal_numba_on_every_option_set(vname: str, mode: int) -> None:
    """The force-summation moments at FlexRocket-v1's 41 stations, the torch batch against
    numba's station_moments row by row (random states of every option set, v1 ones too), to
    1e-12 of the peak moment; max |M|, its station and max |M| / M_allow (max_load) to 1e-12
    and the same station; at O the moment is the gimbal torque (an identity of the equations
    of motion, independent of both implementations) off the stops."""
    rng = np.random.default_rng(41 + mode)
    v = VEHICLES[vname]
    P = option_rows(v, ALL_OPTIONS)
    Y, t, u, wind = random_batch(P, mode, rng)
    tab = stations(v)
    allow = load_vehicle("paper_high_flex").structure.allowable(tab[:, 0] / tab[-1, 0])
    D, tau = numba_rhs(t, Y, P, mode, u, wind)
    M = np.empty((len(Y), tab.shape[0]))
    best = np.zeros((len(Y), 3))
    for r in range(len(Y)):
        section_loads.station_moments(t[r], Y[r], D[r], P[r], wind[r], tab, np.nan, M[r])
        section_loads.max_load(M[r], allow, tab, best[r])
    Mt, tau_t = td.station_loads(*as_t(t, Y, P), mode, *as_t(u, wind), tab)
    Mt = Mt.numpy()
    assert peak_rel(Mt, M) < RTOL
    assert np.median(np.abs(M).max(axis=1)) > 1e4  # real loads (some sets switch most off)
    bt = td.max_load(torch.as_tensor(Mt), allow, tab).numpy()
    assert np.array_equal(bt[:, 1], best[:, 1])  # the same station
    assert rel_diff_entry(bt[:, [0, 2]], best[:, [0, 2]]) < RTOL
    free = (mode == ACCEL) | (np.abs(Y[:, ix.TH2]) < LIM)  # the stop reacts the rest
    scale = np.abs(M).max(axis=1)
    assert np.all(np.abs(Mt[free, 0] - tau_t.numpy()[free]) < 1e-9 * scale[free])
    assert np.all(Mt[:, -1] == 0.0)  # nothing forward of the nose


def _v1_core(action_mode: str, n: int):
    """A FlexRocket-v1 vector core (dispersed draws, seeded noise) at perturbed states of
    the nominal flight: its rows, kernel arguments and task constants."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401

    venv = gym.make_vec(
        "flexrocket/FlexRocket-v1", num_envs=n, vectorization_mode="vector_entry_point",
        dispersion="dispersed", action_mode=action_mode,
    )  # fmt: skip
    venv.reset(seed=3)
    return venv.unwrapped.core if hasattr(venv.unwrapped, "core") else venv.core


@pytest.mark.parametrize("action_mode", ["torque", "angle"])
def test_env_control_step_equals_the_v1_env(nominal, action_mode: str) -> None:
    """Three control steps of FlexRocket-v1 (its numba step kernel, float64 observations)
    from 16 perturbed mid-flight states in the dispersed winds, replayed in torch:
    rk4_steps_loads (the substeps, the rate saturation of the torque mode, the station-load
    maxima) and observation/measure with the env's own noise draws (sensor_noise): states,
    mean torque, load maxima, every sensors observation entry (both accelerometer axes: the
    v1 deformed one here, the undeformed one in the sensor test) and the info entries equal
    to 1e-12."""
    from flexrocket_env.envs import _kernels as K

    core = _v1_core(action_mode, 16)
    rng = np.random.default_rng(12)
    N, mu = core.num_envs, core.mu
    ts = rng.uniform(5.0, 65.0, N)
    core.Y[:] = np.stack([nominal.state_at(t) for t in ts])
    core.Y[:, ix.NQ0 :] += rng.normal(0.0, 0.01, (N, 2 * mu))
    core.T[:] = ts
    args = list(core._args)
    obs = np.zeros((N, core.n_obs))  # float64 observations (the env's are float32)
    args[list(K.Batch._fields).index("obs")] = obs
    C = core.C
    h, nsub = C[K.T.substep_s], int(C[K.T.substeps])
    tab, allow = args[len(K.Batch._fields)], args[len(K.Batch._fields) + 1]
    mode = ACCEL if action_mode == "angle" else TORQUE
    for _ in range(3):
        Y0, T0, P, D = core.Y.copy(), core.T.copy(), core.P.copy(), core.D.copy()
        a = rng.uniform(-0.5, 0.5, (N, 1))
        K.step_serial(a, *args)
        assert not np.any(core.code == ENDS.at.diverged)  # no row rolled back
        wind = np.array([K.wind_speed(Y0[r, ix.Y], T0[r], D[r]) for r in range(N)])
        if mode == TORQUE:
            u = a[:, 0] * C[K.T.torque_limit_Nm]
        else:
            lim = C[K.T.theta2_limit_rad]
            u = np.array([K._servo_accel(Y0[r, ix.TH2], Y0[r, ix.TH2D], a[r, 0] * lim, C)
                          for r in range(N)])  # fmt: skip
        rl = C[K.T.rate_limit_radps] if mode == TORQUE else None
        y1, tau, loads = td.rk4_steps_loads(
            *as_t(T0, Y0, P), mode, *as_t(u, wind), h, nsub, tab, allow, rate_limit=rl
        )
        assert rel_diff(y1.numpy(), core.Y) < RTOL
        info = core.info
        col = {n: INFO_V1.index(n) for n in INFO_V1.names}
        assert rel_diff(tau.numpy(), info[:, col["gimbal_torque_Nm"]]) < RTOL
        got = loads.numpy()
        assert np.array_equal(got[:, 1], info[:, col["bending_moment_station_m"]])
        for j, name in ((0, "bending_moment_max_Nm"), (2, "bending_load_frac")):
            assert rel_diff_entry(got[:, j], info[:, col[name]]) < RTOL, name
        noise = td.sensor_noise(core.seeds, core.steps)
        T1 = torch.as_tensor(core.T.copy())
        o = td.observation(T1, y1, *as_t(P, D, C), mode, *as_t(u, wind), noise=noise).numpy()
        assert rel_diff(o, obs) < RTOL
        assert np.abs(o[:, SENSORS.index("lateral_accelerometer")]).max() > 0.05
        m = td.measure(T1, y1, *as_t(P, D), mode, *as_t(u, wind), deformed_axis=True)
        for k in td.OUTPUTS[3:]:
            assert rel_diff(m[k].numpy(), info[:, col[k]]) < RTOL, k
    assert np.abs(info[:, col["bending_moment_max_Nm"]]).min() > 1e3  # real loads
    assert np.abs(noise).max() > 0.5  # the noise is on (drawn), and is the env's


def test_gradcheck_v1_loads_and_sensors() -> None:
    """Autograd equals finite differences for the v1 paths on a small case (two rockets, two
    modes, six stations, every v1 switch on): the rhs, the station moments, the load
    maxima and the deformed-axis observation with noise, with respect to the state, the input,
    the wind and the continuous parameters the v1 terms read (slope_cp, kg_drag, xcp_m, ...)."""
    rng = np.random.default_rng(13)
    v = VEHICLES["low_flex_2"]
    opts = model_options("physical", alpha_point="center_of_pressure", axial_load_drag=True,
                         jet_damping=True)  # fmt: skip
    P = option_rows(v, [opts] * 2)
    Y, t, u, wind = random_batch(P, TORQUE, rng)
    Y[:, ix.TH2] = [0.02, -0.03]  # away from the stops
    Y[:, ix.U1] = [300.0, 700.0]  # moving
    Y[:, ix.NQ0 :] *= 0.2  # moderate bending: accelerations of the size of a flight's
    u = np.array([3e3, -2e3])
    t = np.array([20.0, 45.0])
    tab = stations(v, 6)
    allow = np.linspace(2e5, 5e4, 6)
    mu = 2
    idx = np.concatenate([np.arange(PARAMS.size(mu))[PARAMS.slice(n, mu)]
                          for n in ("xcp_m", "cy_alpha", "cx0", "phi_cp", "slope_cp", "kg_drag",
                                    "stiffness_Npm")]).tolist()  # fmt: skip
    from flexrocket_env.envs.task import make_task, task_constants

    C = task_constants(make_task(dispersion="off"), P[0])
    C[K_TASK.accel_deformed_axis] = 1.0
    d = torch.as_tensor(EPISODE.pack(
        mu, sensor_station_m=9.0, station_slope=[0.1, 0.4], station_phi=[-1.0, 1.0],
        root_moment_per_q=[1e6, 4e6], gyro_noise_radps=1e-3, attitude_noise_rad=1e-3,
        accel_noise_mps2=0.05,
    ))  # fmt: skip
    noise = torch.as_tensor(rng.normal(size=(2, 3)))
    T_ = lambda a: torch.as_tensor(np.asarray(a, dtype=float))  # noqa: E731
    base = T_(P[0])
    sp = T_(np.maximum(np.abs(P[0][idx]), 1e-3))
    sy = T_(np.maximum(np.abs(Y), 1e-2))
    x0 = (T_(Y), T_(u), T_(wind))
    sx = (sy, T_(np.maximum(np.abs(u), 1.0)), T_(np.maximum(np.abs(wind), 1.0)))
    zs = [torch.zeros_like(x, requires_grad=True) for x in x0] + [
        torch.zeros(len(idx), dtype=torch.float64, requires_grad=True)
    ]
    tt = T_(t)

    def point(zy, zu, zw, zp):
        y, uu, ww = (x + s * z for x, s, z in zip(x0, sx, (zy, zu, zw)))
        return y, uu, ww, base.index_put((torch.tensor(idx),), base[idx] + sp * zp)

    def f_rhs(y, uu, ww, p):
        return td.rhs(tt, y, p, TORQUE, uu, ww)

    with torch.no_grad():  # the rockets' peak moments at the base point (a constant)
        peak = td.station_loads(tt, *point(*zs)[:1], base, TORQUE, x0[1], x0[2], tab)[0]
        peak = peak.abs().amax(1, keepdim=True)

    def f_loads(y, uu, ww, p):
        M, tau = td.station_loads(tt, y, p, TORQUE, uu, ww, tab)
        best = td.max_load(M, allow, tab)
        # the moments relative to the rocket's peak: near O they are small differences of
        # the distributed loads, and the finite difference's rounding would dominate
        # relative to themselves (M(0) = tau is the torque output)
        return M[:, 1:] / peak, tau, best[:, 0], best[:, 2]

    def f_obs(y, uu, ww, p):
        return (td.observation(tt, y, p, d, C, TORQUE, uu, ww, noise=noise),)

    for f in (f_rhs, f_loads, f_obs):
        with torch.no_grad():
            out_scale = [torch.clamp_min(o.abs(), 1e-6) for o in f(*point(*zs))]

        def g(*z, f=f, out_scale=out_scale):
            return tuple(o / s for o, s in zip(f(*point(*z)), out_scale))

        assert torch.autograd.gradcheck(g, tuple(zs), eps=1e-6, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("mode", [ACCEL, TORQUE], ids=["accel", "torque"])
def test_v1_jacobians_equal_linearize(nominal, mode: int) -> None:
    """With the v1 options (air data at the deformed centre of pressure, drag in the axial
    load), autograd's state and input Jacobians at max-q of the nominal flight against the
    central differences of dynamics.linearize (as test_jacobians_equal_linearize, eps 1e-5)."""
    from flexrocket_env.dynamics.linearize import operating_steps

    t = 34.0
    v = load_vehicle("paper_high_flex")
    p = ix.pack(v, model_options("physical", alpha_point="center_of_pressure",
                                 axial_load_drag=True))  # fmt: skip
    assert p.shape == nominal.p.shape
    y = nominal.state_at(t)
    u = nominal.theta2_ddot_at(t) if mode == ACCEL else 3.0e3
    pr = torch.as_tensor(p)

    def f(z):
        dy, tau = td.rhs(t, z[None, :-2], pr, mode, z[-2:-1], z[-1:])
        return torch.cat([dy[0], tau])

    z = torch.as_tensor(np.concatenate([y, [u, 5.0]]))
    J = torch.autograd.functional.jacobian(f, z).numpy()
    s = operating_steps(p, z.numpy(), 1.0)
    row = np.max(np.abs(J) * s, axis=1, keepdims=True)
    A, B, dtau = jacobians(p, t, y, mode, u, 5.0, eps=1e-5)
    fd = np.vstack([np.hstack([A, B]), dtau[None]])
    assert float(np.max(np.abs(J - fd) * s / row)) < 1e-8
    # the v1 terms act on the Jacobian (the aeroelastic coupling of the modes)
    p0 = ix.pack(v, model_options("physical"))
    A0, _, _ = jacobians(p0, t, y, mode, u, 5.0, eps=1e-5)
    n = y.size
    assert np.max(np.abs(A0 - J[:n, :n])) > 1e-3 * np.max(np.abs(J[:n, :n]))


# -- devices, layering, benchmark ----------------------------------------------------------
@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_agrees_with_cpu() -> None:
    rng = np.random.default_rng(9)
    P = option_rows(VEHICLES["high_flex_4"], ALL_OPTIONS)
    Pr = torch.as_tensor(np.array(P, dtype=float))
    for mode in (ACCEL, TORQUE):
        Y, t, u, wind = random_batch(P, mode, rng)
        args = (*as_t(t, Y, Pr), mode, *as_t(u, wind))
        cpu = td.rk4_steps(*args[:4], args[4], args[5], 5e-3, 4)
        gpu_args = [a.cuda() if torch.is_tensor(a) else a for a in args]
        gpu = td.rk4_steps(*gpu_args[:4], gpu_args[4], gpu_args[5], 5e-3, 4)
        for c, g in zip(cpu, gpu):
            assert g.device.type == "cuda"
            assert rel_diff(g.cpu().numpy(), c.numpy()) < RTOL


def test_bad_arguments_name_the_argument() -> None:
    p = torch.as_tensor(ix.pack(VEHICLES["low_flex_2"], model_options()))
    y = torch.zeros(3, STATE.size(2))
    with pytest.raises(ValueError, match="y: .*got last axis 11"):
        td.rhs(0.0, torch.zeros(3, 11, dtype=torch.float64), p, ACCEL, 0.0)
    npar = PARAMS.size(2)
    with pytest.raises(ValueError, match=rf"p: must be \({npar},\) or \(3, {npar}\)"):
        td.rhs(0.0, y.double(), p[:-1], ACCEL, 0.0)
    with pytest.raises(ValueError, match=r"u: must be a number or a \(3,\) tensor"):
        td.rhs(0.0, y.double(), p, ACCEL, torch.zeros(2, dtype=torch.float64))
    with pytest.raises(ValueError, match="mode: must be"):
        td.rhs(0.0, y.double(), p, 7, 0.0)


@pytest.mark.parametrize("mode", [ACCEL, TORQUE], ids=["accel", "torque"])
def test_v1_fidelity_options_are_flown_not_ignored(mode: int) -> None:
    """FlexRocket-v1's fidelity terms (air data at the deformed centre of pressure, drag in
    the axial load) in the torch kernel: equal to numba with them on, and the difference they
    make is far above the agreement (so neither is silently the v0 physics)."""
    rng = np.random.default_rng(31 + mode)
    v = VEHICLES["high_flex_4"]
    base = model_options("physical")
    opts = [
        model_options(base, alpha_point=a, axial_load_drag=dr)
        for a in ("gimbal", "center_of_pressure")
        for dr in (False, True)
    ] * 16
    P = option_rows(v, opts)
    Y, t, u, wind = random_batch(P, mode, rng)
    D, tau = numba_rhs(t, Y, P, mode, u, wind)
    dy, tau_t = td.rhs(*as_t(t, Y, P), mode, *as_t(u, wind))
    assert rel_diff(dy.numpy(), D) < RTOL and rel_diff(tau_t.numpy(), tau) < RTOL
    for flag in (ix.ALPHA_CP, ix.DRAG_KG):
        off = P.copy()
        off[:, flag] = 0.0
        d_off, _ = td.rhs(*as_t(t, Y, off), mode, *as_t(u, wind))
        on = P[:, flag] != 0.0
        q_rate = STATE.slice("q_rate", 4)
        assert rel_diff(d_off.numpy()[on][:, q_rate], D[on][:, q_rate]) > 1e-6


def test_dynamics_and_envs_do_not_import_torch() -> None:
    code = (
        "import sys, json\n"
        "import flexrocket_env.dynamics.kernel, flexrocket_env.dynamics.integrators\n"
        "import flexrocket_env.envs, flexrocket_env.envs.vector, flexrocket_env.envs._kernels\n"
        "print(json.dumps('torch' in sys.modules))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1]) is False


def test_benchmark_reports_both_kernels(capsys) -> None:
    rows = bench.run(n=64, repeats=1, devices=("cpu",))
    names = {r["kernel"] for r in rows}
    assert {"numba rhs (rows)", "torch rhs", "numba rk4 (rk4_batch)", "torch rk4"} <= names
    assert {"numba rhs v1 (rows)", "torch rhs v1", "numba loads (rows)", "torch loads"} <= names
    assert all(r["rockets_per_s"] > 0 and r["n"] == 64 for r in rows)
    bench.main(["--n", "32", "--repeats", "1"])
    out = capsys.readouterr().out
    assert "torch rk4" in out and "rockets/s" in out
