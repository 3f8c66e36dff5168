"""The figures README.md quotes, generated from result files by one command, not typed.

    python tests/readme_figures.py                 # run what is not cached, rewrite the blocks
    python tests/readme_figures.py --check         # exit 1 if a block differs (no rewrite)
    python tests/readme_figures.py eval-3d design  # only these blocks
    python tests/readme_figures.py --refresh ...   # rerun the commands even if cached
    python tests/readme_figures.py --list          # the blocks and the commands they run

A figure block of README.md (or of a ``docs/*.md``) is the text between two marker lines::

    <!-- figures: python tests/readme_figures.py NAME -->
    ... generated Markdown (a table, a paragraph, a fenced block) ...
    <!-- /figures -->

so each block carries the command that regenerates it.  ``NAME`` is a key of :data:`BLOCKS`:
the ``flexrocket`` commands whose result files the block is drawn from (each run once with
``--out results/readme-figures/NAME/K --quiet`` appended, and reused from there until
``--refresh``), and the function that renders the block's Markdown from those files.  The
commands are the ones the prose around the block quotes: :func:`check_commands_quoted`
(run by ``tests/test_readme.py``) fails if one is not in the document word for word.  The
comparison is on whitespace-normalised text, so line wrapping is free.

Machine-dependent figures (timings) are ``measured`` blocks: their commands run as quoted (in
a scratch folder) and their printed output is kept with the machine and the date in
``docs/measurements/NAME.json`` (committed), from which the block is rendered; only
``--refresh`` measures again, so ``--check`` and the tests compare against the committed
measurement, never against a new timing.

Adding a block: write ``render(dirs, current) -> str`` (``dirs``: one result folder per
command, ``current``: the block's text now, for blocks that keep their code, see
:func:`python_output`), add a :class:`Block` to :data:`BLOCKS` (``slow=True`` if its commands
take more than seconds; the default test run then skips it), and put the two marker lines
around the figures in the document.  ``tests/test_readme.py::test_figure_block_is_fresh``
picks it up.

A plain file beside ``tests/mutation.py`` (a development tool that reads and writes the
checkout's documents), not part of the installed package.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import importlib
import io
import json
import math
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from flexrocket_env.machine import cpu_name

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "results" / "readme-figures"
MEASUREMENTS = ROOT / "docs" / "measurements"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

START = re.compile(r"^<!--\s*figures:\s*python tests/readme_figures\.py\s+([\w-]+)\s*-->\s*$")
END = re.compile(r"^<!--\s*/figures\s*-->\s*$")


@dataclass(frozen=True)
class Block:
    """One generated block: the commands it is drawn from and its renderer."""

    name: str
    render: Callable[[list[Path], str], str]
    commands: tuple[str, ...] = ()
    slow: bool = False
    doc: str = ""
    #: machine-dependent (timings): the commands' output is kept, with the machine and the
    #: date, in ``docs/measurements/<measurement or name>.json`` (committed); the block is
    #: rendered from that file, which only ``--refresh`` rewrites (by rerunning the commands)
    measured: bool = False
    measurement: str = ""
    #: the result folder's name under ``results/readme-figures/`` (default the block's): blocks
    #: drawn from the same commands (``design`` and ``margins-pid-lr``) share one run
    cache: str = ""

    @property
    def measurement_file(self) -> Path:
        return MEASUREMENTS / f"{self.measurement or self.name}.json"


@dataclass
class Region:
    """Where a block sits in a document (0-based line numbers of its two markers)."""

    path: Path
    name: str
    start: int
    end: int
    text: str = field(repr=False)


def flat(text: str) -> str:
    return " ".join(text.split())


# -- finding the blocks ---------------------------------------------------------------------
def regions(path: Path) -> list[Region]:
    """The figure blocks of a Markdown file, in order; an unclosed or nested marker is an
    error naming the line."""
    lines = path.read_text().splitlines()
    out, open_at, name = [], None, ""
    for i, line in enumerate(lines):
        if m := START.match(line):
            if open_at is not None:
                raise ValueError(f"{path.name}:{i + 1}: figures block inside the one at {open_at}")
            open_at, name = i + 1, m.group(1)
        elif END.match(line):
            if open_at is None:
                raise ValueError(f"{path.name}:{i + 1}: <!-- /figures --> without a start")
            out.append(Region(path, name, open_at - 1, i, "\n".join(lines[open_at:i])))
            open_at = None
        elif line.startswith("<!-- figures"):
            raise ValueError(f"{path.name}:{i + 1}: malformed figures marker {line!r}")
    if open_at is not None:
        raise ValueError(f"{path.name}:{open_at}: figures block never closed")
    return out


def all_regions() -> list[Region]:
    return [r for p in DOCS for r in regions(p)]


def check_commands_quoted(block: Block, doc_text: str) -> list[str]:
    """The block's commands that its document does not quote word for word."""
    text = flat(re.sub(r"`", " ", doc_text))
    return [c for c in block.commands if flat(c) not in text]


# -- running the commands -------------------------------------------------------------------
def _flexrocket() -> str:
    exe = Path(sys.executable).parent / "flexrocket"
    return str(exe) if exe.exists() else "flexrocket"


def _has_option(subcommand: str, option: str) -> bool:
    """Whether ``flexrocket SUBCOMMAND`` takes ``option`` (``design`` prints no progress, so it
    has no ``--quiet``)."""
    parser = importlib.import_module(f"flexrocket_env.cli.{subcommand}").build_parser()
    return any(option in a.option_strings for a in parser._actions)


def result_dirs(block: Block, refresh: bool = False, cache: Path = CACHE) -> list[Path]:
    """One folder per command of ``block``, run now unless a finished run of the same command
    is there (a ``command.txt`` stamp written last)."""
    dirs = []
    for k, command in enumerate(block.commands):
        d = cache / (block.cache or block.name) / str(k)
        stamp = d / "command.txt"
        if refresh or not stamp.exists() or stamp.read_text() != command:
            if d.exists():
                shutil.rmtree(d)
            d.parent.mkdir(parents=True, exist_ok=True)
            argv = shlex.split(command)
            argv[0] = _flexrocket()
            print(f"[{block.name}] {command}", file=sys.stderr)
            quiet = ["--quiet"] if _has_option(argv[1], "--quiet") else []
            subprocess.run([*argv, "--out", str(d), *quiet], check=True, cwd=ROOT)
            stamp.write_text(command)
        dirs.append(d)
    return dirs


def machine() -> dict[str, Any]:
    """What a timing depends on: CPU model and count, load before the run, versions."""
    return {
        "cpu": cpu_name() or platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "load_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
        "system": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def measure(block: Block, refresh: bool = False) -> list[Path]:
    """``[the block's measurement file]``, written first (commands run as quoted, output
    kept) if it is missing or ``refresh``; an existing file is never rewritten otherwise."""
    path = block.measurement_file
    if path.exists() and not refresh:
        return [path]
    runs = []
    for command in block.commands:
        argv = shlex.split(command)
        if argv[0] == "flexrocket":
            argv[0] = _flexrocket()
        elif argv[0] == "python":
            argv[0] = sys.executable
            if len(argv) > 1 and argv[1].endswith(".py"):  # a checkout's script, as quoted
                argv[1] = str(ROOT / argv[1])
        print(f"[{block.name}] {command}", file=sys.stderr)
        with tempfile.TemporaryDirectory() as work:  # whatever the command writes: thrown away
            info = machine()
            t0 = time.perf_counter()
            r = subprocess.run(argv, check=True, cwd=work, capture_output=True, text=True)
            info["seconds"] = round(time.perf_counter() - t0, 3)
        runs.append({"command": command, "stdout": r.stdout, "machine": info})
    data = {
        "block": block.name,
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "runs": runs,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    tmp.replace(path)  # atomic: a half-written file never replaces a good one
    return [path]


def inputs(block: Block, refresh: bool = False, cache: Path = CACHE) -> list[Path]:
    """What the block is rendered from: its measurement file, or its result folders."""
    if block.measured:
        return measure(block, refresh)
    return result_dirs(block, refresh=refresh, cache=cache)


def generate(block: Block, current: str, dirs: list[Path] | None = None) -> str:
    return block.render(inputs(block) if dirs is None else dirs, current).strip("\n")


# -- number formats -------------------------------------------------------------------------
def summary(path: Path) -> list[dict[str, float | str]]:
    """Rows of an ``evaluate`` ``summary.csv`` (numbers as floats)."""
    rows = list(csv.DictReader(path.open()))
    return [
        {k: (v if k in ("controller", "failures") else float(v)) for k, v in r.items()}
        for r in rows
    ]


def burnouts(s: dict) -> str:
    return f"{round(s['success_rate'] * s['episodes'])} / {int(s['episodes'])}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


_REASON = {
    "bending_moment_limit": "bending-limit",
    "attitude_error_limit": "attitude-limit",
    "aero_load_limit": "q-alpha-limit",
}


def failures(s: dict) -> str:
    """``99 bending-limit and 1 attitude-limit`` from ``bending_moment_limit:99;...``."""
    parts = [p.split(":") for p in str(s["failures"]).split(";") if p]
    parts.sort(key=lambda p: (-int(p[1]), p[0]))
    words = [f"{n} {_REASON.get(r, r.replace('_', ' '))}" for r, n in parts]
    return ", ".join(words[:-1]) + (" and " if len(words) > 1 else "") + words[-1]


# -- the renderers --------------------------------------------------------------------------
def render_reproduction(dirs: list[Path], current: str) -> str:
    """The paragraph after the README images, from ``report.md`` of ``flexrocket reproduce``."""
    report = (dirs[0] / "report.md").read_text()
    m = re.search(r"\| 1\.05 and 6\.6 \| ([0-9.]+) and ([0-9.]+) ", report)
    lost = re.search(r"all options of the physical set \| lost ([0-9.]+) s", report)
    if not (m and lost):
        raise ValueError("report.md: no frequency row or no physical-set sensitivity row")
    f1, f2 = float(m.group(1)), float(m.group(2))
    return f"""With the default `--model paper`, the differences between rigid and flexible grow
with flexibility, as the paper says. Most of the difference comes from the paper's weight at
mid-length, which bends a free body. The initial frequencies follow from the stated EI
({f1:.3g} and {f2:.3g} Hz), not the stated 1.05 and 6.6 Hz. With `--model physical` (thrust through
the gimbal) the open-loop profile tumbles the rocket within about {float(lost.group(1)):.0f} s.
Errata, derivations and decisions are in [docs/paper-notes.md](docs/paper-notes.md)."""


_OUT = re.compile(r"^(\s*)# -> .*$")


def python_output(dirs: list[Path], current: str) -> str:
    """A fenced python block whose ``# -> TEXT`` lines are what the ``print`` above each
    prints: the block's own code is kept and run, and only those lines are rewritten."""
    lines = current.strip("\n").splitlines()
    if not (lines and lines[0].startswith("```python") and lines[-1].startswith("```")):
        raise ValueError("python_output: the block must be one fenced python block")
    body = lines[1:-1]
    code, marks = [], 0
    for line in body:
        if m := _OUT.match(line):
            code.append(f"{m.group(1)}print('\\x00{marks}')")
            marks += 1
        else:
            code.append(line)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile("\n".join(code), "<readme block>", "exec"), {"__name__": "__readme__"})
    printed, last, got = buf.getvalue().splitlines(), None, {}
    for line in printed:
        if line.startswith("\x00"):
            got[int(line[1:])] = last
        else:
            last = line
    out, k = [], 0
    for line in body:
        if m := _OUT.match(line):
            if got.get(k) is None:
                raise ValueError(f"python_output: nothing printed above '# ->' number {k}")
            out.append(f"{m.group(1)}# -> {got[k]}")
            k += 1
        else:
            out.append(line)
    return "\n".join([lines[0], *out, lines[-1]])


def render_design(dirs: list[Path], current: str) -> str:
    """The design-study paragraph: the rigid instability pole over the burn (the linear
    model at 1 s spacing, 20-50 s) and ``margins.csv`` of ``flexrocket design``."""
    from flexrocket_env.linear import linear_model, nominal_trajectory

    rows = list(csv.DictReader((dirs[0] / "margins.csv").open()))

    def peaks(ctrl: str, mode: str) -> list[float]:
        return [
            float(r["bending_peak_db"])
            for r in rows
            if r["controller"] == ctrl and r["action_mode"] == mode and r["loop"] == "bending"
        ]

    pid = [r for r in rows if r["controller"] == "pid"]
    if not all(r["meets_targets"] == "True" for r in pid):
        raise ValueError("margins.csv: the PID misses a target; the paragraph says it meets them")
    a, t = peaks("lqr", "angle"), peaks("lqr", "torque")
    p = peaks("pid", "angle") + peaks("pid", "torque")
    nom = nominal_trajectory(action_mode="angle")

    def pole(t: float) -> float:
        A = linear_model(t, bending=False, input="theta2_ddot", nominal=nom).A
        return float(np.linalg.eigvals(A).real.max())

    times = np.arange(20.0, 50.0, 1.0)
    poles = [pole(x) for x in times]
    k = int(np.argmax(poles))
    return f"""**Design study**: `flexrocket design --out results/design` plots the rigid
aerodynamic instability pole over the burn ({pole(nom.max_q_time):.2f} 1/s at max-q, peaking at
{poles[k]:.2f} 1/s near {times[k]:.0f} s), the bending-frequency and damping
migration, the pole-zero map of the rate gyro at several stations (the mode-1 zero lies below
its pole at 0.2 L and above it at 0.5 L), Nichols and Bode plots of the PID loop, and writes
`margins.csv` / `margins.md` (gain and phase margins with `control.stability_margins`, loop
broken at the nozzle command, discrete at the control rate). The PID meets 6 dB (both gain
margins: the vehicle is open-loop unstable) and 30 deg with mode 1 gain-stabilised
(<= {max(p):.1f} dB) at every frozen time in both modes; the LQR meets the gain and phase
targets but, feeding back mode 1, phase-stabilises it (loop gain near the mode {max(a):.1f} to
{min(a):.1f} dB in angle mode, +{min(t):.1f} to +{max(t):.1f} dB in torque mode; column
`bending_peak_db` of `margins.csv`): an active-damping design, not a gain-stabilised one."""


EVAL_PLANAR = (
    "flexrocket evaluate --controller agents/pretrained/flexrocket_v0_torque.zip pid lqr zero "
    "--episodes 100 --dispersion dispersed --action-mode torque"
)
PLANAR_NAMES = ["residual PPO + PID (shipped)", "PID", "LQR (full state)", "zero"]


def render_eval_planar(dirs: list[Path], current: str) -> str:
    """The shipped-policy table and the ratios quoted below it (limit 150 kN m)."""
    rows = summary(dirs[0] / "summary.csv")
    if len(rows) != len(PLANAR_NAMES):
        raise ValueError(f"summary.csv: {len(rows)} controllers, expected {len(PLANAR_NAMES)}")
    lim = 150.0
    best = min(r["pitch_rms_deg"] for r in rows if r["success_rate"] > 0)
    body = []
    for name, s in zip(PLANAR_NAMES, rows, strict=True):
        rms = f"{s['pitch_rms_deg']:.3f} deg"
        mean = f"{s['mean_bending_frac'] * lim:.1f} kN m ({s['mean_bending_frac']:.3f}"
        mean += " of limit)" if not body else ")"
        body.append(
            [
                name,
                burnouts(s),
                f"{s['mean_return']:.0f}",
                f"**{rms}**" if s["pitch_rms_deg"] == best else rms,
                mean,
                f"{s['max_bending_frac'] * lim:.1f} kN m",
            ]
        )
    header = ["controller", "burnout", "mean return", "pitch RMS", "mean peak root moment"]
    header += ["max peak root moment"]
    sb3, pid, lqr, _ = rows
    above = 100 * (sb3["mean_bending_frac"] / pid["mean_bending_frac"] - 1)
    worst = 100 * (sb3["max_bending_frac"] / pid["max_bending_frac"] - 1)
    table = _table(header, body)
    return f"""{table}

(pitch RMS: per-episode RMS of the true pitch error, mean over the episodes; peak root
moment: per-episode max |M_root|, mean and max over the episodes; limit 150 kN m.) The
residual policy matches the PID's success rate and **beats it on pitch tracking:
{pid["pitch_rms_deg"] / sb3["pitch_rms_deg"]:.1f}x lower pitch RMS** (and the LQR's by
{lqr["pitch_rms_deg"] / sb3["pitch_rms_deg"]:.1f}x), with the highest mean return. It does
**not** beat it on bending: tighter tracking through the winds and gusts loads the structure,
and its mean peak root moment is {above:.1f} % above the PID's (the worst episode is within
{worst:.1f} %). The largest gimbal rate of the 100 episodes is {sb3["max_gimbal_rate_degps"]:.2f}
deg/s for the policy and {pid["max_gimbal_rate_degps"]:.2f} deg/s for the PID."""


EVAL_3D = (
    "flexrocket evaluate --env flexrocket/FlexRocket3D-v0 --controller {} --episodes 100 "
    "--seed 10000 --dispersion dispersed"
)


def render_eval_3d(dirs: list[Path], current: str) -> str:
    """The 3-D table: the PID (torque, angle), the two-axis LQR (torque), the zero, and the
    zero's failures."""
    pid_t, zero_t = summary(dirs[0] / "summary.csv")
    (pid_a,) = summary(dirs[1] / "summary.csv")
    (lqr_t,) = summary(dirs[2] / "summary.csv")
    body = []
    for name, mode, s in (
        ("PID", "torque", pid_t),
        ("PID", "angle", pid_a),
        ("LQR", "torque", lqr_t),
    ):
        body.append([name, mode, burnouts(s)] + _cells3d(s))
    body.append(["zero", "torque", burnouts(zero_t)] + _cells3d(zero_t))
    header = ["controller", "mode", "burnout", "pitch RMS", "pitch + yaw RMS", "max q alpha"]
    header += ["peak root moment / limit (max, mean)", "max gimbal", "mean return"]
    return f"{_table(header, body)}\n\n(zero: {failures(zero_t)} failures.)"


def _cells3d(s: dict) -> list[str]:
    ok = s["success_rate"] > 0  # tracking figures of a controller that never burns out: '-'
    return [
        f"{s['pitch_rms_deg']:.3f} deg" if ok else "-",
        f"{s['attitude_rms_deg']:.3f} deg" if ok else "-",
        f"{s['max_qalpha_Pa_rad']:.0f} Pa rad" if ok else "-",
        f"{s['max_bending_frac']:.3f}, {s['mean_bending_frac']:.3f}",
        f"{s['max_gimbal_deg']:.2f} deg",
        f"{s['mean_return']:.0f}",
    ]


EVAL_V1 = (
    "flexrocket evaluate --env flexrocket/FlexRocket-v1 --controller pid pid_lr lqr zero "
    "agents/pretrained/flexrocket_v0_torque.zip --episodes 100 --dispersion {}"
)
SB3_V1 = "sb3:flexrocket_v0_torque.zip"
_V1_REASON = {
    "bending_moment_limit": "bending",
    "aero_load_limit": "q alpha",
    "attitude_error_limit": "attitude",
    "ground_impact": "ground",
}


def render_eval_v1(dirs: list[Path], current: str) -> str:
    """The FlexRocket-v1 table (dispersed, severe) and the load relief against the PID."""
    body, by = [], {}
    for level, d in zip(("dispersed", "severe"), dirs, strict=True):
        for s in summary(d / "summary.csv"):
            by[level, s["controller"]] = s
            fails = [p.split(":") for p in str(s["failures"]).split(";") if p]
            fails.sort(key=lambda p: (-int(p[1]), p[0]))
            body.append(
                [
                    level,
                    str(s["controller"]),
                    burnouts(s),
                    f"{s['pitch_rms_deg']:.3f} deg" if s["success_rate"] > 0 else "",
                    f"{s['max_qalpha_Pa_rad']:.0f}, {s['mean_qalpha_Pa_rad']:.0f} Pa rad",
                    f"{s['max_bending_frac']:.3f}, {s['mean_bending_frac']:.3f}",
                    f"{s['max_gimbal_deg']:.2f} deg",
                    ", ".join(f"{_V1_REASON.get(r, r.replace('_', ' '))} {n}" for r, n in fails),
                ]
            )
    header = ["level", "controller", "success", "pitch RMS", "peak q alpha (max, mean)"]
    header += ["peak load (max, mean)", "max gimbal", "failures"]

    def change(key: str, level: str) -> str:
        return f"{100 * (by[level, 'pid_lr'][key] / by[level, 'pid'][key] - 1):+.1f} %"

    levels = ("dispersed", "severe")

    def ok(name: str) -> str:
        return " and ".join(burnouts(by[lv, name]) for lv in levels)

    qm = [change("mean_qalpha_Pa_rad", lv) for lv in levels]
    qx = [change("max_qalpha_Pa_rad", lv) for lv in levels]
    lm = [change("mean_bending_frac", lv) for lv in levels]
    lx = [change("max_bending_frac", lv) for lv in levels]
    rms = [f"{by[lv, 'pid_lr']['pitch_rms_deg'] - by[lv, 'pid']['pitch_rms_deg']:+.2f} deg"
           for lv in levels]  # fmt: skip
    return f"""{_table(header, body)}

Against the plain PID, `pid_lr` changes the mean peak q alpha by {qm[0]} (dispersed) and
{qm[1]} (severe) and the largest by {qx[0]} and {qx[1]}; the mean peak load by {lm[0]} and
{lm[1]} and the largest by {lx[0]} and {lx[1]}; the pitch RMS by {rms[0]} and {rms[1]}.
`pid_lr` burns out in {ok("pid_lr")} episodes (dispersed, severe),
the PID in {ok("pid")}, the shipped RL policy in {ok(SB3_V1)}."""


EVAL_3D_V1 = (
    "flexrocket evaluate --env flexrocket/FlexRocket3D-v1 --controller pid lqr zero --episodes 100 "
    "--seed 10000 --dispersion {}"
)


def render_eval_3d_v1(dirs: list[Path], current: str) -> str:
    """The FlexRocket3D-v1 table (dispersed, severe): tracking, peak q alpha and load."""
    body = []
    for level, d in zip(("dispersed", "severe"), dirs, strict=True):
        for s in summary(d / "summary.csv"):
            ok = s["success_rate"] > 0  # tracking figures of a controller that never burns out
            body.append(
                [
                    level,
                    str(s["controller"]),
                    burnouts(s),
                    f"{s['pitch_rms_deg']:.3f} deg" if ok else "",
                    f"{s['attitude_rms_deg']:.3f} deg" if ok else "",
                    f"{s['max_qalpha_Pa_rad']:.0f} Pa rad",
                    f"{s['max_bending_frac']:.3f}, {s['mean_bending_frac']:.3f}",
                    f"{s['max_gimbal_deg']:.2f} deg",
                    _failures_v1(s),
                ]
            )
    header = ["level", "controller", "success", "pitch RMS", "pitch + yaw RMS", "peak q alpha"]
    header += ["peak load (max, mean)", "max gimbal", "failures"]
    return _table(header, body)


def _failures_v1(s: dict) -> str:
    """``bending_moment_limit:3;ground_impact:1`` -> ``bending 3, ground 1`` (most first)."""
    fails = [p.split(":") for p in str(s["failures"]).split(";") if p]
    fails.sort(key=lambda p: (-int(p[1]), p[0]))
    return ", ".join(f"{_V1_REASON.get(r, r.replace('_', ' '))} {n}" for r, n in fails)


STANDALONE = (
    "flexrocket evaluate --controller agents/pretrained/flexrocket_v0_torque_standalone.zip "
    "--episodes 100 --seed 20000000 --dispersion dispersed"
)
STANDALONE_REF = (
    "flexrocket evaluate --controller pid --episodes 100 --seed 20000000 --dispersion dispersed"
)


def render_standalone(dirs: list[Path], current: str) -> str:
    """The stand-alone policy against the PID on unseen dispersed seeds, and issue 17 item
    1's three targets."""
    (sa,) = summary(dirs[0] / "summary.csv")
    (pid,) = summary(dirs[1] / "summary.csv")
    cap = 1.1 * pid["mean_bending_frac"]
    met = [
        sa["success_rate"] >= pid["success_rate"],
        sa["pitch_rms_deg"] <= pid["pitch_rms_deg"],
        sa["mean_bending_frac"] <= cap,
    ]
    n = int(sa["episodes"])
    return _wrap(f"""On {n} unseen dispersed episodes (seeds from 20,000,000, the first command):
{burnouts(sa)} burnouts, pitch RMS {sa["pitch_rms_deg"]:.3f} deg, mean peak root moment
{sa["mean_bending_frac"]:.3f} of the limit, against the PID's {burnouts(pid)},
{pid["pitch_rms_deg"]:.3f} deg and {pid["mean_bending_frac"]:.3f} on the same episodes (the second
command; the issue's 1.1 x PID cap on the load: {cap:.3f}). Of issue 17's three targets (success
equal to the PID's, pitch RMS no higher, mean peak load at most 1.1 x) it meets {sum(met)}.""")


LOAD_RELIEF = (
    "flexrocket evaluate --env flexrocket/FlexRocket-v1 --controller pid pid_lr lqr zero "
    "agents/pretrained/flexrocket_v1_severe_load_relief.zip --episodes 100 --dispersion severe"
)
SB3_LR = "sb3:flexrocket_v1_severe_load_relief.zip"


def render_load_relief(dirs: list[Path], current: str) -> str:
    """The load-relief policy against pid, pid_lr, lqr on 100 severe episodes, and which of
    issue 17 item 2's targets it meets."""
    by = {s["controller"]: s for s in summary(dirs[0] / "summary.csv")}
    body = []
    for name, s in by.items():
        body.append(
            [
                str(name),
                burnouts(s),
                f"{s['pitch_rms_deg']:.3f} deg" if s["success_rate"] > 0 else "",
                f"{s['mean_qalpha_Pa_rad']:.0f}, {s['max_qalpha_Pa_rad']:.0f} Pa rad",
                f"{s['mean_bending_frac']:.3f}, {s['max_bending_frac']:.3f}",
                f"{s['mean_return']:.0f}",
                _failures_v1(s),
            ]
        )
    header = ["controller", "success", "pitch RMS", "peak q alpha (mean, max)"]
    header += ["peak load (mean, max)", "mean return", "failures"]
    pol, pid, lr = by[SB3_LR], by["pid"], by["pid_lr"]

    def change(a: dict, ref: dict, key: str) -> float:
        return 100 * (a[key] / ref[key] - 1)

    q, b = change(pol, pid, "mean_qalpha_Pa_rad"), change(pol, pid, "mean_bending_frac")
    q_lr, b_lr = change(pol, lr, "mean_qalpha_Pa_rad"), change(pol, lr, "mean_bending_frac")
    q0, b0 = change(lr, pid, "mean_qalpha_Pa_rad"), change(lr, pid, "mean_bending_frac")
    d_rms = pol["pitch_rms_deg"] - pid["pitch_rms_deg"]
    met = [
        pol["success_rate"] >= pid["success_rate"],
        q <= -20 and b <= -20,
        q_lr < 0 or b_lr < 0,
        d_rms <= 0.5,
    ]
    verdict = "meets all four" if all(met) else f"meets {sum(met)} of the four"
    return f"""{_table(header, body)}

Against the plain PID the policy changes the mean peak q alpha by {q:+.1f} % and the mean peak
load by {b:+.1f} % (`pid_lr`: {q0:+.1f} % and {b0:+.1f} %), against `pid_lr` by {q_lr:+.1f} %
and {b_lr:+.1f} %; its pitch RMS is {d_rms:+.2f} deg from the PID's, and it burns out in
{burnouts(pol)} episodes (the PID {burnouts(pid)}, `pid_lr` {burnouts(lr)}). Of issue 17's
targets (success at least the PID's, both means 20 % or more below the PID's, below `pid_lr`
on one of them, pitch RMS within 0.5 deg of the PID's) it {verdict}."""


def _where(label: str) -> str:
    """``t=10s`` -> ``t = 10 s`` (design.frozen_times labels); the others as they are."""
    m = re.fullmatch(r"t=(\d+)s", label)
    return f"t = {m.group(1)} s" if m else label


def render_margins_3d(dirs: list[Path], current: str) -> str:
    """The worst 3-D margins over the frozen times and both axes, from margins_3d.csv."""
    rows = list(csv.DictReader((dirs[0] / "margins_3d.csv").open()))
    f = {k: float for k in ("gm_low_db", "gm_high_db", "pm_deg", "bending_peak_db")}
    for r in rows:
        for k in [*f, "axis_disk_alpha", "mimo_disk_alpha", "mimo_disk_gm_db", "mimo_disk_pm_deg"]:
            r[k] = float(r[k])
    body, gap, worst = [], 0.0, None
    for ctrl, mode in (("pid", "torque"), ("pid", "angle"), ("lqr", "torque"), ("lqr", "angle")):
        rs = [r for r in rows if r["controller"] == ctrl and r["action_mode"] == mode]
        if not rs:
            raise ValueError(f"margins_3d.csv: no rows for {ctrl} {mode}")
        m = min(rs, key=lambda r: r["mimo_disk_alpha"])
        peak = max(r["bending_peak_db"] for r in rs)
        # no upper crossover (margins_3d.csv: nan) at every time: the gain may rise freely
        ups = [r["gm_high_db"] for r in rs if math.isfinite(r["gm_high_db"])]
        up = min(ups) if ups else math.inf
        body.append(
            [
                ctrl,
                mode,
                f"{min(r['gm_low_db'] for r in rs):.1f}",
                "inf" if math.isinf(up) else f"{up:.1f}",
                f"{min(r['pm_deg'] for r in rs):.1f}",
                f"{peak:+.1f}" + (" (phase-stabilised)" if ctrl == "lqr" else ""),
                f"{min(r['axis_disk_alpha'] for r in rs):.2f}",
                f"{m['mimo_disk_alpha']:.2f} ({m['mimo_disk_gm_db']:.1f} / "
                f"{m['mimo_disk_pm_deg']:.1f}, at {_where(m['time'])})",
            ]
        )
        if worst is None or m["mimo_disk_alpha"] < worst[2]["mimo_disk_alpha"]:
            worst = (ctrl, mode, m)
        for t in {r["time"] for r in rs}:  # pitch against yaw at each time
            p, y = (next(r for r in rs if r["time"] == t and r["axis"] == a) for a in AXES)
            for k in ("gm_low_db", "gm_high_db", "bending_peak_db"):  # the dB figures
                if math.isfinite(p[k]) and math.isfinite(y[k]):
                    gap = max(gap, abs(p[k] - y[k]))
    header = ["controller", "action mode", "lower GM (dB)", "upper GM (dB)", "PM (deg)"]
    header += ["mode-1 peak (dB)", "axis disk margin"]
    header += ["MIMO disk margin (GM dB / PM deg, where)"]
    c, mode, m = worst
    return f"""{_table(header, body)}

(The worst over the 7 frozen times and both axes; pitch and yaw agree to
{math.ceil(gap * 100) / 100:.2f} dB.) The smallest MIMO disk margin is the {mode}-mode
{c.upper()}'s: {m["mimo_disk_alpha"]:.2f} at {_where(m["time"])}."""


AXES = ("pitch", "yaw")

# -- machine-dependent figures, from a measurement file (docs/measurements/NAME.json) ------
BENCH = "flexrocket bench"


def _measured(path: Path) -> tuple[dict, str]:
    """(the file's data, ``the machine and date`` phrase) of a measurement file."""
    data = json.loads(path.read_text())
    m = data["runs"][0]["machine"]
    load = m.get("load_1min")
    where = f"{m['cores']} x {m['cpu']}" + (f", load {load:.1f}" if load is not None else "")
    return data, f"({where}, {data['date']})"


def _rate(text: str) -> float:
    return float(text.replace(",", ""))


def _k(x: float) -> str:
    """91_300 -> ``91.3k``, 546_000 -> ``546k``."""
    return f"{x / 1e3:.3g}k" if x < 1e5 else f"{x / 1e3:.0f}k"


def parse_bench(out: str) -> dict[str, Any]:
    """The figures of ``flexrocket bench``'s printed table (``cli/bench.py``): best rates,
    the paired-ratio medians, the loads it printed, the vector table, kernel times, the 3-D
    step profile and the flight timings."""
    got: dict[str, Any] = {"vector": {}, "vector3d": {}, "kernel_us": {}, "flights": {}}

    def one(pattern: str) -> re.Match:
        m = re.search(pattern, out, flags=re.M)
        if not m:
            raise ValueError(f"flexrocket bench output: no line matching {pattern!r}")
        return m

    num = r"([\d,]+)(?: \(median\s+[\d,]+, load\s+([\d.]+)\))?"
    m = one(rf"^\s+FlexRocket-v0\s+{num}")
    got["single"] = _rate(m.group(1))
    #: every 1-min load average the run printed (its header's, each rate's, the profile's)
    got["loads"] = [float(x) for x in re.findall(r"\b(?:load|now)[ \t]+([\d.]+)", out)]
    got["single3d"] = _rate(one(rf"^\s+FlexRocket3D-v0\s+{num}").group(1))
    got["cartpole"] = _rate(one(rf"^\s+CartPole-v1\s+{num}").group(1))
    m = one(r"ratio FlexRocket / CartPole = ([\d.]+) \(median ([\d.]+)")
    got["ratio"], got["ratio_median"] = float(m.group(1)), float(m.group(2))
    m = one(r"ratio FlexRocket3D / CartPole = ([\d.]+) \(median ([\d.]+)")
    got["ratio3d"], got["ratio3d_median"] = float(m.group(1)), float(m.group(2))
    row = r"^\s+(\d+)\s+([\d,]+)\s+([\d,]+)\s+[\d.]+\s+([\d,]+|-)\s+(?:[\d.]+|-)\s+([\d.]+)"
    for m in re.finditer(row, out, flags=re.M):
        got["vector"][int(m.group(1))] = _rate(m.group(2))
        got["loads"].append(float(m.group(5)))
        if m.group(4) != "-":
            got["vector3d"][int(m.group(1))] = _rate(m.group(4))
    if 1024 not in got["vector"] or 1024 not in got["vector3d"]:
        raise ValueError("flexrocket bench output: no vector-env row at N = 1024")
    for m in re.finditer(r"^\s+(planar|3-D)\s+([\d.]+) us$", out, flags=re.M):
        got["kernel_us"][m.group(1)] = float(m.group(2))
    m = one(r"(\d+) kernel evaluations, (\d+) table rows")
    got["n_rhs"], got["n_modal"] = int(m.group(1)), int(m.group(2))
    keys = ("rhs", "rhs_alloc", "modal_at", "measure", "kernel", "env", "info")
    pat = r"rhs ([\d.]+) \(fresh scratch ([\d.]+)\), table row ([\d.]+), measure ([\d.]+), "
    pat += r"kernel step ([\d.]+), wrapped env.step ([\d.]+), info dict ([\d.]+)"
    m = one(pat)
    got["profile"] = {k: float(m.group(i + 1)) for i, k in enumerate(keys)}
    pat = r"^\s+(\S+)\s+(\S+)\s+wall\s+([\d.]+) s\s+([\d.]+) x real time"
    for m in re.finditer(pat, out, flags=re.M):
        got["flights"][m.group(1), m.group(2)] = (float(m.group(3)), float(m.group(4)))
    return got


def _flight(b: dict, vehicle: str, integrator: str = "rk4") -> tuple[float, float]:
    if (vehicle, integrator) in b["flights"]:
        return b["flights"][vehicle, integrator]
    raise ValueError(f"flexrocket bench output: no {integrator} flight of {vehicle}")


def _bench_when(path: Path) -> tuple[dict, dict, str]:
    """(data, parsed figures, ``(2 x CPU, 1-min load 5.5-14.5 during the run, date)``) of the
    bench measurement: the range of the load averages bench printed while it measured (else
    the load before the run)."""
    data = json.loads(path.read_text())
    run = data["runs"][0]
    b = parse_bench(run["stdout"])
    m = run["machine"]
    loads = b["loads"] or [m["load_1min"]]
    lo, hi = min(loads), max(loads)
    load = f"1-min load {lo:.1f}" + (f"-{hi:.1f}" if hi > lo else "") + " during the run"
    return data, b, f"({m['cores']} x {m['cpu']}, {load}, {data['date']})"


def render_bench(dirs: list[Path], current: str) -> str:
    """The planar env's bench sentence."""
    data, b, when = _bench_when(dirs[0])
    v = b["vector"]
    big = max(v)
    wall, x = _flight(b, "paper_high_flex")
    return _wrap(f"""`flexrocket bench` measures both next to CartPole (every rate the best of 5
repeats, `--repeats`; ratios from runs back to back); one run {when}: the wrapped single env
{_k(b["single"])} env-steps/s ({b["ratio"]:.2f} x CartPole-v1, median of the paired ratios
{b["ratio_median"]:.2f}), the vector env {_k(v[1024])} env-steps/s at N = 1024 and
{_k(v[big])} at N = {big}; a 70 s flight of `paper_high_flex` takes {wall:.3f} s with RK4
({x:.0f} x real time). Under load the rates are low; the ratios are the figures to
compare.""")


def render_bench_3d(dirs: list[Path], current: str) -> str:
    """The 3-D env's bench paragraph (the same ``flexrocket bench`` run)."""
    data, b, when = _bench_when(dirs[0])
    v3, v, pr, k = b["vector3d"], b["vector"], b["profile"], b["kernel_us"]
    wall, x = _flight(b, "paper_high_flex_3d")
    fast, xf = _flight(b, "paper_high_flex_3d", "rk4-fast")
    cores = json.loads(dirs[0].read_text())["runs"][0]["machine"]["cores"]

    def met(ok: bool) -> str:
        return "met" if ok else "not met"

    bound = cores * 1e3 / (b["n_rhs"] * pr["rhs"])
    return _wrap(f"""`flexrocket bench` measures the 3-D env beside the planar one and
CartPole in the same run {when}: the wrapped 3-D single env {_k(b["single3d"])} env-steps/s
({b["ratio3d"]:.2f} x CartPole-v1, median of the paired ratios {b["ratio3d_median"]:.2f};
the planar one {b["ratio"]:.2f}), the 3-D vector env {_k(v3[1024])} env-steps/s at N = 1024
({v3[1024] / v[1024]:.2f} x the planar one). A step is {b["n_rhs"]} evaluations of the 3-D
order-n kernel ({k["3-D"]:.2f} us each in the JIT loop, against {k["planar"]:.2f} us for
the planar kernel in the same loop, {k["3-D"] / k["planar"]:.0f} x: arithmetic, not
overhead; {pr["rhs"]:.2f} us as the best of the profile's short runs, near an idle core's
cost) plus {b["n_modal"]} modal-table rows ({pr["modal_at"]:.2f} us each) and the sensors
({pr["measure"]:.1f} us); the whole JIT step of one rocket is {pr["kernel"]:.1f} us, a
wrapped `env.step` {pr["env"]:.1f} us (the profile line; where the time goes is in
[docs/performance.md](docs/performance.md)). Issue 15's targets (200k env-steps/s at
N = 1024, 0.25 x CartPole single) in this run: {met(v3[1024] >= 200_000)} and
{met(b["ratio3d"] >= 0.25)} by the ratio of the bests, {met(b["ratio3d_median"] >= 0.25)}
by the median of the paired ratios; the scalar kernel's evaluations alone ({b["n_rhs"]} x
{pr["rhs"]:.2f} us) bound the single env and small N at about {bound:.0f}k env-steps/s on
{cores} cores, while the vector env flies full blocks of 32 rockets through the batch-major
kernel (`dynamics/kernel3d_batch.py`, bit-identical, about 0.65 us per rocket and evaluation
in CPU time). `simulate3d` has a verification path (FE modal
data re-evaluated in Python at every stage) and a fast path (`fast=True`, the `--fast`
option of `flexrocket simulate`: the same RK4 steps in one JIT loop on a modal table of the
same source, equal to the verification path to 1e-10 relative,
`tests/test_simulate3d_fast.py`): a 70 s flight of `paper_high_flex_3d` takes {wall:.0f} s
on the verification path ({x:.1f} x real time) and {fast:.2f} s on the fast path ({xf:.0f} x
real time, {wall / fast:.0f} x faster).""")


RENDER_BENCH = "python -m flexrocket_env.envs.render_bench"


def parse_render_bench(out: str) -> dict[str, dict[str, float]]:
    """env id -> {blit, blit_cpu, full, full_cpu} ms per frame (envs/render_bench.py)."""
    pat = r"^\s+(\S+)\s+\d+x\d+x3\s+[\d.]+\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)"
    got = {}
    for m in re.finditer(pat, out, flags=re.M):
        a, b, c, d = (float(m.group(i)) for i in range(2, 6))
        got[m.group(1)] = {"blit": a, "blit_cpu": b, "full": c, "full_cpu": d}
    if not got:
        raise ValueError("render_bench output: no frame-time row")
    return got


def render_render_times(dirs: list[Path], current: str) -> str:
    """The frame times of ``render_bench``: wall and CPU on an idle machine; on a loaded one
    (1-min load above the core count) the CPU times only, which the load does not inflate."""
    data, when = _measured(dirs[0])
    m = data["runs"][0]["machine"]
    r = parse_render_bench(data["runs"][0]["stdout"])
    p, s = r["flexrocket/FlexRocket-v0"], r["flexrocket/FlexRocket3D-v0"]
    head = "One figure is drawn once and only the moving parts are redrawn per frame:"
    tail = "(`python -m flexrocket_env.envs.render_bench` prints both)."
    if m.get("load_1min") is not None and m["load_1min"] > m["cores"]:
        return _wrap(f"""{head} {p["blit_cpu"]:.1f} ms of CPU per frame for the planar env and
{s["blit_cpu"]:.1f} ms for the 3-D env, against {p["full_cpu"]:.0f} and {s["full_cpu"]:.0f} ms
for a whole-figure redraw of the same frames in the same run {when}; the wall times of so
loaded a machine say nothing {tail}""")
    wall = f"{p['blit']:.1f} ms per frame for the planar env and {s['blit']:.1f} ms for the 3-D env"
    cpu = f"(wall; {p['blit_cpu']:.1f} and {s['blit_cpu']:.1f} ms of CPU)"
    redraw = f"against {p['full']:.0f} and {s['full']:.0f} ms for a whole-figure redraw"
    return _wrap(f"{head} {wall} {cpu}, {redraw} of the same frames in the same run {when} {tail}")


def _wrap(text: str) -> str:
    """One paragraph, refilled to the README's width."""
    return textwrap.fill(" ".join(text.split()), 95, break_on_hyphens=False)


MC_WALL = "flexrocket montecarlo --controller pid --runs 1000 --seed 0 --out mc-timing"


def parse_mc_wall(out: str) -> tuple[int, float, float]:
    """(runs, seconds, runs/s) of ``flexrocket montecarlo``'s ``flew N runs in S s`` line."""
    m = re.search(r"flew (\d+) runs in ([\d.]+) s \(([\d.]+) runs/s\)", out)
    if not m:
        raise ValueError("montecarlo output: no 'flew N runs in S s (R runs/s)' line")
    return int(m.group(1)), float(m.group(2)), float(m.group(3))


def render_mc_wall(dirs: list[Path], current: str) -> str:
    """The wall time of a 1,000-flight PID campaign (the local backend, all cores)."""
    data = json.loads(dirs[0].read_text())
    run = data["runs"][0]
    n, sec, rate = parse_mc_wall(run["stdout"])
    return _wrap(f"""{n:,} PID flights of the default env (3,500 steps each) took {sec:.1f} s
({rate:.0f} runs/s; `{MC_WALL}`; {_load_phrase(run["machine"], data["date"])}).""")


def _load_phrase(m: dict, date: str) -> str:
    """``2 x AMD EPYC, 1-min load 6.9 at the start, 2026-12-17 04:07 UTC`` of one run."""
    load = m.get("load_1min")
    at = f", 1-min load {load:.1f} at the start" if load is not None else ""
    return f"{m['cores']} x {m['cpu']}{at}, {date}"


REPRODUCE_TIME = "flexrocket reproduce --out results/paper"


def render_reproduce_time(dirs: list[Path], current: str) -> str:
    """The wall time of the paper reproduction (the command as quoted)."""
    data = json.loads(dirs[0].read_text())
    run = data["runs"][0]
    return _wrap(f"""The run took {run["machine"]["seconds"]:.0f} s (`{REPRODUCE_TIME}` timed by
`python tests/readme_figures.py --refresh reproduce-time`; {
        _load_phrase(run["machine"], data["date"])
    }); the first run of a fresh install also compiles and caches the numba
kernels.""")


VIDEO_PLANAR = "flexrocket video --controller pid --seed 0 --out pid.mp4"
VIDEO_3D = (
    "flexrocket video --env flexrocket/FlexRocket3D-v0 --controller pid --seed 0 --out pid3d.mp4"
)


def render_video_times(dirs: list[Path], current: str) -> str:
    """The wall times of the two ``flexrocket video`` commands of the README."""
    data = json.loads(dirs[0].read_text())
    a, b = (r["machine"] for r in data["runs"])
    return _wrap(f"""Each writes a whole episode (3,500 steps, a frame every second step:
25 fps, real time); the two commands above took {a["seconds"]:.0f} s (planar) and
{b["seconds"]:.0f} s (3-D) ({_load_phrase(b, data["date"])};
`python tests/readme_figures.py --refresh video-times`).""")


VEC_ADAPTER = "flexrocket train --measure-throughput --n-envs 8"


def parse_vec_adapter(out: str) -> dict[str, float]:
    """``{"native": rate, "subproc": rate}`` from ``flexrocket train --measure-throughput``."""
    got = {
        m.group(1): float(m.group(2))
        for m in re.finditer(r"^\s*(\w+):\s+([\d.]+) env steps/s", out, flags=re.M)
    }
    if not {"native", "subproc"} <= set(got):
        raise ValueError("train --measure-throughput output: no native or subproc line")
    return got


def render_vec_adapter(dirs: list[Path], current: str) -> str:
    """Env steps/s of the native VecEnv adapter against SubprocVecEnv (8 envs)."""
    data = json.loads(dirs[0].read_text())
    run = data["runs"][0]
    got = parse_vec_adapter(run["stdout"])
    n, s = got["native"], got["subproc"]
    return _wrap(f"""With 8 envs the native adapter steps {n / s:.1f} x as fast as `SubprocVecEnv`
({_k(n)} against {_k(s)} env steps/s under a feedback action, no learning; `{VEC_ADAPTER}`,
{_load_phrase(run["machine"], data["date"])}).""")


def render_margins_pid_lr(dirs: list[Path], current: str) -> str:
    """The worst margins of ``pid_lr`` with bending over the frozen times (margins.csv)."""
    rows = [r for r in csv.DictReader((dirs[0] / "margins.csv").open())]
    rows = [r for r in rows if r["controller"] == "pid_lr" and r["loop"] == "bending"]
    by = {}
    for mode in ("torque", "angle"):
        rs = [r for r in rows if r["action_mode"] == mode]
        if not rs:
            raise ValueError(f"margins.csv: no pid_lr bending rows in {mode} mode")
        by[mode] = {
            k: [float(r[k]) for r in rs]
            for k in ("t_s", "gm_low_db", "gm_high_db", "pm_deg", "bending_peak_db")
        }
    t, a = by["torque"], by["angle"]
    ts = t["t_s"] + a["t_s"]
    return _wrap(f"""Margins on the planar linear model with bending, {min(ts):.1f}-{max(ts):.1f} s
(`flexrocket design` writes the `pid_lr` rows): torque / angle mode, lower gain margin >=
{min(t["gm_low_db"]):.1f} / {min(a["gm_low_db"]):.1f} dB, upper >=
{min(t["gm_high_db"]):.1f} / {min(a["gm_high_db"]):.1f} dB, phase margin >= {min(t["pm_deg"]):.1f}
/ {min(a["pm_deg"]):.1f} deg, bending mode 1 <= {max(t["bending_peak_db"]):.1f} /
{max(a["bending_peak_db"]):.1f} dB.""")


V1_CALM = (
    "flexrocket evaluate --env flexrocket/FlexRocket-v1 --controller pid pid_lr --episodes 1 "
    "--dispersion off"
)


def render_v1_calm(dirs: list[Path], current: str) -> str:
    """The pitch RMS of the PID and pid_lr in calm air (FlexRocket-v1, dispersion off)."""
    by = {str(s["controller"]): s for s in summary(dirs[0] / "summary.csv")}
    lr, pid = by["pid_lr"], by["pid"]
    return _wrap(f"""In calm air (the command above) `pid_lr` flies a pitch RMS of
{lr["pitch_rms_deg"]:.2f} deg against the PID's {pid["pitch_rms_deg"]:.2f} deg, and a peak load
of {lr["max_bending_frac"]:.3f} against {pid["max_bending_frac"]:.3f}.""")


GRADTUNE_EVAL = [
    "flexrocket evaluate --controller pid --pid-config pid_grad_angle --episodes 100 "
    "--dispersion dispersed --action-mode angle --out results/eval_grad_angle",
    "flexrocket evaluate --controller pid --episodes 100 --dispersion dispersed --action-mode "
    "angle --out results/eval_pid_angle",
    "flexrocket evaluate --controller pid --pid-config pid_grad_torque --episodes 100 "
    "--dispersion dispersed --action-mode torque --out results/eval_grad_torque",
    "flexrocket evaluate --controller pid --episodes 100 --dispersion dispersed --action-mode "
    "torque --out results/eval_pid_torque",
]


def _gradtune_yaml(mode: str) -> tuple[dict, tuple[float, float]]:
    """The shipped tuned schedule of ``mode`` and its cost before and after (its header)."""
    import yaml

    path = ROOT / "configs" / "baselines" / f"pid_grad_{mode}.yaml"
    text = path.read_text()
    m = re.search(r"^# cost (-?[\d.]+) -> (-?[\d.]+)", text, flags=re.M)
    if not m:
        raise ValueError(f"{path.name}: no '# cost A -> B' header line")
    return yaml.safe_load(text), (float(m.group(1)), float(m.group(2)))


def _hand_pid() -> dict:
    import yaml

    path = ROOT / "configs" / "baselines" / "pid.yaml"
    return yaml.safe_load(path.read_text())


def render_gradtune_gains(dirs: list[Path], current: str) -> str:
    """The tuned gains at the three tuned breakpoints and the window cost, from the shipped
    ``pid_grad_{angle,torque}.yaml`` (the ``pid_tuned.yaml`` the tune runs wrote)."""
    hand = _hand_pid()
    s = hand["schedule_burn_fraction"]
    idx = [s.index(x) for x in (0.3, 0.5, 0.7)]
    (ga, ca), (gt, ct) = _gradtune_yaml("angle"), _gradtune_yaml("torque")

    def vals(cfg: dict, key: str) -> str:
        return ", ".join(f"{cfg[key][i]:.3g}" for i in idx)

    ratios = {
        key: [g[key][i] / hand[key][i] for g in (ga, gt) for i in idx] for key in ("kp", "ki", "kd")
    }
    kpi, kd = ratios["kp"] + ratios["ki"], ratios["kd"]
    return _wrap(f"""Window cost {ca[0]:.5f} -> {ca[1]:.5f} (angle) and {ct[0]:.5f} -> {ct[1]:.5f}
(torque) in 6 Adam steps (the `# cost` line of each shipped file). Both runs raise kp and ki at
s = 0.3, 0.5, 0.7 by x {min(kpi):.1f}-{max(kpi):.1f} and kd by x {min(kd):.1f}-{max(kd):.1f}
(angle: kp {vals(hand, "kp")} -> {vals(ga, "kp")}; kd {vals(hand, "kd")} -> {vals(ga, "kd")};
torque: kp -> {vals(gt, "kp")}, kd -> {vals(gt, "kd")}).""")


def render_gradtune_eval(dirs: list[Path], current: str) -> str:
    """The hand-tuned and the gradient PID on 100 dispersed episodes per mode."""
    rows = [summary(d / "summary.csv")[0] for d in dirs]
    names = [
        ("gradient `pid_grad_angle`", "angle"),
        ("hand-tuned `pid`", "angle"),
        ("gradient `pid_grad_torque`", "torque"),
        ("hand-tuned `pid`", "torque"),
    ]
    order = [1, 0, 3, 2]  # hand-tuned first in each mode
    body = []
    for k in order:
        (name, mode), s = names[k], rows[k]
        body.append(
            [
                name,
                mode,
                f"{s['success_rate']:.2f}",
                f"{s['pitch_rms_deg']:.3f}",
                f"{s['max_qalpha_Pa_rad']:.0f}",
                f"{s['mean_qalpha_Pa_rad']:.0f}",
                f"{s['max_bending_frac']:.3f}",
                f"{s['mean_bending_frac']:.3f}",
                f"{s['max_gimbal_rate_degps']:.1f}",
                f"{s['mean_return']:.0f}",
            ]
        )
    header = ["design", "mode", "success", "pitch RMS (deg)", "max q-alpha (Pa rad)"]
    header += ["mean q-alpha", "max bending / limit", "mean bending / limit"]
    header += ["max gimbal rate (deg/s)", "mean return"]
    ga, ha, gt, ht = rows

    def pct(g: dict, h: dict, key: str) -> str:
        return f"{100 * (g[key] / h[key] - 1):+.0f} %"

    def x(g: dict, h: dict, key: str) -> str:
        return f"{g[key] / h[key]:.2g}"

    text = _wrap(f"""Gradient against hand-tuned, angle / torque mode: pitch RMS x
{x(ga, ha, "pitch_rms_deg")} /
{x(gt, ht, "pitch_rms_deg")}, max q-alpha {pct(ga, ha, "max_qalpha_Pa_rad")} /
{pct(gt, ht, "max_qalpha_Pa_rad")}, mean q-alpha {pct(ga, ha, "mean_qalpha_Pa_rad")} /
{pct(gt, ht, "mean_qalpha_Pa_rad")}, mean bending load {pct(ga, ha, "mean_bending_frac")} /
{pct(gt, ht, "mean_bending_frac")}, peak bending load {pct(ga, ha, "max_bending_frac")} /
{pct(gt, ht, "max_bending_frac")}, peak gimbal rate x {x(ga, ha, "max_gimbal_rate_degps")} /
{x(gt, ht, "max_gimbal_rate_degps")}, mean return
{ga["mean_return"] - ha["mean_return"]:+.0f} / {gt["mean_return"] - ht["mean_return"]:+.0f}.""")
    return f"{_table(header, body)}\n\n{text}"


GRADTUNE_TIMES = ("t=20s", "max-q", "t=50s")


def render_gradtune_margins(dirs: list[Path], current: str) -> str:
    """The worst margins of the hand-tuned and the gradient PID over t = 20 s, max-q and
    50 s (``experiments.gradtune.margins_rows``, the table a tune run writes as margins.md)."""
    from agents.controllers.pid import PIDConfig
    from flexrocket_env.experiments.gradtune import margins_rows

    body = []
    for mode in ("angle", "torque"):
        designs = {
            "hand-tuned": PIDConfig.load("pid"),
            "gradient": PIDConfig.load(f"pid_grad_{mode}"),
        }
        rows = margins_rows(designs, mode)
        for name in designs:
            rs = [r for r in rows if r["design"] == name and r["time"] in GRADTUNE_TIMES]
            if {r["time"] for r in rs} != set(GRADTUNE_TIMES):
                raise ValueError(f"margins_rows: frozen times {sorted({r['time'] for r in rows})}")
            bend = [r for r in rs if r["loop"] == "bending"]
            wc = [float(r["crossover_radps"]) for r in rs]
            ok = all(r["meets_targets"] in (True, "True") for r in rs)
            body.append(
                [
                    name,
                    mode,
                    f"{min(float(r['gm_low_db']) for r in rs):.1f}",
                    f"{min(float(r['gm_high_db']) for r in rs):.1f}",
                    f"{min(float(r['pm_deg']) for r in rs):.1f}",
                    f"{min(wc):.1f}-{max(wc):.1f}",
                    f"{max(float(r['bending_peak_db']) for r in bend):.1f}",
                    "yes" if ok else "no",
                ]
            )
    header = ["design", "mode", "lower GM (dB)", "upper GM (dB)", "PM (deg)"]
    header += ["crossover (rad/s)", "mode-1 peak (dB)", "meets targets"]
    return _table(header, body)


IDENTIFY = "python tests/identify_recovery.py"


def render_identify(dirs: list[Path], current: str) -> str:
    """The recovery table of ``flexrocket identify`` (tests/identify_recovery.py's cases)."""
    data, when = _measured(dirs[0])
    cases = [json.loads(line) for line in data["runs"][0]["stdout"].splitlines() if line.strip()]
    if not cases:
        raise ValueError("identify_recovery output: no case line")
    short = {"body.bending_stiffness_Nm2": "EI", "body.modal_damping": "zeta"}
    body = []
    for c in cases:
        ei = f"{c['ei_factor']:g}" + ("" if "." in f"{c['ei_factor']:g}" else ".0")
        what = [f"{c['modes']} mode{'s' if c['modes'] > 1 else ''}", f"EI x {ei}"]
        if "body.modal_damping" in c["fitted"]:
            what.append(f"zeta {100 * c['zeta']:g} %")
        if c["cp_shift_m"]:
            what.append(f"centre of pressure {c['cp_shift_m']:+g} m")
        what.append(f"{c['flight_s']:g} s")
        err = c["errors"]
        zeta = err.get("body.modal_damping")
        body.append(
            [
                ", ".join(what),
                ", ".join(short.get(k, k) for k in c["fitted"]),
                f"{100 * err['body.bending_stiffness_Nm2']:+.2f} %",
                "-" if zeta is None else f"{100 * zeta:+.1f} %",
            ]
        )
    table = _table(["flight", "fitted", "EI error", "damping error"], body)
    return f"{table}\n\n(Measured by `{IDENTIFY}` on {when[1:-1]}.)"


BLOCKS: dict[str, Block] = {
    b.name: b
    for b in [
        Block(
            "reproduction",
            render_reproduction,
            ("flexrocket reproduce",),
            doc="frequencies and the tumble time, from report.md",
        ),
        Block("linear-poles", python_output, doc="the linear model's elastic poles at max-q"),
        Block(
            "design",
            render_design,
            ("flexrocket design",),
            slow=True,
            doc="rigid instability pole, margins.csv bending peaks",
        ),
        Block(
            "eval-planar",
            render_eval_planar,
            (EVAL_PLANAR,),
            slow=True,
            doc="shipped policy, PID, LQR, zero on 100 dispersed episodes",
        ),
        Block(
            "eval-3d",
            render_eval_3d,
            (
                EVAL_3D.format("pid zero"),
                EVAL_3D.format("pid") + " --action-mode angle",
                EVAL_3D.format("lqr"),
            ),
            slow=True,
            doc="the 3-D PID, LQR and zero on 100 dispersed episodes",
        ),
        Block(
            "eval-v1",
            render_eval_v1,
            (EVAL_V1.format("dispersed"), EVAL_V1.format("severe")),
            slow=True,
            doc="FlexRocket-v1: PID, pid_lr, LQR, zero on 100 dispersed and severe episodes",
        ),
        Block(
            "eval-3d-v1",
            render_eval_3d_v1,
            (EVAL_3D_V1.format("dispersed"), EVAL_3D_V1.format("severe")),
            slow=True,
            doc="FlexRocket3D-v1: PID, LQR, zero on 100 dispersed and severe episodes",
        ),
        Block(
            "standalone",
            render_standalone,
            (STANDALONE, STANDALONE_REF),
            slow=True,
            doc="the stand-alone policy, the PID and the teacher on unseen dispersed episodes",
        ),
        Block(
            "load-relief",
            render_load_relief,
            (LOAD_RELIEF,),
            slow=True,
            doc="the v1 severe load-relief policy against pid, pid_lr, lqr, zero (100 episodes)",
        ),
        Block(
            "margins-3d",
            render_margins_3d,
            ("flexrocket design --env flexrocket/FlexRocket3D-v0",),
            slow=True,
            doc="the worst 3-D margins per controller and mode, margins_3d.csv",
        ),
        Block(
            "bench",
            render_bench,
            (BENCH,),
            measured=True,
            doc="planar env-steps/s and flight time (machine-dependent)",
        ),
        Block(
            "bench-3d",
            render_bench_3d,
            (BENCH,),
            measured=True,
            measurement="bench",
            doc="3-D env-steps/s, kernel and simulate3d times (machine-dependent)",
        ),
        Block(
            "render-times",
            render_render_times,
            (RENDER_BENCH,),
            measured=True,
            doc="rgb_array frame times (machine-dependent)",
        ),
        Block(
            "identify",
            render_identify,
            (IDENTIFY,),
            measured=True,
            doc="flexrocket identify: EI and damping recovered from noisy synthetic flights",
        ),
        Block(
            "reproduce-time",
            render_reproduce_time,
            (REPRODUCE_TIME,),
            measured=True,
            doc="wall time of the paper reproduction (machine-dependent)",
        ),
        Block(
            "video-times",
            render_video_times,
            (VIDEO_PLANAR, VIDEO_3D),
            measured=True,
            doc="wall time of a whole-episode video, planar and 3-D (machine-dependent)",
        ),
        Block(
            "vec-adapter",
            render_vec_adapter,
            (VEC_ADAPTER,),
            measured=True,
            doc="env steps/s of the native VecEnv adapter and SubprocVecEnv (machine-dependent)",
        ),
        Block(
            "margins-pid-lr",
            render_margins_pid_lr,
            ("flexrocket design",),
            slow=True,
            cache="design",
            doc="pid_lr's worst margins with bending, from the design study's margins.csv",
        ),
        Block(
            "v1-calm",
            render_v1_calm,
            (V1_CALM,),
            slow=True,
            doc="FlexRocket-v1: pitch RMS and peak load of the PID and pid_lr in calm air",
        ),
        Block(
            "gradtune-gains",
            render_gradtune_gains,
            doc="the gradient-tuned gains and window costs, from the shipped pid_grad_*.yaml",
        ),
        Block(
            "gradtune-eval",
            render_gradtune_eval,
            tuple(GRADTUNE_EVAL),
            slow=True,
            doc="hand-tuned and gradient PID on 100 dispersed episodes, both modes",
        ),
        Block(
            "gradtune-margins",
            render_gradtune_margins,
            slow=True,
            doc="hand-tuned and gradient PID margins at t = 20 s, max-q, 50 s (margins_rows)",
        ),
        Block(
            "mc-wall",
            render_mc_wall,
            (MC_WALL,),
            measured=True,
            doc="Monte Carlo wall time of 1,000 PID flights (machine-dependent)",
        ),
    ]
}


# -- the fidelity terms' effect (docs/paper-notes.md), flown in-process (no CLI option for
# the env keywords): PID flights of FlexRocket-v1 and FlexRocket3D-v1 with each term on
FIDELITY_TERMS = {
    "both off": {"alpha_point": "gimbal", "axial_load_drag": False},
    "alpha at cp": {"alpha_point": "center_of_pressure", "axial_load_drag": False},
    "drag": {"alpha_point": "gimbal", "axial_load_drag": True},
    "both": {"alpha_point": "center_of_pressure", "axial_load_drag": True},
}
FIDELITY_FLIGHTS = (("off", 0), ("dispersed", 2), ("severe", 1))


class _StationPeak:
    """Peak |bending_moment_max_Nm| per rocket (the station moment of the v1 envs)."""

    def __init__(self, n: int) -> None:
        self.peak = np.zeros(n)

    def start(self, info: Any) -> None:
        """Nothing before the first step."""

    def step(self, k: int, info: Any, active: Any) -> None:
        v = np.abs(np.asarray(info["bending_moment_max_Nm"], dtype=np.float64))
        self.peak[active] = np.maximum(self.peak[active], v[active])

    def end(self, ended: Any, info: Any) -> None:
        """Nothing at the end."""


def _fly_pid(env_id: str, level: str, seed: int, n: int, terms: dict) -> dict[str, Any]:
    """Per-episode peaks of ``n`` PID episodes (seeds seed .. seed + n - 1) in the native
    vector env of ``env_id`` (sub-env i equals the single env seeded seed + i)."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401  (registers the envs)
    from agents.controllers.registry import make_controller
    from agents.rollout import EpisodeMetrics, rollout

    ctrl, kw, _ = make_controller("pid", {"dispersion": level, **terms}, env_id=env_id, n=n)
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    metrics, station = EpisodeMetrics(n), _StationPeak(n)
    rollout(venv, ctrl, seed, observers=[metrics, station])
    venv.close()
    return {
        "qalpha": metrics.max_qalpha_Pa_rad.copy(),
        "load": metrics.max_bending_load_frac.copy(),
        "moment": station.peak.copy(),
        "rms": metrics.pitch_rms_deg,
    }


_FIDELITY: dict[str, Any] = {}


def fidelity_planar() -> dict[tuple[str, str], dict[str, float]]:
    """(flight, terms) -> peaks of one PID episode of FlexRocket-v1 (cached per process)."""
    if "planar" not in _FIDELITY:
        _FIDELITY["planar"] = {
            (f"{lv}, seed {s}", name): {
                k: float(v[0])
                for k, v in _fly_pid("flexrocket/FlexRocket-v1", lv, s, 1, kw).items()
            }
            for lv, s in FIDELITY_FLIGHTS
            for name, kw in FIDELITY_TERMS.items()
        }
    return _FIDELITY["planar"]


def _pct_range(runs: dict, key: str, name: str, flights: Sequence[str]) -> tuple[float, float]:
    ch = [100 * (runs[f, name][key] / runs[f, "both off"][key] - 1) for f in flights]
    return min(ch), max(ch)


def render_fidelity_v1(dirs: list[Path], current: str) -> str:
    """docs/paper-notes.md: what each FlexRocket-v1 fidelity term changes in a PID flight."""
    runs = fidelity_planar()
    body = [
        [
            f,
            "both (v1)" if name == "both" else name,
            f"{r['qalpha']:.1f}",
            f"{r['load']:.4f}",
            f"{r['moment']:.0f}",
        ]
        for (f, name), r in runs.items()
    ]
    header = ["flight", "terms", "peak q alpha (Pa rad)", "peak `bending_load_frac`"]
    header += ["peak station moment (N m)"]
    flights = sorted(
        {f for f, _ in runs}, key=[f"{a}, seed {b}" for a, b in FIDELITY_FLIGHTS].index
    )
    qa = _pct_range(runs, "qalpha", "alpha at cp", flights)
    la = _pct_range(runs, "load", "alpha at cp", flights)
    ld = _pct_range(runs, "load", "drag", flights)
    qd = _pct_range(runs, "qalpha", "drag", flights)
    qd_max = max(abs(x) for x in qd)
    return f"""{_table(header, body)}

The alpha at the centre of pressure raises the peak q-alpha by {qa[0]:.1f}-{qa[1]:.1f} % and
the peak load by {la[0]:.1f}-{la[1]:.1f} %; the drag changes the peak load by {ld[0]:+.2f} % to
{ld[1]:+.2f} % and q-alpha by under {math.ceil(qd_max * 100) / 100:.2f} %."""


def render_fidelity_v1_summary(dirs: list[Path], current: str) -> str:
    """README: the same flights' effect in one sentence."""
    runs = fidelity_planar()
    flights = [f"{a}, seed {b}" for a, b in FIDELITY_FLIGHTS]
    qa = _pct_range(runs, "qalpha", "alpha at cp", flights)
    la = _pct_range(runs, "load", "alpha at cp", flights)
    md = _pct_range(runs, "moment", "drag", flights)
    top = max(abs(x) for k in ("qalpha", "load") for n in FIDELITY_TERMS if n != "both off"
              for x in _pct_range(runs, k, n, flights))  # fmt: skip
    return _wrap(f"""In a PID flight (three episodes, docs/paper-notes.md) they move the
peak q alpha and the peak load by under {math.ceil(top):.0f} %: alpha at the centre of
pressure raises them by {qa[0]:.1f}-{qa[1]:.1f} % and {la[0]:.1f}-{la[1]:.1f} %, the drag
moves the peak station moment by {md[0]:+.2f} to {md[1]:+.2f} %.""")


FIDELITY_3D_SEED, FIDELITY_3D_N = 100, 20


def fidelity_3d() -> dict[tuple[str, str], dict[str, Any]]:
    """(level, terms) -> per-episode peaks of 20 PID3D episodes of FlexRocket3D-v1 (seeds
    100-119) with each term (3-D v1 keywords; both on is FlexRocket3D-v2's default)."""
    if "3d" not in _FIDELITY:
        _FIDELITY["3d"] = {
            (lv, name): _fly_pid(
                "flexrocket/FlexRocket3D-v1", lv, FIDELITY_3D_SEED, FIDELITY_3D_N, kw
            )
            for lv in ("dispersed", "severe")
            for name, kw in FIDELITY_TERMS.items()
        }
    return _FIDELITY["3d"]


_NAMES_3D = {
    "both off": "3-D v1 (both off)",
    "alpha at cp": "alpha at cp",
    "drag": "drag at cp (not nose)",
    "both": "both (3-D v2)",
}


def _change_3d(runs: dict, level: str, name: str, key: str) -> Any:
    return 100 * (runs[level, name][key] / runs[level, "both off"][key] - 1)


def render_fidelity_3d(dirs: list[Path], current: str) -> str:
    """docs/paper-notes.md: the 3-D fidelity terms' change of the per-episode peaks."""
    runs = fidelity_3d()
    body = []
    for level in ("dispersed", "severe"):
        for name in FIDELITY_TERMS:
            r = runs[level, name]
            if name == "both off":
                cells = [
                    f"{r['load'].mean():.4f}",
                    f"{r['qalpha'].mean():.0f} Pa rad",
                    f"{r['rms'].mean():.4f} deg",
                ]
            else:
                cells = []
                for key in ("load", "qalpha"):
                    c = _change_3d(runs, level, name, key)
                    cells.append(f"{c.mean():+.2f} % ({c.min():+.2f} to {c.max():+.2f})")
                cells.append(f"{_change_3d(runs, level, name, 'rms').mean():+.2f} %")
            body.append([level, _NAMES_3D[name], *cells])
    return _table(["level", "terms", "peak load", "peak q alpha", "pitch RMS"], body)


def render_fidelity_3d_summary(dirs: list[Path], current: str) -> str:
    """README: the 3-D v2 terms' effect in one sentence (the same flights)."""
    runs = fidelity_3d()
    levels = ("dispersed", "severe")
    q = [_change_3d(runs, lv, "alpha at cp", "qalpha").mean() for lv in levels]
    ld = [_change_3d(runs, lv, "alpha at cp", "load").mean() for lv in levels]
    dr = max(abs(_change_3d(runs, lv, "drag", "load")).max() for lv in levels)
    return _wrap(f"""In a PID flight ({FIDELITY_3D_N} episodes per level,
docs/paper-notes.md) the cp air data raise the mean peak q-alpha by {min(q):.1f}-{max(q):.1f}
% and the mean peak load by {min(ld):.1f}-{max(ld):.1f} %; moving the drag from the nose to
x_cp changes the load by under {math.ceil(dr):.0f} %.""")


for _b in (
    Block("fidelity-v1", render_fidelity_v1, slow=True, doc="v1 fidelity terms, 3 PID flights"),
    Block(
        "fidelity-v1-summary",
        render_fidelity_v1_summary,
        slow=True,
        doc="the v1 fidelity terms' effect in one sentence (the same flights)",
    ),
    Block(
        "fidelity-3d",
        render_fidelity_3d,
        slow=True,
        doc="3-D fidelity terms, 20 PID3D episodes per level",
    ),
    Block(
        "fidelity-3d-summary",
        render_fidelity_3d_summary,
        slow=True,
        doc="the 3-D fidelity terms' effect in one sentence (the same flights)",
    ),
):
    BLOCKS[_b.name] = _b


# -- line coverage per module (docs/measurements/coverage.json, from tests/coverage_report.py)
COVERAGE = "python tests/coverage_report.py"


def _layer(module: str) -> str:
    parts = module.split("/")
    return "/".join(parts[:2]) if len(parts) > 2 else parts[0] + " (top level)"


def render_coverage(dirs: list[Path], current: str) -> str:
    """Overall and per-layer line coverage, the modules under 80 % with their reason, and
    the full per-module table (folded), from the committed measurement."""
    data = json.loads((MEASUREMENTS / "coverage.json").read_text())
    m, mods = data["machine"], data["modules"]
    layers: dict[str, list[int]] = {}
    for name, r in mods.items():
        acc = layers.setdefault(_layer(name), [0, 0])
        acc[0] += r["lines"]
        acc[1] += r["covered"]
    rows = [[f"`{k}`", f"{n:,}", f"{c:,}", f"{100 * c / n:.0f} %"] for k, (n, c) in layers.items()]
    low = sorted((r["percent"], k) for k, r in mods.items() if r["percent"] < 80)
    missing = [k for _, k in low if not mods[k].get("reason")]
    if missing and not data.get("note"):  # a complete measurement states every reason
        raise ValueError(f"coverage.json: modules under 80 % without a reason: {missing}")
    low_rows = [[f"`{k}`", f"{p:.0f} %", mods[k].get("reason", "")] for p, k in low]
    every = [
        [f"`{k}`", f"{r['lines']:,}", f"{r['percent']:.0f} %", r["measured"]]
        for k, r in sorted(mods.items())
    ]
    jit = sum(bool(r.get("numba")) for r in mods.values())
    note = f" **{data['note']}**" if data.get("note") else ""
    low_text = "No module under 80 %."
    if data.get("note"):
        low_text = (
            f"{len(low)} modules under 80 % in this partial measurement (table below); "
            "their reasons are not established."
        )
    elif low:
        low_text = f"{len(low)} modules under 80 %, each with its reason:\n\n" + _table(
            ["module", "line coverage", "why"], low_rows
        )
    return f"""Line coverage {data["percent"]:.1f} % ({data["covered"]:,} of {data["lines"]:,} lines
of `flexrocket_env` and `agents`; `{COVERAGE}`, {m["cores"]} x {m["cpu"]}, coverage
{m["coverage"]}, {data["date"]}). A module's figure is the union of the lines executed by
`{data["runs"]["suite"]}` and by {len(data["kernel_tests"])} kernel unit tests run with
`NUMBA_DISABLE_JIT=1` (`KERNEL_TESTS` in `tests/coverage_report.py`), which trace the bodies
of the {jit} numba-compiled modules that coverage cannot see with the JIT on.{note}

{_table(["layer", "lines", "covered", "line coverage"], rows)}

{low_text}

<details><summary>every module ({len(mods)})</summary>

{_table(["module", "lines", "line coverage", "measured by"], every)}

</details>"""


BLOCKS["coverage"] = Block(
    "coverage", render_coverage, doc="line coverage per module, from docs/measurements"
)


# -- learners side by side (docs/measurements/learners.json, from agents/learner_benchmark.py)
# (s25-learn's hunk: self-contained; the measurement is written by the command below)
_LEARNER_NAMES = {"sbx": "SBX PPO (JAX, 1 thread)", "sb3": "SB3 PPO (torch, 1 thread)"}


def render_learners(dirs: list[Path], current: str) -> str:
    """The learner table (env steps/s end to end and per CPU-second, wall, load, the final
    model against the PID on unseen dispersed episodes) from the committed measurement."""
    data = json.loads((MEASUREMENTS / "learners.json").read_text())
    ev, rc, m = data["evaluation"], data["recipe"], data["machine"]
    rows = []
    for r in data["learners"]:
        tp, e = r["throughput"], r["evaluation"]
        rows.append(
            [
                _LEARNER_NAMES.get(r["learner"], r["learner"]),
                f"{tp['env_steps_per_s']:,.0f}",
                f"{tp['env_steps_per_cpu_s']:,.0f}",
                f"{tp['env_steps']:,} in {tp['wall_s']:.0f} s ({tp['cpu_s']:.0f} CPU-s)",
                f"{r['train_call_s']:.0f} s",
                f"{tp['load_average_1min_start']:.1f}-{tp['load_average_1min']:.1f}",
                f"{e['success_rate'] * e['episodes']:.0f} / {e['episodes']}, "
                f"{e['pitch_rms_deg']:.3f} deg, {e['mean_bending_frac']:.3f}",
            ]
        )
    p = ev["pid"]
    pid = f"{p['success_rate'] * p['episodes']:.0f} / {p['episodes']}, "
    pid += f"{p['pitch_rms_deg']:.3f} deg, {p['mean_bending_frac']:.3f}"
    rows.append(["PID (reference)", *[""] * 5, pid])
    head = [
        "learner",
        "env steps/s",
        "per CPU-second",
        "learn loop (rollouts, updates, evaluations)",
        "whole run",
        "load (1 min, start-end)",
        f"{ev['episodes']} unseen dispersed episodes (seeds {ev['seed']:,}+): success, pitch "
        "RMS, mean peak root moment / limit",
    ]
    layout = (
        f"{rc['n_envs']} envs x {rc['n_steps']} steps, minibatch {rc['batch_size']}, "
        f"{rc['n_epochs']} epochs, learning rate {rc['learning_rate']:g}"
    )
    vers = ", ".join(f"{k} {v}" for k, v in data["versions"].items())
    return f"""{_table(head, rows)}

(`{rc["file"]}`: {layout}; {rc["n_timesteps"]:,} env steps per learner, seed 0; measured by
`{data["command"]}` on {m["cores"]} x {m["cpu"]} (the load is in the table), {data["date"]};
{vers}.)"""


BLOCKS["learners"] = Block(
    "learners", render_learners, doc="learners on the throughput recipe, from docs/measurements"
)


# -- the command ----------------------------------------------------------------------------
def _keyed(path: Path) -> dict[tuple[str, int], Region]:
    """The regions of ``path`` by (block name, occurrence): a key that survives edits of the
    file above a block while a slow generation runs (line numbers do not)."""
    seen: dict[str, int] = {}
    out = {}
    for r in regions(path):
        k = seen.get(r.name, 0)
        seen[r.name] = k + 1
        out[r.name, k] = r
    return out


def rewrite(path: Path, new: dict[tuple[str, int], str]) -> None:
    """Replace the bodies of the regions (by :func:`_keyed` key), reading the file afresh."""
    lines = path.read_text().splitlines()
    spans = _keyed(path)
    out, i = [], 0
    for key in sorted(new, key=lambda k: spans[k].start):
        r = spans[key]
        out += lines[i : r.start + 1] + new[key].splitlines()
        i = r.end
    out += lines[i:]
    tmp = path.with_suffix(".tmp")
    tmp.write_text("\n".join(out) + "\n")
    tmp.replace(path)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("names", nargs="*", help=f"blocks to regenerate (default all: {list(BLOCKS)})")
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 on a difference")
    ap.add_argument("--refresh", action="store_true", help="rerun the commands even if cached")
    ap.add_argument("--fast", action="store_true", help="only the blocks that are not slow")
    ap.add_argument("--list", action="store_true", help="list the blocks and their commands")
    a = ap.parse_args(argv)
    unknown = sorted(set(a.names) - set(BLOCKS))
    if unknown:
        ap.error(f"unknown block {unknown[0]!r}; choose from {sorted(BLOCKS)}")
    found = all_regions()
    keys = {(r.path, r.start): k for p in DOCS for k, r in _keyed(p).items()}
    for r in found:
        if r.name not in BLOCKS:
            print(f"{r.path.name}:{r.start + 1}: unknown block {r.name!r}", file=sys.stderr)
            return 2
    if a.list:
        for b in BLOCKS.values():
            where = [f"{r.path.name}:{r.start + 1}" for r in found if r.name == b.name]
            print(f"{b.name}{' (slow)' if b.slow else ''}: {b.doc}; in {', '.join(where) or '-'}")
            for c in b.commands:
                print(f"    {c}")
        return 0
    todo = [r for r in found if (not a.names or r.name in a.names)]
    todo = [r for r in todo if not (a.fast and BLOCKS[r.name].slow)]
    changed: dict[Path, dict[tuple[str, int], str]] = {}
    status = 0
    refreshed: set[str] = set()  # measurements shared by blocks are taken once per run
    for r in todo:
        b = BLOCKS[r.name]
        key = b.measurement or b.name
        dirs = inputs(b, refresh=a.refresh and key not in refreshed)
        refreshed.add(key)
        fresh = generate(b, r.text, dirs)
        same = flat(fresh) == flat(r.text)
        print(f"{r.path.name}:{r.start + 1}: {r.name}: {'unchanged' if same else 'DIFFERS'}")
        if not same:
            status = 1
            changed.setdefault(r.path, {})[keys[r.path, r.start]] = fresh
    if not a.check:
        for path, new in changed.items():
            rewrite(path, new)
            print(f"rewrote {len(new)} block(s) of {path.name}")
        return 0
    return status


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
