"""Orchestration: run every part of the reproduction and move its files into place atomically."""

from __future__ import annotations

import os
import platform
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from flexrocket_env.atomic import default_file_mode, write_atomic
from flexrocket_env.config import ConfigError, dump_yaml
from flexrocket_env.dynamics._jit import HAVE_NUMBA
from flexrocket_env.dynamics.params import model_options, to_dict

from .cases import CASES, CaseRun, ReproduceError, ReproduceSettings, load_case_vehicles, run_case
from .claims import Claim, paper_claims
from .figures import FIGURES, make_figures
from .report import report_markdown
from .sensitivity import SWITCHES, SensitivityRow, sensitivity_study
from .tumble import TUMBLE_GRID, TumbleRow, tumble_study


@dataclass
class ReproduceResult:
    """What :func:`reproduce` produced."""

    out_dir: Path
    files: list[Path]
    runs: dict[str, CaseRun]
    claims: list[Claim]
    sensitivity: list[SensitivityRow]
    wall_s: float
    settings: ReproduceSettings
    extra: dict[str, Any] = field(default_factory=dict)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("flexrocket", "numpy", "scipy", "numba", "matplotlib", "PyYAML", "tqdm"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    out["jit"] = "numba" if HAVE_NUMBA else "python (no numba)"
    return out


# -- output directory, atomic writes -----------------------------------------------------------


def check_output_dir(out: str | Path, force: bool = False) -> Path:
    """Validate (and create) the output directory.

    Parameters
    ----------
    out : directory path.
    force : allow an existing non-empty directory (files of the same name are replaced).

    Returns
    -------
    Path
        The directory (created if missing).

    Raises
    ------
    ReproduceError
        If ``out`` is a file, is not empty and ``force`` is false, or is not writable.
    """
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ReproduceError(f"--out {str(path)!r}: exists and is not a directory")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise ReproduceError(
            f"--out {str(path)!r}: exists and is not empty; use --force to replace its files"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise ReproduceError(
            f"--out {str(path)!r}: cannot write there ({err.strerror or err})"
        ) from None
    return path


@contextmanager
def _progress(total: int, enabled: bool) -> Iterator[Callable[[str], None]]:
    bar: Any = None
    if enabled:
        try:
            from tqdm import tqdm

            bar = tqdm(total=total, desc="reproduce", unit="step", file=sys.stderr, leave=True)
        except ImportError:  # pragma: no cover - tqdm is in the plot extra
            bar = None

    def tick(what: str) -> None:
        if bar is not None:
            bar.set_postfix_str(what, refresh=False)
            bar.update(1)

    try:
        yield tick
    finally:
        if bar is not None:
            bar.close()


# -- driver ------------------------------------------------------------------------------------


def reproduce(
    out: str | Path,
    settings: ReproduceSettings | None = None,
    *,
    force: bool = False,
    command: str | None = None,
) -> ReproduceResult:
    """Run the paper's three cases and write CSVs, config, figures and ``report.md``.

    Parameters
    ----------
    out : output directory; refused if it exists and is not empty, unless ``force``.
    settings : run settings (default :class:`ReproduceSettings`).
    force : replace files in an existing non-empty directory.
    command : the command line to record (default: ``sys.argv``).

    Returns
    -------
    ReproduceResult

    Raises
    ------
    ReproduceError
        Bad output directory or settings; nothing is written.
    """
    settings = settings or ReproduceSettings()
    command = command or " ".join(sys.argv)
    t_start = time.perf_counter()
    try:
        vehicles = load_case_vehicles(settings.freq, settings.alpha_unit)
    except ConfigError as err:
        raise ReproduceError(str(err)) from None
    created = not Path(out).exists()
    out_dir = check_output_dir(out, force)
    options = model_options(settings.model)
    n_sens = (len(SWITCHES) + 1 + (settings.model != "paper")) * len(CASES)
    n_study = n_sens + len(TUMBLE_GRID)
    total = len(CASES) + (n_study if settings.sensitivity else 0) + len(FIGURES) + 1
    wall: dict[str, float] = {}
    stage = Path(tempfile.mkdtemp(prefix=".reproduce-partial-", dir=out_dir))
    try:
        with _progress(total, settings.progress) as tick:
            t0 = time.perf_counter()
            runs: dict[str, CaseRun] = {}
            for case in CASES:
                runs[case.key] = run_case(
                    case.key,
                    vehicles[case.key],
                    options,
                    t_end=settings.t_end,
                    output_dt=settings.output_dt,
                )
                runs[case.key].trajectory.to_csv(stage / f"{case.key}.csv")
                tick(f"simulate {case.key}")
            wall["three cases: simulate and write CSVs"] = time.perf_counter() - t0

            sens: list[SensitivityRow] = []
            if settings.sensitivity:
                t0 = time.perf_counter()
                sens = sensitivity_study(
                    vehicles,
                    baseline=runs if settings.model == "paper" else None,
                    t_end=settings.t_end,
                    output_dt=settings.sensitivity_output_dt,
                    tick=tick,
                )
                wall[f"sensitivity study ({n_sens} runs)"] = time.perf_counter() - t0

            t0 = time.perf_counter()
            fig_paths = make_figures(runs, stage, settings, tick)
            wall["figures"] = time.perf_counter() - t0

            tumble: list[TumbleRow] = []
            if settings.sensitivity:
                tumble = tumble_study(
                    vehicles["rigid"],
                    t_end=settings.t_end,
                    output_dt=settings.sensitivity_output_dt,
                    tick=tick,
                )
            claims = paper_claims(runs, settings)
            config = {
                "command": command,
                "settings": to_dict(settings),
                "model": to_dict(options),
                "gimbal": "paper (Eqs. 69-70)",
                "vehicles": {k: to_dict(v) for k, v in vehicles.items()},
                "runs": {
                    k: {
                        "csv": f"{k}.csv",
                        "t_requested_s": r.t_requested,
                        "t_reached_s": r.t_reached,
                        "rk4_step_s": r.trajectory.meta["dt_s"],
                        "diverged_at_s": r.diverged_at,
                        "loss_of_control_s": r.loss_of_control_s,
                        "message": r.message,
                    }
                    for k, r in runs.items()
                },
                "versions": _versions(),
            }
            write_atomic(stage / "config.yaml", dump_yaml(config))
            wall["total"] = time.perf_counter() - t_start
            report = report_markdown(runs, claims, sens, tumble, settings, command, wall)
            write_atomic(stage / "report.md", report)
            tick("report")

        # move into place: data first, report last
        names = [f"{c.key}.csv" for c in CASES] + ["config.yaml"]
        names += [p.name for p in fig_paths] + ["report.md"]
        files = []
        mode = default_file_mode()
        for name in names:
            os.chmod(stage / name, mode)  # mkstemp files are 0600; use the umask like open()
            os.replace(stage / name, out_dir / name)
            files.append(out_dir / name)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created and not any(out_dir.iterdir()):
            out_dir.rmdir()  # leave no empty directory behind that we made
        raise
    shutil.rmtree(stage, ignore_errors=True)
    return ReproduceResult(
        out_dir,
        files,
        runs,
        claims,
        sens,
        time.perf_counter() - t_start,
        settings,
        {"wall": wall},
    )
