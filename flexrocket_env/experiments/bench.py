"""The measurements of ``flexrocket bench``: env-steps per second of FlexRocket-v0 and
FlexRocket3D-v0 next to CartPole, the order-n kernel per evaluation, and the wall time of a
70 s flight of each paper vehicle (planar and 3-D).

All numbers of one run are measured in the same process, so the ratios are meaningful on
any machine.  Actions are uniform random, drawn beforehand; finished episodes are reset (the
vector envs autoreset).  On a shared machine a single timing is noise: :func:`repeated` runs
a measurement k times and keeps the best (the least disturbed run) and the median, with the
1-minute load average (:func:`load_average`) read at the time; a ratio to CartPole is taken
from measurements interleaved repeat by repeat (:func:`paired`), so both sides see the same
load.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

from flexrocket_env.config import load_vehicle, load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics._jit import njit
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.kernel3d import rhs3d, rhs3d_ws, work3d
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.params import model_options
from flexrocket_env.dynamics.simulate import simulate
from flexrocket_env.dynamics.simulate3d import simulate3d
from flexrocket_env.envs import _kernels3d as K3
from flexrocket_env.envs.flex_rocket_v0 import info_dict

__all__ = [
    "Rate",
    "load_average",
    "repeated",
    "paired",
    "profile3d",
    "FULL_N",
    "QUICK_N",
    "cartpole_rate",
    "cartpole_vector",
    "dynamics_timings",
    "kernel_us",
    "native_vector",
    "single_rate",
    "vector_rate",
]

#: vector-env sizes of a full and a quick run
FULL_N = (1, 64, 1024, 16384)
QUICK_N = (1, 64)


def load_average() -> float:
    """The 1-minute load average (runnable processes; this machine has ``os.cpu_count()``
    cores), or NaN where the OS has none."""
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover - platforms without getloadavg
        return float("nan")


@dataclass(frozen=True)
class Rate:
    """A repeated measurement: the best and the median of ``n`` repeats, the mean load."""

    best: float
    median: float
    n: int
    load: float

    def __str__(self) -> str:
        return f"{self.best:12,.0f} (median {self.median:11,.0f}, load {self.load:4.1f})"


def repeated(measure: Callable[[], float], repeats: int, lower_is_better: bool = False) -> Rate:
    """``measure()`` ``repeats`` times: its best (largest, or smallest for a cost) and median
    value, with the mean load average over the repeats."""
    vals, loads = [], []
    for _ in range(repeats):
        vals.append(measure())
        loads.append(load_average())
    best = min(vals) if lower_is_better else max(vals)
    return Rate(best, statistics.median(vals), len(vals), statistics.fmean(loads))


def paired(
    measure_a: Callable[[], float], measure_b: Callable[[], float], repeats: int
) -> tuple[Rate, Rate, float]:
    """Two rates measured alternately, repeat by repeat: (a, b, median of the paired ratios
    a_k / b_k), each pair under the same load."""
    va, vb, loads = [], [], []
    for _ in range(repeats):
        va.append(measure_a())
        vb.append(measure_b())
        loads.append(load_average())
    ld = statistics.fmean(loads)
    ra = Rate(max(va), statistics.median(va), repeats, ld)
    rb = Rate(max(vb), statistics.median(vb), repeats, ld)
    return ra, rb, statistics.median([x / y for x, y in zip(va, vb)])


def single_rate(env_id: str, steps: int, **kwargs: object) -> float:
    """Env-steps per second of ``gymnasium.make(env_id, **kwargs)`` (wrapped, as users get it)
    over ``steps`` random actions, after a 50-step warm-up."""
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    actions = (
        rng.uniform(low, high, size=(steps,) + env.action_space.shape).astype(
            env.action_space.dtype
        )
        if hasattr(env.action_space, "low")
        else None
    )
    env.reset(seed=0)
    for k in range(min(50, steps)):  # warm-up (JIT, caches)
        _, _, te, tr, _ = env.step(actions[k])
        if te or tr:
            env.reset()
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, te, tr, _ = env.step(actions[k])
        if te or tr:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def cartpole_rate(steps: int) -> float:
    """Env-steps per second of ``CartPole-v1`` over ``steps`` random actions."""
    env = gym.make("CartPole-v1")
    acts = np.random.default_rng(0).integers(0, 2, size=steps)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, te, tr, _ = env.step(int(acts[k]))
        if te or tr:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def vector_rate(
    make: Callable[[int], Any], n: int, steps: int, discrete: bool, n_act: int = 1
) -> float:
    """Env-steps per second (``n`` x steps / wall time) of the vector env ``make(n)``, actions
    from 8 pre-drawn random batches (``n_act`` continuous entries, or discrete 0/1)."""
    env = make(n)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    if discrete:
        acts = [rng.integers(0, 2, size=n) for _ in range(8)]
    else:
        acts = [rng.uniform(-1, 1, size=(n, n_act)).astype(np.float32) for _ in range(8)]
    for k in range(3):
        env.step(acts[k % 8])
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(acts[k % 8])
    dt = time.perf_counter() - t0
    env.close()
    return n * steps / dt


def dynamics_timings(quick: bool, repeats: int = 1) -> list[tuple[str, str, float, float]]:
    """(vehicle, integrator, wall time in s, x real time) of a 70 s (``quick``: 2 s) ``paper``
    flight of each paper vehicle, planar with both integrators, and the 3-D one on the
    verification path (``rk4``) and the fast path (``rk4-fast``: modal table, JIT loop; the
    table is built inside each call, so its cost is included), after a JIT warm-up; the
    planar RK4 and the 3-D fast path the best of ``repeats`` runs."""
    t_end = 2.0 if quick else 70.0
    out = []
    for name in ("paper_rigid", "paper_low_flex", "paper_high_flex"):
        veh = load_vehicle(name)
        simulate(veh, "paper", "paper", t_end=0.1)  # JIT warm-up
        for integ in ("rk4", "reference"):
            wall = _best_wall(
                lambda v=veh, i=integ: simulate(v, "paper", "paper", t_end=t_end, integrator=i),
                repeats if integ == "rk4" else 1,
            )
            out.append((name, integ, wall, t_end / wall))
    v3 = load_vehicle3d("paper_high_flex_3d")
    simulate3d(v3, "paper", "paper", t_end=0.1)  # JIT warm-up
    simulate3d(v3, "paper", "paper", t_end=0.1, fast=True)
    wall = _best_wall(lambda: simulate3d(v3, "paper", "paper", t_end=t_end), 1)
    out.append(("paper_high_flex_3d", "rk4", wall, t_end / wall))
    wall = _best_wall(lambda: simulate3d(v3, "paper", "paper", t_end=t_end, fast=True), repeats)
    out.append(("paper_high_flex_3d", "rk4-fast", wall, t_end / wall))
    return out


def _best_wall(run: Callable[[], object], repeats: int) -> float:
    """The shortest wall time (s) of ``repeats`` calls of ``run``."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best


def kernel_us(calls: int, repeats: int = 1) -> list[tuple[str, float]]:
    """Microseconds per evaluation of the planar and the 3-D order-n kernel (``paper_high_flex``
    and ``paper_high_flex_3d``, physical options, torque mode, a flying state), from a JIT loop
    of ``calls`` evaluations (no Python call overhead), the best of ``repeats`` loops."""

    @njit
    def loop2(n: int, y: np.ndarray, p: np.ndarray) -> float:
        dy = np.empty(y.size)
        acc = 0.0
        for _ in range(n):
            acc += rhs(10.0, y, p, ix.MODE_TORQUE, 100.0, 0.0, dy)
        return acc

    @njit
    def loop3(n: int, y: np.ndarray, p: np.ndarray, md: np.ndarray) -> float:
        dy, tau, u, w = np.empty(y.size), np.empty(2), np.full(2, 100.0), np.zeros(3)
        ws = work3d(int(p[lx.MU3]))  # the env's and the fast path's call: scratch reused
        for _ in range(n):
            rhs3d_ws(10.0, y, p, md, lx.MODE_TORQUE, u, w, dy, tau, ws)
        return dy[0]

    opts = model_options("physical")
    p2 = ix.pack(load_vehicle("paper_high_flex"), opts)
    y2 = ix.initial_state(int(p2[ix.MU]))
    y2[ix.U1], y2[ix.NQ0] = 100.0, 0.01
    v3 = load_vehicle3d("paper_high_flex_3d")
    p3 = lx.pack3d(v3, opts)
    y3 = lx.initial_state(v3.n_modes_total)
    y3[lx.VEL], y3[lx.NQ0] = 100.0, 0.01
    md = modal_source(v3, opts).flat(10.0)
    out = []
    for name, f, args in (("planar", loop2, (y2, p2)), ("3-D", loop3, (y3, p3, md))):
        f(1, *args)  # compile
        wall = _best_wall(lambda: f(calls, *args), repeats)  # noqa: B023
        out.append((name, wall / calls * 1e6))
    return out


@njit
def _loop_rhs3d_alloc(n: int, y: np.ndarray, p: np.ndarray, md: np.ndarray) -> float:
    dy, tau, u, w = np.empty(y.size), np.empty(2), np.full(2, 100.0), np.zeros(3)
    for _ in range(n):
        rhs3d(10.0, y, p, md, lx.MODE_TORQUE, u, w, dy, tau)  # fresh scratch per call
    return dy[0]


@njit
def _loop_rhs3d(n: int, t: float, y: np.ndarray, p: np.ndarray, md: np.ndarray) -> float:
    dy, tau, u, w = np.empty(y.size), np.empty(2), np.full(2, 100.0), np.zeros(3)
    ws = work3d(int(p[lx.MU3]))
    for _ in range(n):
        rhs3d_ws(t, y, p, md, lx.MODE_TORQUE, u, w, dy, tau, ws)
    return dy[0]


@njit
def _loop_modal_at(n: int, t: float, p, d, C, TAB, md) -> float:  # noqa: ANN001
    for i in range(n):
        K3.modal_at(t + 1e-9 * i, p, d, C, TAB, md)
    return md[0]


def profile3d(calls: int, steps: int, repeats: int) -> dict[str, float]:
    """Where the time of one ``FlexRocket3D-v0`` control step goes (microseconds, the best of
    ``repeats`` short runs of ``calls`` evaluations or ``steps`` steps: a run of a few
    milliseconds fits in one scheduler slice, so the best is close to the cost on an idle
    core even on a loaded machine): ``rhs`` one evaluation of the 3-D kernel on reused scratch (and
    ``rhs_alloc`` with fresh scratch per call, the old way), ``modal_at`` one interpolation of
    the modal table (all 397 entries for mu = 4, with the EI factor), ``measure`` the
    observation and info row of one rocket (``observe_rows3``: one more kernel evaluation
    and interpolation, sensors, info), ``kernel`` one whole step of one rocket in the JIT
    kernel (``core.step`` with N = 1, numba dispatch included), ``env`` one wrapped
    ``env.step`` (``gymnasium.make``), ``info`` building the info dict of one step; and the
    counts per step (``n_rhs``, ``n_modal``)."""
    env = gym.make("flexrocket/FlexRocket3D-v0", dispersion="off")
    env.reset(seed=0)
    zero = np.zeros(2, dtype=np.float32)
    for _ in range(20):
        env.step(zero)
    uw = env.unwrapped
    core = uw.core
    y0, t0, k0 = core.Y.copy(), core.T.copy(), core.steps.copy()
    tabs = core.prepared.extra[0]
    p, d, C = core.P[0], core.D[0], core.C
    md = np.empty(tabs.TAB.shape[1])
    nsub = int(C[K3.T.substeps])
    out: dict[str, float] = {"n_rhs": 4 * nsub + 1, "n_modal": 3 * nsub + 1}
    y = y0[0].copy()
    K3.modal_at(float(t0[0]), p, d, C, tabs.TAB, md)
    _loop_rhs3d_alloc(1, y, p, md)
    out["rhs_alloc"] = _best_wall(lambda: _loop_rhs3d_alloc(calls, y, p, md), repeats) / calls
    tt = float(t0[0])
    _loop_rhs3d(1, tt, y, p, md)
    out["rhs"] = _best_wall(lambda: _loop_rhs3d(calls, tt, y, p, md), repeats) / calls
    _loop_modal_at(1, float(t0[0]), p, d, C, tabs.TAB, md)
    out["modal_at"] = (
        _best_wall(lambda: _loop_modal_at(calls, float(t0[0]), p, d, C, tabs.TAB, md), repeats)
        / calls
    )
    rows = np.zeros(max(1, calls // 10), dtype=np.int64)
    core.model.observe_rows(rows, *core._args)
    out["measure"] = (
        _best_wall(lambda: core.model.observe_rows(rows, *core._args), repeats) / rows.size
    )
    a = np.zeros((1, 2))

    def restore() -> None:
        core.Y[:], core.T[:], core.steps[:] = y0, t0, k0

    def kernel_steps() -> None:
        for _ in range(steps):
            restore()
            core.step(a)

    def restore_only() -> None:
        for _ in range(steps):
            restore()

    base = _best_wall(restore_only, repeats)
    out["kernel"] = (_best_wall(kernel_steps, repeats) - base) / steps

    def env_steps() -> None:
        for _ in range(steps):
            restore()
            uw._reset_needed = None
            env.step(zero)

    out["env"] = (_best_wall(env_steps, repeats) - base) / steps
    names = core.info_record.names

    def infos() -> None:
        for _ in range(steps):
            info_dict(core.info[0], core.terms[0], 0, names)

    out["info"] = _best_wall(infos, repeats) / steps
    env.close()
    return {k: (v if k.startswith("n_") else v * 1e6) for k, v in out.items()}


def modal_update_ms(updates: int) -> dict[str, float]:
    """Milliseconds per 3-D modal-data evaluation at a new flight time for ``tank_aft_heavy_3d``
    (24 elements, 2 + 2 modes): re-solved (eigen-solve and modal sums), interpolated in the
    burned mass from the table, frozen; ``updates`` times spread over 0-60 s."""
    v = load_vehicle3d("tank_aft_heavy_3d")
    opts = model_options("paper")
    ts = np.linspace(0.0, 60.0, updates)
    out = {}
    for method in ("resolve", "interpolate", "frozen"):
        src = modal_source(v, opts, method=method)
        src.flat(0.5)  # table build, caches
        t0 = time.perf_counter()
        for t in ts:
            src.flat(float(t))
        out[method] = (time.perf_counter() - t0) / ts.size * 1e3
    return out


def native_vector(env_id: str) -> Callable[[int], Any]:
    """``n -> gymnasium.make_vec(env_id, num_envs=n)`` with the env's native vector env."""

    def make(n: int) -> Any:
        return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")

    return make


def cartpole_vector(n: int) -> Any:
    """Gymnasium's ``CartPoleVectorEnv`` with ``n`` envs (the reference of the vector rates)."""
    return CartPoleVectorEnv(num_envs=n)
