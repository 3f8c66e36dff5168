"""``flexrocket bench``: env-steps per second of FlexRocket-v0 and FlexRocket3D-v0 next to
CartPole, and the wall time of a 70 s flight of each paper vehicle (planar and 3-D).

All numbers of one run are measured in the same process, so the ratios are meaningful on
any machine.  Actions are uniform random, drawn beforehand; finished episodes are reset (the
vector envs autoreset).
"""

from __future__ import annotations

import sys

from flexrocket_env import ENV_ID, ENV_ID_3D
from flexrocket_env.experiments.bench import (
    FULL_N,
    QUICK_N,
    cartpole_rate,
    cartpole_vector,
    dynamics_timings,
    kernel_us,
    modal_update_ms,
    native_vector,
    single_rate,
    vector_rate,
)

from .args import Parser, command, integer

__all__ = ["MAX_STEPS", "build_parser", "main"]

#: the largest ``--steps`` (the random actions are drawn beforehand: 8 bytes a step)
MAX_STEPS = 10_000_000


def build_parser() -> Parser:
    """The argument parser of ``flexrocket bench``."""
    ap = Parser(prog="flexrocket bench", description=__doc__)
    ap.add_argument(
        "--quick", action="store_true", help="few steps, N in (1, 64), 2 s flights (for tests)"
    )
    ap.add_argument(
        "--steps",
        type=integer(1, MAX_STEPS),
        default=None,
        help="single-env steps (default 20000, --quick 500)",
    )
    ap.add_argument("--no-dynamics", action="store_true", help="skip the flight timings")
    return ap


@command("bench")
def main(argv: list[str]) -> int:
    """Run the benchmark and print a table; returns 0 (2 on a bad argument)."""
    a = build_parser().parse_args(argv)
    steps = a.steps if a.steps is not None else (500 if a.quick else 20000)
    sizes = QUICK_N if a.quick else FULL_N
    fr = single_rate(ENV_ID, steps)
    cp = cartpole_rate(steps)
    print("single env (gymnasium.make, wrapped), env-steps/s")
    print(f"  FlexRocket-v0 {fr:12,.0f}")
    print(f"  CartPole-v1   {cp:12,.0f}")
    print(f"  ratio FlexRocket / CartPole = {fr / cp:.3f} (target >= 0.25)")
    print("vector env, env-steps/s")
    print(f"  {'N':>6} {'FlexRocket':>14} {'CartPoleVectorEnv':>18} {'ratio':>8}")
    for n in sizes:
        vsteps = max(5, min(2000, (20000 if a.quick else 2_000_000) // n))
        r = vector_rate(native_vector(ENV_ID), n, vsteps, discrete=False)
        c = vector_rate(cartpole_vector, n, vsteps, discrete=True)
        flag = "  (target >= 200,000)" if n == 1024 else ""
        print(f"  {n:>6} {r:14,.0f} {c:18,.0f} {r / c:8.3f}{flag}")
    f3 = single_rate(ENV_ID_3D, max(50, steps // 10))
    print("3-D env FlexRocket3D-v0 (mu = 4, 4 RK4 steps per control step), env-steps/s")
    print(f"  single env    {f3:12,.0f}   ratio to CartPole-v1 = {f3 / cp:.4f}")
    for n in sizes[:3]:
        vsteps = max(5, min(200, (2000 if a.quick else 200_000) // n))
        r = vector_rate(native_vector(ENV_ID_3D), n, vsteps, discrete=False, n_act=2)
        print(f"  vector N={n:<6} {r:12,.0f}")
    if not a.no_dynamics:
        print("order-n kernel, one state-derivative evaluation (JIT loop, mu = 2 / 4 modes)")
        for name, us in kernel_us(2000 if a.quick else 200_000):
            print(f"  {name:8s} {us:8.2f} us")
        ms = modal_update_ms(21 if a.quick else 201)
        print("3-D modal data at a new time (tank_aft_heavy_3d, 24 elements, 2 + 2 modes)")
        print("  " + ", ".join(f"{k} {v:.3f} ms" for k, v in ms.items()))
        print(f"  re-solved / interpolated = {ms['resolve'] / ms['interpolate']:.1f}")
        print(f"dynamics: paper model, paper gimbal, {'2 s (quick)' if a.quick else '70 s'} flight")
        for name, integ, wall, x in dynamics_timings(a.quick):
            print(f"  {name:18s} {integ:9s} wall {wall:8.3f} s  {x:9.1f} x real time")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
