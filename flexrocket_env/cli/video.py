"""``flexrocket video``: an mp4 of one whole episode of a controller.

One seeded episode of ``--env`` flown by ``--controller`` (a registered name of
:mod:`agents.controllers.registry`, or the path of an SB3 model) through the one episode loop
:func:`agents.rollout.rollout`, with ``render_mode="rgb_array"`` frames
(:mod:`flexrocket_env.envs.render`) written by imageio's ffmpeg writer (H.264,
the ``video`` extra: ``pip install "flexrocket[video]"``).

Frames are taken at the video rate: every ``round(control_hz / fps)``-th control step (at the
default 25 fps and a 50 Hz env, every second step, so the video plays in real time), plus the
reset frame and the last step.  The file is written to a temporary name beside ``--out`` and
renamed over it when complete; an existing file is replaced only with ``--force``.

Example
-------
::

    flexrocket video --env flexrocket/FlexRocket3D-v0 --controller pid --seed 0 \
        --out pid3d.mp4
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

try:  # the video extra; main() says how to install it when it is missing
    import imageio.v2 as imageio
    import imageio_ffmpeg
except ImportError:  # pragma: no cover - depends on the install
    imageio = imageio_ffmpeg = None

from agents.controllers.registry import ENV_IDS, make_controller
from agents.rollout import rollout
from flexrocket_env.atomic import default_file_mode
from flexrocket_env.dynamics.params import ConfigError

__all__ = ["FrameWriter", "build_parser", "main", "record_episode"]

#: allowed video frame rates (frames per second)
FPS_RANGE = (1, 120)


class FrameWriter:
    """A rollout observer that renders rocket 0 of a single env every ``every``-th step (and
    at the start and the end) and hands each frame to ``sink``."""

    def __init__(self, env: Any, sink: Any, every: int) -> None:
        self.env, self.sink, self.every = env, sink, int(every)
        self.frames = 0
        self._last = -1

    def _grab(self, k: int) -> None:
        frame: NDArray[np.uint8] = self.env.render()
        self.sink(frame)
        self.frames += 1
        self._last = k

    def start(self, info: Any) -> None:
        self._grab(0)

    def step(self, k: int, info: Any, active: NDArray[np.bool_]) -> None:
        if k % self.every == 0:
            self._grab(k)

    def end(self, ended: NDArray[np.bool_], info: Any) -> None:
        pass  # the last frame: record_episode grabs it if the step was not a multiple


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``flexrocket video``."""
    ap = argparse.ArgumentParser(
        prog="flexrocket video",
        description="Write an mp4 of one episode of a controller (needs the 'video' extra).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    ap.add_argument("--env", default=ENV_IDS[0], help=f"env id, one of {list(ENV_IDS)}")
    ap.add_argument(
        "--controller", required=True, help="registered controller name or SB3 model path"
    )
    ap.add_argument("--seed", type=int, default=0, help="episode seed (>= 0)")
    ap.add_argument("--out", required=True, help="output file, .mp4")
    ap.add_argument("--force", action="store_true", help="replace an existing --out")
    ap.add_argument(
        "--fps",
        type=int,
        default=25,
        help=f"video frames per second, {FPS_RANGE[0]}..{FPS_RANGE[1]} (frames are taken "
        "every round(control_hz / fps) steps)",
    )
    ap.add_argument(
        "--dispersion",
        default="nominal",
        choices=("off", "nominal", "dispersed"),
        help="episode dispersions",
    )
    ap.add_argument(
        "--action-mode", default="torque", choices=("torque", "angle"), help="env action mode"
    )
    ap.add_argument("--vehicle", default=None, help="env vehicle (default: the env's)")
    ap.add_argument(
        "--max-steps", type=int, default=None, help="end the episode after this many steps (>= 1)"
    )
    return ap


def _check(a: argparse.Namespace) -> str | None:
    """The first invalid argument as a one-line message, or None."""
    if a.env not in ENV_IDS:
        return f"--env: must be one of {list(ENV_IDS)}, got {a.env!r}"
    if a.seed < 0:
        return f"--seed: must be >= 0, got {a.seed}"
    if not FPS_RANGE[0] <= a.fps <= FPS_RANGE[1]:
        return f"--fps: must be in {FPS_RANGE[0]}..{FPS_RANGE[1]}, got {a.fps}"
    if a.max_steps is not None and a.max_steps < 1:
        return f"--max-steps: must be >= 1, got {a.max_steps}"
    out = Path(a.out)
    if out.suffix.lower() != ".mp4":
        return f"--out: must end in .mp4, got {a.out!r}"
    if out.is_dir():
        return f"--out: {a.out!r} is a directory"
    if out.exists() and not a.force:
        return f"--out: {a.out!r} exists (pass --force to replace it)"
    return None


def record_episode(
    env_id: str,
    controller: str,
    seed: int,
    out: Path,
    fps: int = 25,
    env_kwargs: dict[str, Any] | None = None,
    max_steps: int | None = None,
) -> dict[str, Any]:
    """Fly one episode and write its video to ``out`` (atomically); returns what was done
    (steps, frames, video fps, seconds, end reason)."""
    ctrl, kw, _ = make_controller(controller, dict(env_kwargs or {}), {}, env_id)
    extra = {} if max_steps is None else {"max_episode_steps": max_steps}
    env = gym.make(env_id, render_mode="rgb_array", **kw, **extra)
    if hasattr(ctrl, "check_env"):
        ctrl.check_env(env)
    hz = float(env.unwrapped.task.control_hz)
    every = max(1, round(hz / fps))
    video_fps = hz / every
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".mp4", dir=out.parent)
    os.close(fd)
    t0 = time.perf_counter()
    try:
        writer = imageio.get_writer(
            tmp,
            fps=video_fps,
            codec="libx264",
            quality=7,
            macro_block_size=16,
            format="FFMPEG",
            ffmpeg_params=["-preset", "veryfast"],  # 3x less encoding time than the default
        )
        try:
            grab = FrameWriter(env, writer.append_data, every)
            ep = rollout(env, ctrl, seed, observers=[grab])
            steps = int(ep.steps[0])
            if grab._last != steps:
                grab._grab(steps)
        finally:
            writer.close()
            env.close()
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return {
        "steps": steps,
        "frames": grab.frames,
        "fps": video_fps,
        "seconds": time.perf_counter() - t0,
        "reason": str(ep.reason[0]),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns 0, or 2 on a bad argument or a missing extra."""
    a = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    err = _check(a)
    if err is None and (imageio is None or imageio_ffmpeg is None):
        err = 'needs the video extra: pip install "flexrocket[video]" (imageio, imageio-ffmpeg)'
    if err is not None:
        print(f"flexrocket video: error: {err}", file=sys.stderr)
        return 2
    kw: dict[str, Any] = {"dispersion": a.dispersion, "action_mode": a.action_mode}
    if a.vehicle:
        kw["vehicle"] = a.vehicle
    try:
        r = record_episode(a.env, a.controller, a.seed, Path(a.out), a.fps, kw, a.max_steps)
    except (ConfigError, ValueError) as e:
        print(f"flexrocket video: error: {e}", file=sys.stderr)
        return 2
    print(
        f"wrote {a.out}: {r['frames']} frames at {r['fps']:g} fps of {r['steps']} steps "
        f"({r['reason']}) in {r['seconds']:.1f} s"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
