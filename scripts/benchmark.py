"""``flexrocket bench``: env-steps per second of FlexRocket-v0 and FlexRocket3D-v0 next to
CartPole, and the wall time of a 70 s flight of each paper vehicle (planar and 3-D).

All numbers of one run are measured in the same process, so the ratios are meaningful on
any machine.  Actions are uniform random, drawn beforehand; finished episodes are reset (the
vector envs autoreset).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import numpy as np

FULL_N = (1, 64, 1024, 16384)
QUICK_N = (1, 64)


def _single_rate(env_id: str, steps: int, **kwargs: object) -> float:
    import gymnasium as gym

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


def _cartpole_rate(steps: int) -> float:
    import gymnasium as gym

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


def _vector_rate(make: object, n: int, steps: int, discrete: bool, n_act: int = 1) -> float:
    env = make(n)  # type: ignore[operator]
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


def _dynamics(quick: bool) -> list[tuple[str, str, float, float]]:
    from flexrocket_env.config import load_vehicle
    from flexrocket_env.dynamics.simulate import simulate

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
    from flexrocket_env.config import load_vehicle3d
    from flexrocket_env.dynamics.simulate3d import simulate3d

    v3 = load_vehicle3d("paper_high_flex_3d")
    simulate3d(v3, "paper", "paper", t_end=0.1)  # JIT warm-up
    t0 = time.perf_counter()
    simulate3d(v3, "paper", "paper", t_end=t_end)
    wall = time.perf_counter() - t0
    out.append(("paper_high_flex_3d", "rk4", wall, t_end / wall))
    return out


def _kernel_us(calls: int) -> list[tuple[str, float]]:
    """Microseconds per evaluation of the planar and the 3-D order-n kernel (``paper_high_flex``
    and ``paper_high_flex_3d``, physical options, torque mode, a flying state), from a JIT loop
    of ``calls`` evaluations (no Python call overhead)."""
    from flexrocket_env.config import load_vehicle, load_vehicle3d
    from flexrocket_env.dynamics import layout as ix
    from flexrocket_env.dynamics import layout3d as lx
    from flexrocket_env.dynamics._jit import njit
    from flexrocket_env.dynamics.kernel import rhs
    from flexrocket_env.dynamics.kernel3d import rhs3d
    from flexrocket_env.dynamics.modal3d import modal_source
    from flexrocket_env.dynamics.params import model_options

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


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print a table; returns 0."""
    ap = argparse.ArgumentParser(prog="flexrocket bench", description=__doc__)
    ap.add_argument(
        "--quick", action="store_true", help="few steps, N in (1, 64), 2 s flights (for tests)"
    )
    ap.add_argument("--steps", type=int, default=None, help="single-env steps (default 20000)")
    ap.add_argument("--no-dynamics", action="store_true", help="skip the flight timings")
    a = ap.parse_args(argv)

    import gymnasium as gym
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    import flexrocket_env  # noqa: F401  (registers the env)

    steps = a.steps or (500 if a.quick else 20000)
    sizes = QUICK_N if a.quick else FULL_N
    fr = _single_rate("flexrocket/FlexRocket-v0", steps)
    cp = _cartpole_rate(steps)
    print("single env (gymnasium.make, wrapped), env-steps/s")
    print(f"  FlexRocket-v0 {fr:12,.0f}")
    print(f"  CartPole-v1   {cp:12,.0f}")
    print(f"  ratio FlexRocket / CartPole = {fr / cp:.3f} (target >= 0.25)")
    print("vector env, env-steps/s")
    print(f"  {'N':>6} {'FlexRocket':>14} {'CartPoleVectorEnv':>18} {'ratio':>8}")

    def mk_fr(n: int) -> object:
        return gym.make_vec(
            "flexrocket/FlexRocket-v0", num_envs=n, vectorization_mode="vector_entry_point"
        )

    for n in sizes:
        vsteps = max(5, min(2000, (20000 if a.quick else 2_000_000) // n))
        r = _vector_rate(mk_fr, n, vsteps, discrete=False)
        c = _vector_rate(lambda k: CartPoleVectorEnv(num_envs=k), n, vsteps, discrete=True)
        flag = "  (target >= 200,000)" if n == 1024 else ""
        print(f"  {n:>6} {r:14,.0f} {c:18,.0f} {r / c:8.3f}{flag}")
    f3 = _single_rate("flexrocket/FlexRocket3D-v0", max(50, steps // 10))
    print("3-D env FlexRocket3D-v0 (mu = 4, 4 RK4 steps per control step), env-steps/s")
    print(f"  single env    {f3:12,.0f}   ratio to CartPole-v1 = {f3 / cp:.4f}")

    def mk_f3(n: int) -> object:
        return gym.make_vec(
            "flexrocket/FlexRocket3D-v0", num_envs=n, vectorization_mode="vector_entry_point"
        )

    for n in sizes[:3]:
        vsteps = max(5, min(200, (2000 if a.quick else 200_000) // n))
        r = _vector_rate(mk_f3, n, vsteps, discrete=False, n_act=2)
        print(f"  vector N={n:<6} {r:12,.0f}")
    if not a.no_dynamics:
        print("order-n kernel, one state-derivative evaluation (JIT loop, mu = 2 / 4 modes)")
        for name, us in _kernel_us(2000 if a.quick else 200_000):
            print(f"  {name:8s} {us:8.2f} us")
        print(f"dynamics: paper model, paper gimbal, {'2 s (quick)' if a.quick else '70 s'} flight")
        for name, integ, wall, x in _dynamics(a.quick):
            print(f"  {name:18s} {integ:9s} wall {wall:8.3f} s  {x:9.1f} x real time")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
