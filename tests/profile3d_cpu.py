"""Where the CPU time of one ``FlexRocket3D-v0`` step goes, in CPU time (docs/performance.md).

    python tests/profile3d_cpu.py [--quick]

On the shared 2-core VM a wall-clock figure is 2-6 x the cost under load (the process waits
for a core); the CPU time of a single-threaded loop (``time.thread_time``) stays within about
10 % of the idle-core cost.  Every figure is the best of several runs of many calls
(microseconds): one kernel evaluation, one RK4 substep, the sensors, one rocket step inside
the JIT code, the numba dispatch of the kernel arguments, the Python pieces of ``env.step``,
a wrapped reset, the wrapped step over random-action episodes beside CartPole-v1's, the CPU
per rocket step of the vector kernels at N = 1024 (one and two threads), and a 70 s flight
on the ``simulate3d`` fast path.  A script, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import gymnasium as gym
import numba
import numpy as np

import flexrocket_env  # noqa: F401  (registers the envs)
from flexrocket_env.config import load_vehicle3d
from flexrocket_env.dynamics import layout3d as lx
from flexrocket_env.dynamics.kernel3d import rhs3d_ws, work3d
from flexrocket_env.dynamics.section_loads3d import LoadTables3D
from flexrocket_env.dynamics.simulate3d import simulate3d
from flexrocket_env.envs import _kernels3d as K3
from flexrocket_env.envs._kernels import Batch
from flexrocket_env.envs.flex_rocket_v0 import info_dict
from flexrocket_env.envs.vector3d import FlexRocket3DVectorEnv


@numba.njit
def _loop_rhs(n: int, y, p, md, mu: int) -> float:  # noqa: ANN001
    ws = work3d(mu)
    dy, tau, u, w = np.empty(y.size), np.empty(2), np.full(2, 100.0), np.zeros(3)
    for _ in range(n):
        rhs3d_ws(0.4, y, p, md, lx.MODE_TORQUE, u, w, dy, tau, ws)
    return dy[0]


@numba.njit
def _loop_rk4(n: int, y, p, d, C, TAB) -> float:  # noqa: ANN001
    k, ynew, md = np.empty((5, y.size)), np.empty(y.size), np.empty(TAB.shape[1])
    tq, tacc, u, wind = np.empty(2), np.zeros(2), np.full(2, 100.0), np.zeros(3)
    ws = work3d(int(p[lx.MU3]))
    for _ in range(n):
        K3._rk4(0.4, y, p, d, C, TAB, lx.MODE_TORQUE, u, wind, 0.005, ynew, k, md, tq, tacc, ws)
    return ynew[0]


# fmt: off
@numba.njit
def _loop_step(
    n, y0, measure, action, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, TAB, ROOT,
    SPHI, SSLP, TIP, LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT, C,
):  # noqa: ANN001
    # fmt: on
    b = Batch(Y, T, P, D, seeds, steps, obs, info, terms, reward, code)
    tabs = K3.Tables(TAB, ROOT, SPHI, SSLP, TIP)
    lt = LoadTables3D(LX, LM, LR, LPHI, SX, SPH, ALLOW, GX, GW, GT)
    sc = K3._scratch_for(b, tabs, lt)
    loads, u, tau = np.zeros(3), np.zeros(2), np.zeros(2)
    t0, k0 = T[0], steps[0]
    for _ in range(n):
        if measure:
            K3._measure3(0, b, tabs, C, u, tau, sc.wind, sc.ynew, sc.md, lt, loads, sc.ws)
        else:
            Y[0, :] = y0
            T[0], steps[0] = t0, k0
            K3._step_one3(0, action, b, tabs, lt, C, sc)
    return 0.0


def best_us(run: Callable[[], object], calls: int, repeats: int) -> float:
    """Least CPU time per call (us) of ``repeats`` runs of ``run`` (which makes ``calls``)."""
    run()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.thread_time()
        run()
        best = min(best, time.thread_time() - t0)
    return best / calls * 1e6


def episode_cpu_us(env_id: str, steps: int, discrete: bool) -> float:
    """CPU time per wrapped step (us) over random-action episodes, resets included."""
    env = gym.make(env_id)
    rng = np.random.default_rng(0)
    if discrete:
        acts = [int(a) for a in rng.integers(0, 2, size=steps)]
    else:
        acts = list(rng.uniform(-1, 1, size=(steps, 2)).astype(np.float32))
    env.reset(seed=0)
    t0 = time.thread_time()
    for a in acts:
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    dt = time.thread_time() - t0
    env.close()
    return dt / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer calls and repeats")
    a = ap.parse_args()
    n, r = (2000, 3) if a.quick else (20000, 9)
    print(f"load average {os.getloadavg()[0]:.1f} (2 cores); microseconds of CPU time")
    env = gym.make("flexrocket/FlexRocket3D-v0", dispersion="off")
    env.reset(seed=0)
    zero = np.zeros(2, dtype=np.float32)
    for _ in range(20):
        env.step(zero)
    uw = env.unwrapped
    core = uw.core
    y, p, d, C = core.Y[0].copy(), core.P[0], core.D[0], core.C
    TAB = core.prepared.extra[0].TAB
    md = np.empty(TAB.shape[1])
    K3.modal_at(0.4, p, d, C, TAB, md)
    fig = {}
    fig["kernel evaluation rhs3d_ws"] = best_us(lambda: _loop_rhs(n, y, p, md, core.mu), n, r)
    m = n // 4
    fig["RK4 substep _rk4 (4 evaluations)"] = best_us(lambda: _loop_rk4(m, y, p, d, C, TAB), m, r)
    act = np.zeros((1, 2))
    fig["sensors and info _measure3"] = best_us(
        lambda: _loop_step(m, y, True, act, *core._args), m, r
    )
    fig["rocket step _step_one3"] = best_us(lambda: _loop_step(m, y, False, act, *core._args), m, r)
    y0, t0, k0 = core.Y.copy(), core.T.copy(), core.steps.copy()

    def restore() -> None:
        core.Y[:], core.T[:], core.steps[:] = y0, t0, k0

    def core_steps() -> None:
        for _ in range(m // 4):
            restore()
            core.step(act)

    def env_steps() -> None:
        for _ in range(m // 4):
            restore()
            uw._reset_needed = None
            env.step(zero)

    base = best_us(lambda: [restore() for _ in range(m // 4)], m // 4, r)
    fig["core.step N = 1 (dispatch included)"] = best_us(core_steps, m // 4, r) - base
    fig["wrapped env.step, fixed state"] = best_us(env_steps, m // 4, r) - base
    names = core.info_record.names
    fig["  of which the info dict"] = best_us(
        lambda: [info_dict(core.info[0], core.terms[0], 0, names) for _ in range(m)], m, r
    )
    fig["wrapped env.reset"] = best_us(lambda: [env.reset() for _ in range(m // 40)], m // 40, r)
    env.close()
    for k, v in fig.items():
        print(f"  {k:40s} {v:8.2f}")
    cp = episode_cpu_us("CartPole-v1", n, True)
    f3 = episode_cpu_us("flexrocket/FlexRocket3D-v0", n // 5, False)
    print(f"  wrapped step over random-action episodes: CartPole-v1 {cp:.2f}, FlexRocket3D-v0 "
          f"{f3:.2f}, ratio {cp / f3:.3f} (target >= 0.25)")  # fmt: skip
    nv = 1024
    venv = FlexRocket3DVectorEnv(nv, dispersion="off")
    venv.reset(seed=0)
    c = venv.core
    av = np.zeros((nv, 2))
    for threads in (1, 2):
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        K3.step3d_parallel(av, *c._args)
        cpu0 = time.process_time()
        for _ in range(3 if a.quick else 8):
            K3.step3d_parallel(av, *c._args)
        us = (time.process_time() - cpu0) / ((3 if a.quick else 8) * nv) * 1e6
        print(f"  N = {nv}, {threads} thread(s): {us:.2f} us CPU per rocket step")
    v3 = load_vehicle3d("paper_high_flex_3d")
    simulate3d(v3, "paper", "paper", t_end=0.1, fast=True)
    t_end = 10.0 if a.quick else 70.0
    cpu0, w0 = time.process_time(), time.perf_counter()
    simulate3d(v3, "paper", "paper", t_end=t_end, fast=True)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - w0
    print(f"  simulate3d fast path, {t_end:.0f} s flight: {cpu:.2f} s CPU ({t_end / cpu:.0f} x "
          f"real time), {wall:.2f} s wall ({t_end / wall:.0f} x)")  # fmt: skip


if __name__ == "__main__":
    main()
