"""Before/after speed of ``flexrocket bench`` between two commits, on one machine.

    python tests/bench_compare.py --base 38bff86 [--head HEAD] [--repeats 5]

The VM this project is developed on gives env-step rates that drift by +-40 % from one minute
to the next, so one bench run of each commit says little.  This script checks both commits
out into temporary worktrees, runs ``flexrocket bench --no-dynamics`` of each in turn
(``base, head, base, head, ...``: slow drifts hit both alike) with the interpreter that runs
the script, and prints for every figure the median over the repeats of each commit and the
ratio head / base, both raw and normalised by the CartPole rate measured in the same process
(the bench's own reference, which cancels the machine's speed of that minute).

Every commit since the CLI moved into the package prints the same table; the base of the
redesign (issue 12) is ``38bff86`` (the golden outputs recorded on the old code).

``--cpu``: the load-robust comparison of the planar env.  Each run is one fresh process per
commit and measure (``base, head, base, head, ...``) that repeats the bench's own loops
(``gymnasium.make_vec("flexrocket/FlexRocket-v0", vectorization_mode="vector_entry_point")``,
``reset(seed=0)``, the bench's eight seeded action batches, 3 warm-up steps, then the bench's
``max(5, min(2000, 2e6 // N))`` timed steps with their autoresets (``--rocket-steps``: another
budget than 2e6); the single env: the bench's ``gymnasium.make`` loop of 20000 seeded steps
after 50 warm-up steps) and reports

* ``cpu``: CPU time (``time.process_time``) per rocket-step with one thread
  (``NUMBA_NUM_THREADS=OMP_NUM_THREADS=1``): the work the step costs, whatever else runs on
  the machine;
* ``wall``: env-steps/s of wall clock with numba's default threads (the bench's figure, which
  on a loaded machine measures the scheduler as much as the code), and ``cpu2``, the CPU time
  of those runs (all threads).

Both commits' APIs are only used through Gymnasium, so any commit since ``38bff86`` works.
``--base-tree`` / ``--head-tree`` take existing checkouts (an uncommitted tree, or numba's disk
cache kept from an earlier run) instead of temporary worktrees of ``--base`` / ``--head``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: figure name -> regex on the bench's text output (first group: the rate)
FIGURES = {
    "planar single": r"^\s*FlexRocket-v0\s+([\d,]+)",
    "cartpole single": r"^\s*CartPole-v1\s+([\d,]+)",
    "planar vector N=1": r"^\s+1\s+([\d,]+)\s+([\d,]+)",
    "planar vector N=64": r"^\s+64\s+([\d,]+)\s+([\d,]+)",
    "planar vector N=1024": r"^\s+1024\s+([\d,]+)\s+([\d,]+)",
    "planar vector N=16384": r"^\s+16384\s+([\d,]+)\s+([\d,]+)",
    # the 3-D figures in the old layout (own lines) or the new one (the vector table's 5th column)
    "3-D single": r"^\s*(?:single env|FlexRocket3D-v0)\s+([\d,]+)",
    **{
        f"3-D vector N={n}": rf"^ *(?:vector N={n} +([\d,]+)|{n}(?: +[\d,.]+){{3}} +([\d,]+))"
        for n in (1, 64, 1024)
    },
}

#: figure -> the CartPole figure of the same run it is normalised by
REFERENCE = {
    "planar single": "cartpole single",
    "3-D single": "cartpole single",
    "planar vector N=1": "cartpole vector N=1",
    "planar vector N=64": "cartpole vector N=64",
    "planar vector N=1024": "cartpole vector N=1024",
    "planar vector N=16384": "cartpole vector N=16384",
    "3-D vector N=1": "cartpole vector N=1",
    "3-D vector N=64": "cartpole vector N=64",
    "3-D vector N=1024": "cartpole vector N=1024",
}


def parse(text: str) -> dict[str, float]:
    """The rates of one bench run by figure name (the CartPole vector rates included)."""
    out: dict[str, float] = {}
    for name, pattern in FIGURES.items():
        m = re.search(pattern, text, flags=re.MULTILINE)
        if m is None:
            continue
        value = m.group(1) if m.group(1) is not None else m.group(2)
        out[name] = float(value.replace(",", ""))
        if name.startswith("planar vector"):
            out["cartpole vector" + name.removeprefix("planar vector")] = float(
                m.group(2).replace(",", "")
            )
    return out


def bench_once(tree: Path) -> dict[str, float]:
    """One ``flexrocket bench --no-dynamics`` of the package in ``tree``; a bench that repeats
    its measurements itself (``--repeats``, since the 3-D speed work) is asked for one repeat,
    so both commits measure each figure once per run (a best of five against one would favour
    the newer commit)."""
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONWARNINGS="ignore")
    code = "import sys; from flexrocket_env.cli import main; sys.exit(main())"
    cli = [sys.executable, "-c", code, "bench"]
    helptext = subprocess.run(
        [*cli, "--help"], cwd=tree, env=env, capture_output=True, text=True, check=True
    ).stdout
    extra = ["--repeats", "1"] if "--repeats" in helptext else []
    res = subprocess.run(
        [*cli, "--no-dynamics", *extra],
        cwd=tree, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return parse(res.stdout)


#: the ``--cpu`` worker: the bench's planar loops in a fresh process; prints one JSON line
#: ``{figure: [cpu seconds, wall seconds, rocket-steps]}``
CPU_WORKER = r"""
import json, sys, time
import numpy as np
import gymnasium as gym
import flexrocket_env  # noqa: F401  (registers the envs)

sizes, single_steps, budget = json.loads(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
out = {}
if single_steps:
    env = gym.make("flexrocket/FlexRocket-v0")
    rng = np.random.default_rng(0)
    low, high = env.action_space.low, env.action_space.high
    acts = rng.uniform(low, high, size=(single_steps,) + env.action_space.shape).astype(
        env.action_space.dtype)
    env.reset(seed=0)
    for k in range(min(50, single_steps)):
        _, _, te, tr, _ = env.step(acts[k])
        if te or tr:
            env.reset()
    c0, w0 = time.process_time(), time.perf_counter()
    for k in range(single_steps):
        _, _, te, tr, _ = env.step(acts[k])
        if te or tr:
            env.reset()
    out["planar single"] = [time.process_time() - c0, time.perf_counter() - w0, single_steps]
    env.close()
for n in sizes:
    env = gym.make_vec("flexrocket/FlexRocket-v0", num_envs=n,
                       vectorization_mode="vector_entry_point")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    acts = [rng.uniform(-1, 1, size=(n, 1)).astype(np.float32) for _ in range(8)]
    for k in range(3):
        env.step(acts[k % 8])
    steps = max(5, min(2000, budget // n))
    c0, w0 = time.process_time(), time.perf_counter()
    for k in range(steps):
        env.step(acts[k % 8])
    out[f"planar vector N={n}"] = [time.process_time() - c0, time.perf_counter() - w0, n * steps]
    env.close()
print(json.dumps(out))
"""


def cpu_once(
    tree: Path, sizes: list[int], single_steps: int, budget: int, threads: int | None
) -> dict:
    """One :data:`CPU_WORKER` process of the package in ``tree`` (``threads``: numba's thread
    count, None for its default); its figures with the 1-minute load average at the end."""
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONWARNINGS="ignore")
    for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.pop(var, None)
        if threads is not None:
            env[var] = str(threads)
    res = subprocess.run(
        [sys.executable, "-c", CPU_WORKER, json.dumps(sizes), str(single_steps), str(budget)],
        cwd=tree, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["load"] = os.getloadavg()[0]
    return out


def cpu_compare(a: argparse.Namespace, trees: dict[str, Path]) -> int:
    """``--cpu``: alternating worker processes of both commits, CPU time with one numba thread
    and wall clock with the default threads; medians and head / base ratios."""
    sizes = a.sizes
    single = 0 if a.no_single else 20000
    runs: dict[tuple[str, str], list[dict]] = {}
    for i in range(a.repeats):
        order = ("base", "head") if i % 2 == 0 else ("head", "base")  # ABBA: cancels a trend
        for measure, threads in (("cpu", 1), ("wall", None)):
            if measure == "wall" and a.no_wall:
                continue
            for label in order:
                runs.setdefault((label, measure), []).append(
                    cpu_once(trees[label], sizes, single, a.rocket_steps, threads)
                )
                print(f"run {i + 1}/{a.repeats} {measure} {label} done "
                      f"(load {os.getloadavg()[0]:.2f})", file=sys.stderr, flush=True)  # fmt: skip
    loads = [r["load"] for rs in runs.values() for r in rs]
    names = [k for k in runs["base", "cpu"][0] if k != "load"]
    print(f"planar env, base {a.base_tree or a.base}, head {a.head_tree or a.head}; "
          f"median of {a.repeats} alternating runs of each (one process per run)")  # fmt: skip
    print(f"1-minute load average {min(loads):.2f}-{max(loads):.2f} "
          f"(median {statistics.median(loads):.2f})")  # fmt: skip
    print("cpu: CPU time per rocket-step (ns), NUMBA_NUM_THREADS=1 (time.process_time)")
    print("wall: env-steps/s of wall clock, numba's default threads (time.perf_counter)")
    print("cpu2: CPU time per rocket-step (ns) of the wall runs (all threads)")
    print(f"{'figure':<24}{'cpu base':>10}{'cpu head':>10}{'head/base':>10}"
          f"{'wall base':>12}{'wall head':>12}{'head/base':>10}{'cpu2 h/b':>10}")  # fmt: skip
    for k in names:
        cb, ch = (statistics.median(r[k][0] / r[k][2] * 1e9 for r in runs[lab, "cpu"])
                  for lab in ("base", "head"))  # fmt: skip
        line = f"{k:<24}{cb:10.1f}{ch:10.1f}{ch / cb:10.3f}"
        if not a.no_wall:
            wb, wh = (statistics.median(r[k][2] / r[k][1] for r in runs[lab, "wall"])
                      for lab in ("base", "head"))  # fmt: skip
            c2b, c2h = (statistics.median(r[k][0] / r[k][2] for r in runs[lab, "wall"])
                        for lab in ("base", "head"))  # fmt: skip
            line += f"{wb:12,.0f}{wh:12,.0f}{wh / wb:10.3f}{c2h / c2b:10.3f}"
        print(line)
    print("(cpu head/base < 1: head is cheaper; wall head/base > 1: head is faster)")
    if a.json:
        a.json.write_text(json.dumps({f"{lab} {m}": rs for (lab, m), rs in runs.items()}))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", help="the commit before (or --base-tree)")
    ap.add_argument("--head", default="HEAD", help="the commit after (default HEAD)")
    ap.add_argument("--repeats", type=int, default=5, help="bench runs of each (default 5)")
    ap.add_argument(
        "--cpu",
        action="store_true",
        help="planar env: CPU time per rocket-step (one numba thread) and wall",
    )
    ap.add_argument("--base-tree", type=Path, help="--cpu: a checkout of the base instead")
    ap.add_argument("--head-tree", type=Path, help="--cpu: a checkout of the head instead")
    ap.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=[1, 64, 1024, 16384],
        help="--cpu: vector env sizes (default 1 64 1024 16384)",
    )
    ap.add_argument("--no-single", action="store_true", help="--cpu: skip the single env")
    ap.add_argument(
        "--rocket-steps",
        type=int,
        default=2_000_000,
        help="--cpu: timed rocket-steps per vector figure (the bench's 2e6; "
        "steps = max(5, min(2000, this // N)))",
    )
    ap.add_argument("--no-wall", action="store_true", help="--cpu: skip the wall-clock runs")
    ap.add_argument("--json", type=Path, help="--cpu: also write every run's figures here")
    a = ap.parse_args(argv)
    if not 1 <= a.repeats <= 50:
        ap.error(f"--repeats: must be an integer in [1, 50], got {a.repeats}")
    if a.base is None and not (a.cpu and a.base_tree):
        ap.error("--base: required (or --cpu with --base-tree)")
    if (a.base_tree or a.head_tree) and not a.cpu:
        ap.error("--base-tree/--head-tree: only with --cpu")
    if a.cpu and not 1 <= a.rocket_steps <= 10**8:
        ap.error(f"--rocket-steps: must be an integer in [1, 1e8], got {a.rocket_steps}")
    if a.cpu and min(a.sizes) < 1:
        ap.error(f"--sizes: every N must be >= 1, got {min(a.sizes)}")
    for name in ("base_tree", "head_tree"):
        tree = getattr(a, name)
        if tree is not None and not (tree / "flexrocket_env" / "__init__.py").is_file():
            ap.error(f"--{name.replace('_', '-')}: no flexrocket_env/__init__.py under {tree}")
    if a.cpu:
        with tempfile.TemporaryDirectory(prefix="bench-compare-") as tmp:
            trees = {"base": a.base_tree, "head": a.head_tree}
            made = []
            for label, rev in (("base", a.base), ("head", a.head)):
                if trees[label] is None:
                    trees[label] = Path(tmp) / label
                    subprocess.run(
                        ["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach",
                         str(trees[label]), rev],
                        check=True,
                    )  # fmt: skip
                    made.append(trees[label])
                trees[label] = trees[label].resolve()
            try:
                return cpu_compare(a, trees)
            finally:
                for tree in made:
                    subprocess.run(
                        ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                        check=False,
                    )  # fmt: skip
    runs: dict[str, list[dict[str, float]]] = {"base": [], "head": []}
    with tempfile.TemporaryDirectory(prefix="bench-compare-") as tmp:
        trees = {}
        for label, rev in (("base", a.base), ("head", a.head)):
            trees[label] = Path(tmp) / label
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach",
                 str(trees[label]), rev],
                check=True,
            )  # fmt: skip
        try:
            for i in range(a.repeats):
                for label in ("base", "head"):
                    runs[label].append(bench_once(trees[label]))
                    print(f"run {i + 1}/{a.repeats} {label} done", file=sys.stderr, flush=True)
        finally:
            for tree in trees.values():
                subprocess.run(
                    ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                    check=False,
                )  # fmt: skip
    med = {
        label: {k: statistics.median(r[k] for r in rs if k in r) for k in rs[0]}
        for label, rs in runs.items()
    }
    norm = {
        label: {k: statistics.median(r[k] / r[REFERENCE[k]] for r in rs) for k in REFERENCE}
        for label, rs in runs.items()
    }
    print(f"flexrocket bench --no-dynamics, median of {a.repeats} alternating runs each")
    print(f"base {a.base}, head {a.head}; load {os.getloadavg()[0]:.2f} at the end")
    print(f"{'figure':<24}{'base /s':>12}{'head /s':>12}{'head/base':>11}{'normalised':>12}")
    for k in FIGURES:
        if k not in med["base"] or k not in med["head"]:
            continue
        ratio = med["head"][k] / med["base"][k]
        nr = f"{norm['head'][k] / norm['base'][k]:12.3f}" if k in REFERENCE else " " * 12
        print(f"{k:<24}{med['base'][k]:12,.0f}{med['head'][k]:12,.0f}{ratio:11.3f}{nr}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
