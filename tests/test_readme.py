"""Every example of README.md and docs/*.md runs as written, so none can go stale silently.

What is collected (:func:`collect`):

* every fenced ``python`` block: run as a script in a temporary directory; a comment line
  ``# -> TEXT`` below a ``print`` says what it prints, and the test checks that line;
* every ``flexrocket ...`` command line, in fenced ``bash`` blocks (one block is one session:
  its lines run in order in one temporary directory, so ``--resume`` finds the run it resumes)
  and in inline code spans (each its own session).  Every option of every command must appear
  in ``flexrocket SUBCOMMAND --help``.  Commands with placeholders (``MODEL.zip``,
  ``tcp://HOST:8786``) and bare names (``flexrocket bench``) are checked that way only; the
  others run with the small budgets of :data:`BUDGETS` (the same options, fewer episodes, runs
  or steps), so the command as written is what is exercised;
* any other line of a bash block must be covered by a marker on the line above the block:
  ``<!-- readme-test: skip: REASON -->`` (not run; its flexrocket commands are still
  help-checked) or ``<!-- readme-test: slow: REASON -->`` (run only with ``-m slow``).

Relative paths in the examples are those of a checkout (``agents/pretrained/...``): the
temporary directory gets a link to ``agents/pretrained`` and a copy of ``docs/images``.

Figures the README quotes are checked against the files their command writes
(:data:`FIGURES`), and the committed README images against a fresh ``flexrocket reproduce``.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import readme_figures

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BIN = Path(sys.executable).parent

_FENCE = re.compile(r"^```(\w*)\s*$")
_MARKER = re.compile(r"^<!--\s*readme-test:\s*(skip|slow):\s*(.+?)\s*-->\s*$")
_SPAN = re.compile(r"`([^`]+)`")
#: a placeholder word: MODEL.zip, FILE.yaml, RUN, N, DIR, PATH_TO_X, tcp://HOST:8786
_PLACEHOLDER = re.compile(r"(?<![\w.-])(?:[A-Z][A-Z_]*[A-Z]|N|S|K|B)(?![a-z])")

#: small budgets, per subcommand: option -> value (replaced if given, appended if not); a
#: value of None adds the flag.  Training gets tiny rollouts (and the algorithm's fast
#: hyperparameters, appended after the README's own); campaigns 50 runs; evaluation 1 episode;
#: gradient tuning 2 episodes and one step; a video 20 steps.
BUDGETS: dict[str, dict[str, str | None]] = {
    "evaluate": {"--episodes": "1", "--quiet": None},
    "montecarlo": {"--runs": "50", "--batch-size": "25", "--quiet": None},
    "montecarlo --replay": {},
    "design": {"--times": "3"},
    "bench": {"--quick": None},
    "video": {"--max-steps": "20"},
    # 2 episodes, 1 Adam step over a 0.5 s window (the README's runs: 16 x 6 x 2 s, 15-20 min);
    # no margins.md (28 python-control margin evaluations, half of a small run: the table is
    # the README's gradtune-margins block, checked in the slow suite)
    "tune": {"--episodes": "2", "--iterations": "1", "--window": "0.5", "--no-margins": None},
    "train": {"--timesteps": "1000", "--n-envs": "2", "--no-progress-bar": None},
    "train --resume": {"--timesteps": "2000", "--no-progress-bar": None},
}
TRAIN_FAST = {
    "ppo": [
        "n_steps=250",
        "batch_size=250",
        "n_epochs=1",
        "eval_freq=1000",
        "n_eval_episodes=1",
        "checkpoint_freq=500",
        "policy_kwargs.net_arch=[16,16]",
    ],
    "sac": [
        "learning_starts=400",
        "batch_size=64",
        "buffer_size=20000",
        "eval_freq=1000",
        "n_eval_episodes=1",
        "checkpoint_freq=1000",
        "policy_kwargs.net_arch=[16,16]",
    ],
}
#: sessions that train, fly a campaign, run the reproduction or the design study (which
#: designs the LQR at every scheduled time whatever --times is): 20 s to a minute or two each
#: (the reproduction runs once in the default suite, for the figure and image checks)
SLOW_SUBCOMMANDS = {"train", "montecarlo", "reproduce", "design"}


@dataclass
class Example:
    """One fenced block or inline command of a document."""

    doc: str
    line: int
    kind: str  # "python", "bash" or "inline"
    text: str
    marker: tuple[str, str] | None = None
    #: shell segments in order (``a && b`` is two), each (is a flexrocket command, text)
    segments: list[tuple[bool, str]] = field(default_factory=list)

    @property
    def commands(self) -> list[str]:
        return [t for ok, t in self.segments if ok]

    @property
    def others(self) -> list[str]:
        return [t for ok, t in self.segments if not ok]

    @property
    def id(self) -> str:
        return f"{self.doc}:{self.line}:{self.kind}"


def _shell_lines(text: str) -> list[str]:
    """Command lines of a bash block: continuations joined, comments dropped."""
    out, cur = [], ""
    for raw in text.splitlines():
        line = raw.rstrip()
        if line.endswith("\\"):
            cur += line[:-1] + " "
            continue
        line = cur + line
        cur = ""
        line = re.sub(r"\s+#.*$", "", line).strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


def collect(path: Path) -> list[Example]:
    """Fenced python/bash blocks and inline ``flexrocket ...`` spans of a Markdown file."""
    lines = path.read_text().splitlines()
    name = str(path.relative_to(ROOT))
    found: list[Example] = []
    prose: list[tuple[int, str]] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            prose.append((i + 1, lines[i]))
            i += 1
            continue
        lang, start = m.group(1), i
        j = i + 1
        while not lines[j].startswith("```"):
            j += 1
        body = "\n".join(lines[i + 1 : j])
        k = start - 1
        while k >= 0 and not lines[k].strip():
            k -= 1
        mk = _MARKER.match(lines[k]) if k >= 0 else None
        ex = Example(name, start + 1, lang, body, (mk.group(1), mk.group(2)) if mk else None)
        if lang == "bash":
            ex.segments = [_classify(seg) for c in _shell_lines(body) for seg in _segments(c)]
        if lang in ("python", "bash"):
            found.append(ex)
        i = j + 1
    # inline spans may wrap over lines: join each paragraph
    para: list[tuple[int, str]] = []
    for n, text in [*prose, (0, "")]:
        if text.strip():
            para.append((n, text))
            continue
        if para:
            joined = " ".join(t for _, t in para)
            for sm in _SPAN.finditer(joined):
                span = " ".join(sm.group(1).split())
                # a command, not prose about commands (`flexrocket ...`)
                if re.match(r"flexrocket [a-z]", span) or re.fullmatch(r"flexrocket(-\w+)?", span):
                    line = para[0][0]  # the paragraph's first line
                    segs = [_classify(seg) for seg in _segments(span)]
                    found.append(Example(name, line, "inline", span, segments=segs))
        para = []
    return found


def _segments(command: str) -> list[str]:
    """The simple commands of a shell line (``a && b``)."""
    return [s.strip() for s in re.split(r"&&|;|\|\|?", command) if s.strip()]


def _classify(segment: str) -> tuple[bool, str]:
    """(True, command) for ``flexrocket ...`` (also as ``.venv/bin/flexrocket ...``)."""
    seg = re.sub(r"^(\.venv/bin/)(?=flexrocket)", "", segment)
    return seg.startswith("flexrocket"), seg


EXAMPLES = [ex for doc in DOCS for ex in collect(doc)]


def _subcommand(argv: list[str]) -> str | None:
    if argv[0].startswith("flexrocket-"):  # flexrocket-train is flexrocket train
        return argv[0][len("flexrocket-") :]
    return argv[1] if len(argv) > 1 and not argv[1].startswith("-") else None


def is_reference(command: str) -> bool:
    """A bare name or a command with placeholders: checked against --help, not run."""
    return len(shlex.split(command)) <= 2 or bool(_PLACEHOLDER.search(command))


def shrink(command: str) -> str:
    """A flexrocket command with the small budgets of :data:`BUDGETS` (same options else)."""
    argv = shlex.split(command)
    sub = _subcommand(argv)
    key = sub
    for flag in ("--resume", "--replay"):
        if f"{sub} {flag}" in BUDGETS and flag in argv:
            key = f"{sub} {flag}"
    for opt, val in BUDGETS.get(key or "", {}).items():
        if opt in argv:
            if val is not None:
                argv[argv.index(opt) + 1] = val
        else:
            argv += [opt] if val is None else [opt, val]
    if key == "train" and "--algo" in argv:
        argv += ["--hyperparams", *TRAIN_FAST[argv[argv.index("--algo") + 1]]]
    return shlex.join(argv)


@cache
def help_text(sub: str | None) -> str:
    argv = [str(BIN / "flexrocket"), *([sub] if sub else []), "--help"]
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, f"{' '.join(argv)}: {r.stderr}"
    return r.stdout


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _workdir(tmp_path: Path) -> Path:
    (tmp_path / "agents").mkdir()
    (tmp_path / "agents" / "pretrained").symlink_to(ROOT / "agents" / "pretrained")
    (tmp_path / "docs" / "images").mkdir(parents=True)
    for f in (ROOT / "docs" / "images").iterdir():  # refreshed by reproduce --images
        (tmp_path / "docs" / "images" / f.name).write_bytes(f.read_bytes())
    return tmp_path


def run_shell(command: str, cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    r = subprocess.run(
        ["bash", "-c", f"set -e -o pipefail; {command}"],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )
    assert r.returncode == 0, (
        f"{command}\nexit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    )
    return r


def _is_slow(ex: Example) -> bool:
    if ex.marker and ex.marker[0] == "slow":
        return True
    subs = {_subcommand(shlex.split(c)) for c in ex.commands if not is_reference(c)}
    return bool(subs & SLOW_SUBCOMMANDS)


def _params(kind: str):
    out = []
    for ex in EXAMPLES:
        if kind == "python" and ex.kind != "python":
            continue
        if kind == "shell" and (ex.kind == "python" or not ex.segments):
            continue
        if kind == "shell" and not ex.others and all(is_reference(c) for c in ex.commands):
            continue  # placeholders or bare names only: test_command_options_exist
        marks = [pytest.mark.slow] if _is_slow(ex) else []
        out.append(pytest.param(ex, id=ex.id, marks=marks))
    return out


# -- the collection itself ------------------------------------------------------------------
def test_collection_finds_the_examples():
    """The parser sees what a reader sees (a broken fence would silently drop examples)."""
    readme = [ex for ex in EXAMPLES if ex.doc == "README.md"]
    assert sum(ex.kind == "python" for ex in readme) >= 5
    assert sum(ex.kind == "bash" for ex in readme) >= 7
    inline = [ex.text for ex in readme if ex.kind == "inline"]
    assert any(t.startswith("flexrocket evaluate --controller pid lqr zero") for t in inline)
    assert any("--action-mode angle" in t and "FlexRocket3D" in t for t in inline)
    # every other line of a bash block is accounted for by a marker (inline ones run)
    for ex in EXAMPLES:
        if ex.kind == "bash" and ex.others:
            assert ex.marker, f"{ex.id}: {ex.others[0]!r} is neither flexrocket nor marked"


def test_shrink_keeps_the_options_and_lowers_the_budget():
    c = shrink("flexrocket evaluate --controller pid lqr --episodes 100 --dispersion dispersed")
    assert shlex.split(c)[:5] == ["flexrocket", "evaluate", "--controller", "pid", "lqr"]
    assert "--episodes 1 " in c and "--dispersion dispersed" in c
    c = shrink("flexrocket train --algo sac --env-kwargs dispersion=off --timesteps 200000")
    assert "--env-kwargs dispersion=off --timesteps 1000" in c and "learning_starts=400" in c
    c = shrink("flexrocket tune --action-mode angle --episodes 16 --iterations 6 --out r")
    assert c.endswith("--episodes 2 --iterations 1 --out r --window 0.5 --no-margins")
    assert is_reference("flexrocket evaluate --controller MODEL.zip")
    assert is_reference("flexrocket bench")
    assert not is_reference("flexrocket modes --vehicle paper_high_flex --t 30 --json")


# -- every command's options exist ----------------------------------------------------------
_ALL_COMMANDS = sorted({c for ex in EXAMPLES for c in ex.commands})


@pytest.mark.parametrize("command", _ALL_COMMANDS)
def test_command_options_exist(command):
    argv = shlex.split(command)
    sub = _subcommand(argv)
    if argv[0] == "flexrocket" and sub is not None:
        assert re.search(rf"\b{sub}\b", help_text(None)), f"{command}: no subcommand {sub}"
    text = help_text(sub) if argv[0] == "flexrocket" else _script_help(argv[0])
    for opt in (a.split("=")[0] for a in argv if a.startswith("--")):
        assert re.search(rf"(?<![\w-]){re.escape(opt)}(?![\w-])", text), (
            f"{command}: {opt} is not an option of {argv[0]} {sub or ''}"
        )


@cache
def _script_help(name: str) -> str:
    r = subprocess.run(
        [str(BIN / name), "--help"], capture_output=True, text=True, timeout=120, check=False
    )
    assert r.returncode == 0, f"{name} --help: {r.stderr}"
    return r.stdout


# -- python blocks --------------------------------------------------------------------------
@pytest.mark.parametrize("ex", _params("python"))
def test_python_block_runs(ex, tmp_path):
    if ex.marker and ex.marker[0] == "skip":
        pytest.skip(ex.marker[1])
    work = _workdir(tmp_path)
    script = tmp_path.parent / f"{tmp_path.name}_example.py"
    script.write_text(ex.text + "\n")
    r = subprocess.run(
        [sys.executable, str(script)],
        cwd=work,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert r.returncode == 0, f"{ex.id}\n{r.stderr[-4000:]}"
    printed = r.stdout.splitlines()
    for want in re.findall(r"^# -> (.*)$", ex.text, flags=re.M):
        assert want in printed, f"{ex.id}: expected the line {want!r}, printed:\n{r.stdout}"


# -- command sessions -----------------------------------------------------------------------
@pytest.mark.parametrize("ex", _params("shell"))
def test_commands_run(ex, tmp_path):
    """The session's lines in order; a skip marker leaves out the non-flexrocket ones."""
    skip_others = ex.marker is not None and ex.marker[0] == "skip"
    todo = [
        shrink(t) if ok else t
        for ok, t in ex.segments
        if (ok and not is_reference(t)) or (not ok and not skip_others)
    ]
    if not todo:
        pytest.skip(ex.marker[1])
    work = _workdir(tmp_path)
    for command in todo:
        run_shell(command, work)


# -- quoted figures -------------------------------------------------------------------------
README = (ROOT / "README.md").read_text()
_README_FLAT = " ".join(README.split())


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory) -> Path:
    """``flexrocket reproduce --out results/paper --force --images docs/images``, the README's
    refresh command, in a work folder whose ``docs/images`` holds the committed copies."""
    work = _workdir(tmp_path_factory.mktemp("paper"))
    run_shell("flexrocket reproduce --out results/paper --force --images docs/images --quiet", work)
    return work / "results" / "paper"


def test_images_option_refreshes_the_copies(paper_run):
    """Every figure copy of the work folder's docs/images is now the run's (PNG and JSON)."""
    images = paper_run.parents[1] / "docs" / "images"
    names = sorted(p.name for p in images.iterdir())
    assert names == sorted(p.name for p in (ROOT / "docs" / "images").iterdir())
    for name in names:
        assert (images / name).read_bytes() == (paper_run / name).read_bytes(), name


@pytest.mark.parametrize(
    "make, argv, match",
    [
        (None, ["--images", "nowhere", "--force"], "--images: nowhere is not a directory"),
        ("empty", ["--images", "{d}", "--force"], "holds none of the figures"),
        ("fig", ["--images", "{d}"], "would overwrite .*fig5_pitch.png and others; add --force"),
    ],
)
def test_images_option_is_checked_before_work(tmp_path, capsys, make, argv, match):
    from flexrocket_env.cli.reproduce import main

    d = tmp_path / "images"
    if make:
        d.mkdir()
    if make == "fig":
        (d / "fig5_pitch.png").write_bytes(b"old")
    out = tmp_path / "out"
    assert main(["--out", str(out), *[a.format(d=d) for a in argv]]) == 2
    err = capsys.readouterr().err
    assert re.search(match, err) and len(err.strip().splitlines()) == 1, err
    assert not out.exists()  # nothing was run or written
    if make == "fig":
        assert (d / "fig5_pitch.png").read_bytes() == b"old"


def _flat(text: str) -> str:
    return " ".join(text.split())


def _png(path: Path) -> np.ndarray:
    from matplotlib import image

    return np.asarray(image.imread(path), dtype=np.float64)


_IMAGES = sorted(p.name for p in (ROOT / "docs" / "images").glob("fig*.png"))


def _same_data(a, b, where: str = "") -> list[str]:
    """Differences between two figure-data sidecars: numbers to 1e-6 relative (plus 1e-9 of
    the value's scale), strings and counts exactly."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return [f"{where}: keys {sorted(set(a) ^ set(b))}"]
        return [d for k in a if k != "matplotlib" for d in _same_data(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} != {len(b)} entries"]
        if a and all(isinstance(v, float | int) or v is None for v in a + b):
            x = np.array(a, dtype=float)
            y = np.array(b, dtype=float)
            scale = np.nanmax(np.abs(np.concatenate([x, y]))) if np.isfinite(x).any() else 0.0
            ok = np.isclose(x, y, rtol=1e-6, atol=1e-9 * scale + 1e-300, equal_nan=True)
            bad = np.flatnonzero(~ok)
            return [f"{where}[{bad[0]}]: {x[bad[0]]} != {y[bad[0]]}"] if bad.size else []
        return [d for k, (u, v) in enumerate(zip(a, b)) for d in _same_data(u, v, f"{where}[{k}]")]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def test_same_data_sees_a_moved_marker():
    a = {"axes": [{"lines": [{"label": "burnout", "x": [70.0, 70.0], "n": 2}]}]}
    b = {"axes": [{"lines": [{"label": "burnout", "x": [70.0, 69.99], "n": 2}]}]}
    assert _same_data(a, a) == []
    assert _same_data(a, b) == [".axes[0].lines[0].x[1]: 70.0 != 69.99"]


@pytest.mark.parametrize("name", _IMAGES)
def test_readme_images_match_a_fresh_run(paper_run, name):
    """docs/images/ holds copies of ``flexrocket reproduce``'s figures, refreshed by
    ``flexrocket reproduce --out results/paper --force --images docs/images``.

    The check that does not depend on the plotting library is on the data each figure draws:
    the sidecar ``figN_*.json`` (every line's samples, extremes and count, the labels, limits
    and texts, read back from the matplotlib figure) equals a fresh run's.  PNG bytes are not
    stable across matplotlib or FreeType versions (text rasterisation, anti-aliasing), so the
    pixels are compared too only when the sidecar was written by the same matplotlib as this
    run's: then Agg output is deterministic and at most 1e-5 of the pixels may differ."""
    import json

    import matplotlib

    assert f"docs/images/{name}" in README
    side = name.replace(".png", ".json")
    committed = json.loads((ROOT / "docs" / "images" / side).read_text())
    fresh = json.loads((paper_run / side).read_text())
    bad = _same_data(committed, fresh)
    assert not bad, f"{name}: stale (refresh with --images docs/images): " + "; ".join(bad[:5])
    if committed["matplotlib"] != matplotlib.__version__:
        pytest.skip(f"pixels: sidecar from matplotlib {committed['matplotlib']}")
    img, new = _png(ROOT / "docs" / "images" / name), _png(paper_run / name)
    assert img.shape == new.shape, f"{name}: {img.shape} != {new.shape}"
    diff = np.abs(img - new).max(axis=-1)
    assert np.mean(diff > 0.05) <= 1e-5, f"{name}: {np.mean(diff > 0.05):.2%} of pixels differ"


# -- figure blocks: generated by tests/readme_figures.py, never typed ------------------------
_REGIONS = readme_figures.all_regions()


def test_figure_blocks_are_found():
    """Every block name is known, and the figures this README quotes are all in blocks."""
    names = [r.name for r in _REGIONS]
    assert set(names) <= set(readme_figures.BLOCKS), sorted(set(names) - set(readme_figures.BLOCKS))
    want = {"reproduction", "linear-poles", "design", "eval-planar", "eval-3d", "eval-v1"}
    want |= {"margins-3d", "render-times", "eval-3d-v1", "identify", "standalone"}
    want |= {"bench", "bench-3d", "mc-wall", "reproduce-time", "video-times", "vec-adapter"}
    want |= {"margins-pid-lr", "v1-calm", "gradtune-gains", "gradtune-eval", "gradtune-margins"}
    assert want <= set(names), sorted(want - set(names))
    for r in _REGIONS:
        block = readme_figures.BLOCKS[r.name]
        missing = readme_figures.check_commands_quoted(block, r.path.read_text())
        assert not missing, f"{r.path.name}: block {r.name}: command not quoted: {missing}"


@pytest.mark.parametrize(
    "name", sorted({r.name for r in _REGIONS if readme_figures.BLOCKS[r.name].measured})
)
def test_measurement_files_say_what_ran_where_and_when(name):
    """A timing block's file holds the output of the block's own commands (as quoted), the
    machine (CPU, cores, load before the run) and the date: a figure cannot be typed in."""
    import json

    block = readme_figures.BLOCKS[name]
    data = json.loads(block.measurement_file.read_text())
    assert [r["command"] for r in data["runs"]] == list(block.commands)
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", data["date"])
    for r in data["runs"]:
        m = r["machine"]
        assert m["cores"] >= 1 and m["cpu"] and m["seconds"] > 0 and r["stdout"].strip()


def test_measured_renderers_read_what_the_commands_print(tmp_path):
    """The parsers against the commands' own print statements (a changed table format is an
    error naming the missing line, never a silently wrong figure)."""
    out = (  # as cli/bench.py prints it
        "each rate: the best of 5 repeats (median in brackets) and the mean 1-min load average "
        "over them (2 cores; now 3.2); ratios: best / best, and the median of the ratios\n"
        "single env (gymnasium.make, wrapped), env-steps/s\n"
        "  FlexRocket-v0         91,300 (median      88,000, load  3.4)\n"
        "  FlexRocket3D-v0       23,800 (median      22,000, load  3.5)\n"
        "  CartPole-v1          169,074 (median     160,000, load  3.4)\n"
        "  ratio FlexRocket / CartPole = 0.540 (median 0.551)\n"
        "  ratio FlexRocket3D / CartPole = 0.141 (median 0.139; target >= 0.25)\n"
        "vector env, env-steps/s (best of the repeats; 3-D up to N = 1024)\n"
        "       N   FlexRocket  CartPoleVec   ratio  FlexRocket3D  ratio3D  load\n"
        "       1       20,000       30,000   0.667         5,000    0.167   3.1\n"
        "    1024      546,123    1,000,000   0.546        64,000    0.064   3.3  (3-D target "
        ">= 200,000; median 60,000, median of the paired ratios 0.0610)\n"
        "   16384      536,000    1,100,000   0.487             -        -   3.3\n"
        "order-n kernel, one state-derivative evaluation (JIT loop, mu = 2 / 4 modes)\n"
        "  planar       0.11 us\n  3-D          1.38 us\n"
        "3-D control step profile (FlexRocket3D-v0, one rocket, us, best of 10 x repeats short "
        "runs): 17 kernel evaluations, 13 table rows\n"
        "  rhs 1.44 (fresh scratch 2.06), table row 0.108, measure 1.70, kernel step 37.4, "
        "wrapped env.step 61.6, info dict 5.9  (load 3.0)\n"
        "dynamics: paper model, paper gimbal, 70 s flight\n"
        "  paper_high_flex    rk4       wall    0.054 s     1296.3 x real time\n"
        "  paper_high_flex_3d rk4       wall   40.000 s        1.8 x real time\n"
        "  paper_high_flex_3d rk4-fast  wall    0.350 s      200.0 x real time\n"
    )
    b = readme_figures.parse_bench(out)
    assert (b["single"], b["single3d"], b["cartpole"]) == (91300, 23800, 169074)
    assert b["loads"] == [3.2, 3.4, 3.5, 3.4, 3.0, 3.1, 3.3, 3.3]
    assert (b["ratio"], b["ratio_median"], b["ratio3d"], b["ratio3d_median"]) == (
        0.54,
        0.551,
        0.141,
        0.139,
    )
    assert b["vector"] == {1: 20000, 1024: 546123, 16384: 536000}
    assert b["vector3d"] == {1: 5000, 1024: 64000}
    assert b["kernel_us"] == {"planar": 0.11, "3-D": 1.38}
    assert (b["n_rhs"], b["n_modal"]) == (17, 13)
    assert b["profile"]["rhs"] == 1.44 and b["profile"]["kernel"] == 37.4
    assert b["profile"]["env"] == 61.6 and b["profile"]["modal_at"] == 0.108
    assert b["flights"] == {
        ("paper_high_flex", "rk4"): (0.054, 1296.3),
        ("paper_high_flex_3d", "rk4"): (40.0, 1.8),
        ("paper_high_flex_3d", "rk4-fast"): (0.35, 200.0),
    }
    assert readme_figures._k(91300) == "91.3k" and readme_figures._k(546123) == "546k"
    with pytest.raises(ValueError, match="no line matching"):
        readme_figures.parse_bench("single env\n")
    assert readme_figures.parse_vec_adapter(
        "  native:      94000 env steps/s\n subproc:       7800 env steps/s\n"
    ) == {
        "native": 94000.0,
        "subproc": 7800.0,
    }
    with pytest.raises(ValueError, match="no native or subproc line"):
        readme_figures.parse_vec_adapter("  native:      94000 env steps/s\n")
    m = readme_figures.parse_mc_wall("flew 1000 runs in 12.5 s (80.00 runs/s)\n")
    assert m == (1000, 12.5, 80.0)
    r = readme_figures.parse_render_bench(
        "  flexrocket/FlexRocket-v0   384x512x3   120    3.40   2.10   97.00  60.00   28.6  ok\n"
    )
    assert r == {
        "flexrocket/FlexRocket-v0": {"blit": 3.4, "blit_cpu": 2.1, "full": 97.0, "full_cpu": 60.0}
    }


def test_figure_markers_are_checked():
    """An unclosed block is an error naming the line (a typo cannot hide a block)."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        bad = Path(d) / "x.md"
        bad.write_text("a\n<!-- figures: python tests/readme_figures.py design -->\ntext\n")
        with pytest.raises(ValueError, match="x.md:2: figures block never closed"):
            readme_figures.regions(bad)
        bad.write_text("<!-- figures: design -->\n")
        with pytest.raises(ValueError, match="x.md:1: malformed figures marker"):
            readme_figures.regions(bad)


def test_rewrite_finds_a_block_by_name_after_an_edit(tmp_path):
    """A slow generation rewrites the block it generated even if the document was edited
    above it meanwhile (blocks are found by name and occurrence, not by line number)."""
    doc = tmp_path / "x.md"
    mark = "<!-- figures: python tests/readme_figures.py {} -->\n{}\n<!-- /figures -->\n"
    doc.write_text("a\n" + mark.format("design", "old") + "b\n" + mark.format("bench", "old2"))
    assert list(readme_figures._keyed(doc)) == [("design", 0), ("bench", 0)]
    doc.write_text("an edit\nof two lines\n" + doc.read_text())
    readme_figures.rewrite(doc, {("bench", 0): "fresh\nlines"})
    assert doc.read_text() == (
        "an edit\nof two lines\na\n" + mark.format("design", "old") + "b\n"
        + mark.format("bench", "fresh\nlines")
    )  # fmt: skip


def _region_params():
    out = []
    for r in _REGIONS:
        marks = [pytest.mark.slow] if readme_figures.BLOCKS[r.name].slow else []
        out.append(pytest.param(r, id=f"{r.path.name}:{r.name}", marks=marks))
    return out


@pytest.mark.parametrize("region", _region_params())
def test_figure_block_is_fresh(region, paper_run, tmp_path_factory):
    """The block equals a fresh generation from its commands' result files (the slow ones run
    100-episode evaluations or the design study: minutes).  The reproduction comes from the
    module's one ``flexrocket reproduce`` run; others run in a temporary cache."""
    block = readme_figures.BLOCKS[region.name]
    if region.name == "reproduction":
        dirs = [paper_run]
    elif block.measured:  # a timing: rendered from its committed measurement file
        path = block.measurement_file
        assert path.exists(), (
            f"{path}: missing; python tests/readme_figures.py --refresh {block.name}"
        )
        dirs = [path]
    else:  # one cache for the module: blocks drawn from the same run share it (Block.cache)
        cache = tmp_path_factory.getbasetemp() / "readme-figures"
        dirs = readme_figures.result_dirs(block, cache=cache)
    fresh = readme_figures.generate(block, region.text, dirs)
    assert readme_figures.flat(fresh) == readme_figures.flat(region.text), (
        f"{region.path.name}:{region.start + 1}: block {region.name} is stale; regenerate with "
        f"python tests/readme_figures.py {region.name}\nfresh:\n{fresh}"
    )


# -- names the prose points at --------------------------------------------------------------
_PATH_SPAN = re.compile(r"^(?:flexrocket_env|agents|configs|docs|tests|scripts|\.ci)/[\w./*{},-]*$")
_NAME_SPAN = re.compile(r"^((?:flexrocket_env|agents)(?:\.\w+)+)(?:\(.*\))?$")


def _spans() -> list[tuple[str, str]]:
    """(document, inline code span) over README.md and docs/*.md, outside fenced blocks."""
    out = []
    for doc in DOCS:
        text = re.sub(r"^```.*?^```", "", doc.read_text(), flags=re.M | re.S)
        out += [(doc.name, " ".join(m.group(1).split())) for m in _SPAN.finditer(text)]
    return out


def _expand(pattern: str) -> list[str]:
    m = re.search(r"\{([^}]*)\}", pattern)
    if not m:
        return [pattern]
    return [p for alt in m.group(1).split(",") for p in _expand(pattern.replace(m.group(0), alt))]


_PATHS = sorted({s for _, s in _spans() if _PATH_SPAN.match(s)})
_NAMES = sorted({m.group(1) for _, s in _spans() if (m := _NAME_SPAN.match(s))})


def test_prose_points_at_something():
    assert len(_PATHS) >= 20 and len(_NAMES) >= 8


@pytest.mark.parametrize("path", _PATHS)
def test_quoted_path_exists(path):
    """A file or folder named in the prose exists (globs and {a,b} alternatives expanded)."""
    for p in _expand(path.rstrip("/")):
        assert list(ROOT.glob(p)), f"{path}: {p} does not exist in the checkout"


@pytest.mark.parametrize("name", _NAMES)
def test_quoted_python_name_resolves(name):
    """``agents.training.PIPELINE_KEYS``, ``flexrocket_env.linear``...: the import path holds."""
    import importlib

    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError:
            continue
        for attr in parts[k:]:
            assert hasattr(obj, attr), f"{name}: {'.'.join(parts[:k])} has no {attr}"
            obj = getattr(obj, attr)
        return
    pytest.fail(f"{name}: no importable module")


_LINKS = sorted(
    {
        (doc.name, target)
        for doc in DOCS
        for target in re.findall(r"\]\(([^)#\s]+)\)", doc.read_text())
        if "://" not in target
    }
)


@pytest.mark.parametrize(("doc", "target"), _LINKS)
def test_relative_links_resolve(doc, target):
    base = ROOT if doc == "README.md" else ROOT / "docs"
    assert (base / target).exists(), f"{doc}: link target {target} does not exist"


def test_ci_runs_the_readme_install_command():
    """README: "`.ci/run` runs exactly the second command in a clean clone"."""
    assert "`.ci/run` runs exactly the second command" in _README_FLAT
    second = [ex for ex in EXAMPLES if ex.doc == "README.md" and ex.kind == "bash"][1]
    assert second.text.strip() in (ROOT / ".ci" / "run").read_text()
