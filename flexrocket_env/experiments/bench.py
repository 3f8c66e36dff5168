"""The measurements of ``flexrocket bench``: env-steps per second of FlexRocket-v0 and
FlexRocket3D-v0 next to CartPole, the order-n kernel per evaluation, and the wall time of a
70 s flight of each paper vehicle (planar and 3-D).

All numbers of one run are measured in the same process, so the ratios are meaningful on
any machine.  Actions are uniform random, drawn beforehand; finished episodes are reset (the
vector envs autoreset).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

from flexrocket_env.config import load_vehicle, load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics._jit import njit
from flexrocket_env.dynamics.kernel import rhs
from flexrocket_env.dynamics.kernel3d import rhs3d
from flexrocket_env.dynamics.modal3d import modal_source
from flexrocket_env.dynamics.params import model_options
from flexrocket_env.dynamics.simulate import simulate
from flexrocket_env.dynamics.simulate3d import simulate3d

__all__ = [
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


def dynamics_timings(quick: bool) -> list[tuple[str, str, float, float]]:
    """(vehicle, integrator, wall time in s, x real time) of a 70 s (``quick``: 2 s) ``paper``
    flight of each paper vehicle, planar with both integrators and the 3-D one, after a JIT
    warm-up."""
    t_end = 2.0 if quick else 70.0
    out = []
    for name in ("paper_rigid", "paper_low_flex", "paper_high_flex"):
        veh = load_vehicle(name)
        simulate(veh, "paper", "paper", t_end=0.1)  # JIT warm-up
        for integ in ("rk4", "reference"):
            t0 = time.perf_counter()
            simulate(veh, "paper", "paper", t_end=t_end, integrator=integ)
            wall = time.perf_counter() - t0
            out.append((name, integ, wall, t_end / wall))
    v3 = load_vehicle3d("paper_high_flex_3d")
    simulate3d(v3, "paper", "paper", t_end=0.1)  # JIT warm-up
    t0 = time.perf_counter()
    simulate3d(v3, "paper", "paper", t_end=t_end)
    wall = time.perf_counter() - t0
    out.append(("paper_high_flex_3d", "rk4", wall, t_end / wall))
    return out


def kernel_us(calls: int) -> list[tuple[str, float]]:
    """Microseconds per evaluation of the planar and the 3-D order-n kernel (``paper_high_flex``
    and ``paper_high_flex_3d``, physical options, torque mode, a flying state), from a JIT loop
    of ``calls`` evaluations (no Python call overhead)."""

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
        for _ in range(n):
            rhs3d(10.0, y, p, md, lx.MODE_TORQUE, u, w, dy, tau)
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
        t0 = time.perf_counter()
        f(calls, *args)
        out.append((name, (time.perf_counter() - t0) / calls * 1e6))
    return out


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
