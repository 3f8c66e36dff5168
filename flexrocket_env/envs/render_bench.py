"""Frame time of ``render_mode="rgb_array"`` for every registered flexrocket env that renders.

``python -m flexrocket_env.envs.render_bench [--frames N] [--steps-between K]``

Per env: the first frame (figure built, static part drawn), then the mean over ``N`` frames
of the blitted frame (the static part restored, the moving artists drawn) late in an episode
(a long history), and as the reference measured in the same run, the same frames with the
whole figure redrawn each time (what a renderer that does not blit pays).  The env is stepped
``K`` times between frames with zero actions; only ``render()`` is timed.  The target is
10 ms per frame.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator

__all__ = ["env_ids", "frame_times", "main"]

TARGET_MS = 10.0


def env_ids() -> list[str]:
    """Registered ``flexrocket/`` ids whose env declares ``rgb_array``."""
    out = []
    for env_id, spec in sorted(gym.envs.registry.items()):
        if not env_id.startswith("flexrocket/") or not isinstance(spec.entry_point, str):
            continue
        cls = load_env_creator(spec.entry_point)
        if "rgb_array" in getattr(cls, "metadata", {}).get("render_modes", ()):
            out.append(env_id)
    return out


def frame_times(
    env_id: str, frames: int = 200, steps_between: int = 10, warm_steps: int = 1500
) -> dict[str, float]:
    """ms of the first frame, of a blitted frame and of a fully redrawn frame (means), and
    the frame shape, for ``env_id`` after ``warm_steps`` zero-action steps (an episode that
    ends is reset, so the history drawn is at most one episode's)."""
    env = gym.make(env_id, render_mode="rgb_array", dispersion="off")
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    t0 = time.perf_counter()
    img = env.render()
    first = time.perf_counter() - t0

    def advance(n: int) -> None:  # zero action fails in flight: start a new episode then
        for _ in range(n):
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()

    advance(warm_steps)
    renderer = env.unwrapped._renderer

    def run(full: bool) -> tuple[float, float]:
        wall = cpu = 0.0
        for _ in range(frames):
            advance(steps_between)
            t, c = time.perf_counter(), time.process_time()
            if full:
                renderer._background()
            env.render()
            wall += time.perf_counter() - t
            cpu += time.process_time() - c
        return 1e3 * wall / frames, 1e3 * cpu / frames

    env.render()  # the limits grown to this history
    blit, blit_cpu = run(False)
    full, full_cpu = run(True)
    env.close()
    return {
        "first_ms": 1e3 * first,
        "blit_ms": blit,
        "blit_cpu_ms": blit_cpu,
        "full_ms": full,
        "full_cpu_ms": full_cpu,
        "shape": img.shape,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Print the frame-time table; returns 0."""
    ap = argparse.ArgumentParser(prog="python -m flexrocket_env.envs.render_bench")
    ap.add_argument("--frames", type=int, default=200, help="timed frames per env (>= 1)")
    ap.add_argument("--steps-between", type=int, default=1, help="env steps between frames")
    a = ap.parse_args(argv)
    if a.frames < 1 or a.steps_between < 0:
        ap.error("--frames must be >= 1 and --steps-between >= 0")
    print(
        f"rgb_array frame time, ms per frame (target <= {TARGET_MS:.0f}), {a.frames} frames "
        "per env; wall and process CPU time (CPU time is the figure on a busy machine)"
    )
    print(
        f"  {'env':30} {'frame':>11} {'first':>7} {'blit':>7} {'cpu':>6} "
        f"{'redraw':>7} {'cpu':>6} {'ratio':>6}"
    )
    for env_id in env_ids():
        r = frame_times(env_id, a.frames, a.steps_between)
        h, w, _ = r["shape"]
        ok = "ok" if r["blit_cpu_ms"] <= TARGET_MS else "over target"
        print(
            f"  {env_id:30} {f'{h}x{w}x3':>11} {r['first_ms']:7.0f} {r['blit_ms']:7.2f} "
            f"{r['blit_cpu_ms']:6.2f} {r['full_ms']:7.2f} {r['full_cpu_ms']:6.2f} "
            f"{r['full_cpu_ms'] / r['blit_cpu_ms']:6.1f}  {ok}"
        )
    print("  (redraw: the same frames with the whole figure drawn each time; ratio of CPU times)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
