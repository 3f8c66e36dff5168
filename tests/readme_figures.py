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
        d = cache / block.name / str(k)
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
    cpu = ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {
        "cpu": cpu or platform.processor() or platform.machine(),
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
{worst:.1f} %)."""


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
    qm = [change("mean_qalpha_Pa_rad", lv) for lv in levels]
    qx = [change("max_qalpha_Pa_rad", lv) for lv in levels]
    lm = [change("mean_bending_frac", lv) for lv in levels]
    lx = [change("max_bending_frac", lv) for lv in levels]
    rms = [f"{by[lv, 'pid_lr']['pitch_rms_deg'] - by[lv, 'pid']['pitch_rms_deg']:+.2f} deg"
           for lv in levels]  # fmt: skip
    return f"""{_table(header, body)}

Against the plain PID, `pid_lr` changes the mean peak q alpha by {qm[0]} (dispersed) and
{qm[1]} (severe) and the largest by {qx[0]} and {qx[1]}; the mean peak load by {lm[0]} and
{lm[1]} and the largest by {lx[0]} and {lx[1]}; the pitch RMS by {rms[0]} and {rms[1]}."""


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
    "--episodes 20 --seed 20000000 --dispersion dispersed"
)
STANDALONE_REF = (
    "flexrocket evaluate --controller pid agents/pretrained/flexrocket_v0_torque.zip "
    "--episodes 100 --seed 20000000 --dispersion dispersed"
)


def render_standalone(dirs: list[Path], current: str) -> str:
    """The stand-alone policy against the PID and its teacher on unseen dispersed seeds."""
    (sa,) = summary(dirs[0] / "summary.csv")
    pid, teacher = summary(dirs[1] / "summary.csv")
    cap = 1.1 * pid["mean_bending_frac"]
    above = "above" if teacher["mean_bending_frac"] > cap else "within"
    n = int(sa["episodes"])
    return _wrap(f"""On {n} unseen dispersed episodes (seeds from 20,000,000, the first command):
{burnouts(sa)} burnouts, pitch RMS {sa["pitch_rms_deg"]:.3f} deg, mean peak root moment
{sa["mean_bending_frac"]:.3f} of the limit, against the PID's {burnouts(pid)},
{pid["pitch_rms_deg"]:.3f} deg and {pid["mean_bending_frac"]:.3f} and the teacher's (the shipped
residual policy) {burnouts(teacher)}, {teacher["pitch_rms_deg"]:.3f} deg and
{teacher["mean_bending_frac"]:.3f} on {int(pid["episodes"])} episodes of the same seeds (the
second command); the teacher is {above} the issue's 1.1 x PID cap on that load ({cap:.3f}).""")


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
    """The figures of ``flexrocket bench``'s printed table (cli/bench.py)."""
    got: dict[str, Any] = {"vector": {}, "vector3d": {}, "kernel_us": {}, "flights": {}}

    def one(pattern: str) -> re.Match:
        m = re.search(pattern, out, flags=re.M)
        if not m:
            raise ValueError(f"flexrocket bench output: no line matching {pattern!r}")
        return m

    got["single"] = _rate(one(r"^\s+FlexRocket-v0\s+([\d,]+)$").group(1))
    got["cartpole"] = _rate(one(r"^\s+CartPole-v1\s+([\d,]+)$").group(1))
    for m in re.finditer(r"^\s+(\d+)\s+([\d,]+)\s+([\d,]+)\s+[\d.]+", out, flags=re.M):
        got["vector"][int(m.group(1))] = _rate(m.group(2))
    got["single3d"] = _rate(one(r"^\s+single env\s+([\d,]+)").group(1))
    for m in re.finditer(r"^\s+vector N=(\d+)\s+([\d,]+)", out, flags=re.M):
        got["vector3d"][int(m.group(1))] = _rate(m.group(2))
    for m in re.finditer(r"^\s+(planar|3-D)\s+([\d.]+) us$", out, flags=re.M):
        got["kernel_us"][m.group(1)] = float(m.group(2))
    pat = r"^\s+(\S+)\s+(\S+)\s+wall\s+([\d.]+) s\s+([\d.]+) x real time"
    for m in re.finditer(pat, out, flags=re.M):
        got["flights"][m.group(1), m.group(2)] = (float(m.group(3)), float(m.group(4)))
    return got


def _flight(b: dict, vehicle: str) -> tuple[float, float]:
    for (name, _integ), v in b["flights"].items():
        if name == vehicle:
            return v
    raise ValueError(f"flexrocket bench output: no flight of {vehicle}")


def render_bench(dirs: list[Path], current: str) -> str:
    """The planar env's bench sentence."""
    data, when = _measured(dirs[0])
    b = parse_bench(data["runs"][0]["stdout"])
    v = b["vector"]
    big = max(v)
    wall, x = _flight(b, "paper_high_flex")
    return f"""`flexrocket bench` measures both next to CartPole; one run {when}: the wrapped
single env {_k(b["single"])} env-steps/s ({b["single"] / b["cartpole"]:.2f} x CartPole-v1), the
vector env {_k(v[1024])} env-steps/s at N = 1024 and {_k(v[big])} at N = {big}; a 70 s flight
of `paper_high_flex` takes {wall:.3f} s with RK4 ({x:.0f} x real time)."""


def render_bench_3d(dirs: list[Path], current: str) -> str:
    """The 3-D env's bench sentences (the same ``flexrocket bench`` run)."""
    data, when = _measured(dirs[0])
    b = parse_bench(data["runs"][0]["stdout"])
    v3, v = b["vector3d"], b["vector"]
    n_small = 64 if 64 in v3 else min(v3)
    n_big = max(v3)
    wall, x = _flight(b, "paper_high_flex_3d")
    k = b["kernel_us"]
    return f"""`flexrocket bench` measures the 3-D env beside the planar one, in the same run
{when}: the wrapped single env {_k(b["single3d"])} env-steps/s ({b["single3d"] / b["cartpole"]:.2f}
x CartPole-v1, against {b["single"] / b["cartpole"]:.2f} for the planar env), the native vector
env {_k(v3[n_small])} env-steps/s at N = {n_small} and {_k(v3[n_big])} at N = {n_big} (the
planar: {_k(v[n_small])} and {_k(v[n_big])}). A step is 4 RK4 steps of the 3-D order-n kernel
({k["3-D"]:.2f} us per evaluation, against {k["planar"]:.2f} us for the planar one) plus the
modal-table interpolation and the sensors. The offline `simulate3d` (70 s of
`paper_high_flex_3d`, FE modal data re-summed at every stage time in Python) takes {wall:.0f}
s, {x:.1f} x real time: it is the verification path, not the fast one."""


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
    return textwrap.fill(" ".join(text.split()), 95)


MC_WALL = "flexrocket montecarlo --controller pid --runs 1000 --seed 0 --out mc-timing"


def render_mc_wall(dirs: list[Path], current: str) -> str:
    data, when = _measured(dirs[0])
    run = data["runs"][0]
    m = re.search(r"flew (\d+) runs in ([\d.]+) s \(([\d.]+) runs/s\)", run["stdout"])
    if not m:
        raise ValueError("montecarlo output: no 'flew N runs in S s (R runs/s)' line")
    n, sec, rate = int(m.group(1)), float(m.group(2)), float(m.group(3))
    return f"""{n:,} PID flights of the default env (3,500 steps each) took {sec:.1f} s
({rate:.0f} runs/s; `{MC_WALL}`, {when})."""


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
            "mc-wall",
            render_mc_wall,
            (MC_WALL,),
            measured=True,
            doc="Monte Carlo wall time of 1,000 PID flights (machine-dependent)",
        ),
    ]
}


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
`{data["command"]}` on {m["cores"]} x {m["cpu"]} shared with other jobs, {data["date"]};
{vers}.)"""


BLOCKS["learners"] = Block(
    "learners", render_learners, doc="learners on the throughput recipe, from docs/measurements"
)


# -- the command ----------------------------------------------------------------------------
def rewrite(path: Path, new: dict[int, str]) -> None:
    """Replace the bodies of the regions starting at the given marker lines."""
    lines = path.read_text().splitlines()
    spans = {r.start: r for r in regions(path)}
    out, i = [], 0
    for start in sorted(new):
        r = spans[start]
        out += lines[i : r.start + 1] + new[start].splitlines()
        i = r.end
    out += lines[i:]
    path.write_text("\n".join(out) + "\n")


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
    changed: dict[Path, dict[int, str]] = {}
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
            changed.setdefault(r.path, {})[r.start] = fresh
    if not a.check:
        for path, new in changed.items():
            rewrite(path, new)
            print(f"rewrote {len(new)} block(s) of {path.name}")
        return 0
    return status


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
