"""CPU time per rocket-step of the planar env's step kernel, head against base, in one process.

    python tests/profile_planar_cpu.py --base-tree TREE [--n 1 64 1024 16384] [--rounds 15]

``TREE`` is a checkout of the base commit (``git worktree add /tmp/base 38bff86``, the
redesign's base with the hand-numbered kernel); its package is copied into a temporary
directory under another name (``flexrocket_base``) and imported beside this tree's
``flexrocket_env`` (the copy is kept, so numba's disk cache of it is reused; the base reads
its vehicles from a top-level ``configs`` package, copied beside it), so both kernels run in
the same process on the same states (``FlexRocket-v0``, ``paper_high_flex``, sensors, torque
actions, the env's default dispersion, the state after ``--steps`` control steps from a seeded
reset, restored before every timed run).
Each round times every figure of the base, then of the head (interleaved: a load change hits
both alike); the figure is the best over the rounds:

* ``measure``: :func:`_measure` of every row (ns per row): the sensors and info of one sample;
* ``serial``, ``parallel``: the step kernel over N rows, one thread / numba's threads;
* ``env``: the vector env's ``step`` (the kernel it picks for N, plus the Python of a step).

Times are CPU time (``time.thread_time`` for one thread, ``time.process_time`` for the
parallel kernel and the env, all threads summed): the development VM is shared, so wall clock
says nothing there (``tests/bench_compare.py`` is the wall-clock bench for the idle machine).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import inspect
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

KINDS = ("measure", "serial", "parallel", "env")


class Side:
    """One commit's planar kernel and vector env (``pkg``: its top-level package)."""

    def __init__(self, label: str, pkg: str, n: int, steps: int) -> None:
        self.label = label
        K = importlib.import_module(f"{pkg}.envs._kernels")
        V = importlib.import_module(f"{pkg}.envs.vector")
        self.K = K
        self.new = hasattr(K, "Batch")  # the head's kernel (records, one Batch)
        self.env = V.FlexRocketVectorEnv(num_envs=n)
        self.env.reset(seed=0)
        rng = np.random.default_rng(0)
        self.acts = [rng.uniform(-1, 1, size=(n, 1)).astype(np.float32) for _ in range(8)]
        for k in range(steps):  # into the flight (wind, modes excited)
            self.env.step(self.acts[k % 8])
        c = self.core = self.env.core
        self.snap = [a.copy() for a in (c.Y, c.T, c.steps)]
        self.act64 = [a.astype(np.float64) if self.new else a[:, 0].astype(np.float64)
                      for a in self.acts]  # fmt: skip
        if self.new:
            self.serial, self.parallel = c.model.step_serial, c.model.step_parallel
            self.args = c._args
        else:
            self.serial, self.parallel = K.step_serial, K.step_parallel
            self.args = (c.Y, c.T, c.P, c.D, c.seeds, c.steps, c.C, c.obs, c.info, c.terms,
                         c.reward, c.code)  # fmt: skip
        self.measure_rows = _measure_rows(K, self.new)
        self.arrays = (c.Y, c.T, c.P, c.D, c.seeds, c.steps, c.obs, c.info, c.terms, c.reward,
                       c.code, c.C)  # fmt: skip

    def restore(self) -> None:
        c = self.core
        for dst, src in zip((c.Y, c.T, c.steps), self.snap, strict=True):
            dst[...] = src

    def time(self, kind: str, calls: int, reps: int) -> float:
        """CPU seconds of one timed run of ``kind``."""
        self.restore()
        if kind == "measure":
            t0 = time.thread_time()
            self.measure_rows(reps, *self.arrays)
            return time.thread_time() - t0
        if kind == "env":
            t0 = time.process_time()
            for k in range(calls):
                self.env.step(self.acts[k % 8])
            return time.process_time() - t0
        f, args, acts = getattr(self, kind), self.args, self.act64
        clock = time.thread_time if kind == "serial" else time.process_time
        t0 = clock()
        for k in range(calls):
            f(acts[k % 8], *args)
        return clock() - t0


def _measure_rows(K: Any, new: bool) -> Any:  # noqa: ANN401
    """A JIT loop calling ``K._measure`` on every row ``reps`` times (the commit's signature:
    the base's, the records kernel's with a Batch, or the one with the rows as arguments)."""
    measure, Batch = K._measure, getattr(K, "Batch", None)
    first = next(iter(inspect.signature(measure.py_func).parameters))
    if first == "y":

        def rows(reps, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, C):  # noqa: ANN001, ANN202
            dy = np.empty(Y.shape[1])
            loads = np.zeros(3)
            for _ in range(reps):
                for r in range(Y.shape[0]):
                    y, p, d, t, sd, k = Y[r], P[r], D[r], T[r], seeds[r], int(steps[r])
                    measure(y, p, d, t, sd, k, obs[r], info[r], C, 0.1, 0.2, 0.3, dy, loads)

    elif new:

        def rows(reps, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, C):  # noqa: ANN001, ANN202
            b = Batch(Y, T, P, D, seeds, steps, obs, info, terms, reward, code)
            dy = np.empty(Y.shape[1])
            loads = np.zeros(3)
            for _ in range(reps):
                for r in range(Y.shape[0]):
                    measure(r, b, C, 0.1, 0.2, 0.3, dy, loads)

    else:

        def rows(reps, Y, T, P, D, seeds, steps, obs, info, terms, reward, code, C):  # noqa: ANN001, ANN202
            dy = np.empty(Y.shape[1])
            for _ in range(reps):
                for r in range(Y.shape[0]):
                    measure(r, Y, T, P, D, seeds, steps, C, 0.1, 0.2, 0.3, dy, obs[r], info[r])

    return numba.njit(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base-tree", required=True, help="a checkout of the base commit")
    ap.add_argument("--n", type=int, nargs="+", default=[1, 64, 1024, 16384])
    ap.add_argument("--rounds", type=int, default=15, help="interleaved timed runs (best of)")
    ap.add_argument("--steps", type=int, default=200, help="control steps before timing")
    ap.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    ap.add_argument("--rocket-steps", type=int, default=40000, help="per timed run")
    a = ap.parse_args(argv)
    if not 1 <= a.rounds <= 1000:
        ap.error(f"--rounds: must be an integer in [1, 1000], got {a.rounds}")
    if min(a.n) < 1:
        ap.error(f"--n: every N must be >= 1, got {min(a.n)}")
    src = Path(a.base_tree) / "flexrocket_env"
    if not (src / "envs" / "_kernels.py").is_file():
        ap.error(f"--base-tree: no flexrocket_env/envs/_kernels.py under {a.base_tree}")
    # the copy is kept (named by the base's sources) so numba's disk cache of it is reused
    h = hashlib.sha256()
    for f in sorted(src.rglob("*.py")):
        h.update(f.relative_to(src).as_posix().encode() + f.read_bytes())
    tmp = Path(tempfile.gettempdir()) / f"profile-planar-{h.hexdigest()[:12]}"
    if not (tmp / "flexrocket_base").is_dir():
        part = Path(tempfile.mkdtemp(prefix="profile-planar-part-"))
        shutil.copytree(src, part / "flexrocket_base",
                        ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
        if (src.parent / "configs" / "__init__.py").is_file():  # the base's vehicle files
            shutil.copytree(src.parent / "configs", part / "configs")
        part.rename(tmp)
    sys.path.insert(0, str(tmp))
    if True:
        import flexrocket_env  # noqa: F401, PLC0415  (this tree's; registers the envs first)

        print(f"CPU time per rocket-step (ns), best of {a.rounds} interleaved rounds; "
              f"numba threads {numba.get_num_threads()}")  # fmt: skip
        print(f"{'N':>6} {'figure':<9}{'base':>10}{'head':>10}{'head/base':>11}")
        for n in a.n:
            sides = [Side("base", "flexrocket_base", n, a.steps),
                     Side("head", "flexrocket_env", n, a.steps)]  # fmt: skip
            calls = max(2, a.rocket_steps // n)
            reps = max(1, a.rocket_steps // n)
            kinds = [k for k in a.kinds if not (k == "parallel" and n < 64)]
            for s in sides:  # compile and warm everything first
                for k in kinds:
                    s.time(k, 1, 1)
            best = {(s.label, k): np.inf for s in sides for k in kinds}
            for _ in range(a.rounds):
                for k in kinds:
                    for s in sides:
                        best[s.label, k] = min(best[s.label, k], s.time(k, calls, reps))
            for k in kinds:
                per = calls if k != "measure" else reps
                b, h = (best[lab, k] / (per * n) * 1e9 for lab in ("base", "head"))
                print(f"{n:>6} {k:<9}{b:>10.1f}{h:>10.1f}{h / b:>11.3f}", flush=True)
            for s in sides:
                s.env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
