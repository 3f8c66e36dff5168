"""``flexrocket reproduce``: the paper's numerical example, Figs. 2-9, data and a report.

A thin wrapper: parses the command line and calls :func:`flexrocket_env.reproduce.reproduce`.

Examples
--------
From a shell::

    flexrocket reproduce --out results/paper
    flexrocket reproduce --out results/physical --model physical
    flexrocket reproduce --out results/stated --freq paper_stated --alpha-unit rad --force
    flexrocket reproduce --out results/paper --force --closed-loop

``--closed-loop`` adds the section "Closed loop: physical model flown by the PID autopilot":
the three rockets (env kwarg ``vehicle=paper_rigid / paper_low_flex / paper_high_flex``,
``physical`` model, dispersion off, torque mode) flown along the env's pitch program by the
PID baseline of :mod:`agents.controllers.pid`, with the paper's Figs. 3-6 and 9 redrawn from
those flights (``cl_fig*.png``) and one CSV per rocket (``cl_<case>.csv``).  It lives here,
not in :mod:`flexrocket_env.reproduce`, because the library must not import ``agents``
(layering: scripts -> agents -> flexrocket_env.envs -> dynamics).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flexrocket_env.atomic import write_atomic
from flexrocket_env.records import PARAMS
from flexrocket_env.reproduce import CASES, ReproduceError, ReproduceSettings, reproduce

#: closed-loop figure number -> (file, caption)
CLOSED_LOOP_FIGURES = {
    3: ("cl_fig3_height.png", "Height vs time, three rocket models, PID closed loop."),
    4: ("cl_fig4_downrange.png", "Horizontal displacement vs time, PID closed loop."),
    5: ("cl_fig5_pitch.png", "Pitch angle vs time (and the pitch program), PID closed loop."),
    6: (
        "cl_fig6_deflection.png",
        "Tip and midpoint deflection of the high-flexibility rocket, PID closed loop.",
    ),
    9: ("cl_fig9_torque.png", "Gimbal torque of the high-flexibility rocket, PID closed loop."),
}
CL_COLUMNS = (
    "t_s",
    "x_m",
    "y_m",
    "theta1_rad",
    "pitch_ref_rad",
    "theta2_rad",
    "tip_defl_m",
    "mid_defl_m",
    "gimbal_torque_Nm",
    "qalpha_Pa_rad",
    "root_moment_Nm",
)

#: the info entries of the closed-loop CSV columns (mid_defl_m comes from the state)
_CL_INFO = (
    "time_s",
    "downrange_m",
    "altitude_m",
    "theta1_rad",
    "pitch_ref_rad",
    "theta2_rad",
    "tip_deflection_m",
    "gimbal_torque_Nm",
    "qalpha_Pa_rad",
    "root_moment_Nm",
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``flexrocket reproduce``."""
    ap = argparse.ArgumentParser(
        prog="flexrocket reproduce",
        description="Run the paper's rigid, low- and high-flexibility rockets for 70 s with the "
        "gimbal profile of Eqs. 69-70; write CSVs, config.yaml, Figs. 2-9 (PNG) and report.md.",
    )
    ap.add_argument("--out", default="results/paper", help="output directory (default %(default)s)")
    ap.add_argument(
        "--force", action="store_true", help="replace files in an existing non-empty --out"
    )
    ap.add_argument(
        "--model",
        default="paper",
        choices=("paper", "physical"),
        help="model option set (default %(default)s; see docs/paper-notes.md)",
    )
    ap.add_argument(
        "--freq",
        default="from_ei",
        choices=("from_ei", "paper_stated"),
        help="modal stiffness from EI, or calibrated to the paper's stated frequencies",
    )
    ap.add_argument(
        "--alpha-unit",
        default=None,
        choices=("deg", "rad"),
        help="unit of alpha in the aerodynamic coefficients (default: the vehicle files, deg)",
    )
    ap.add_argument("--t-end", type=float, default=70.0, help="flight time, s (default 70)")
    ap.add_argument(
        "--no-sensitivity", action="store_true", help="skip the sensitivity study of the report"
    )
    ap.add_argument(
        "--sensitivity-output-dt",
        type=float,
        default=0.5,
        help="output spacing of the sensitivity runs, s (default %(default)s)",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument(
        "--closed-loop",
        action="store_true",
        help="also fly the three rockets (physical model) with the PID autopilot along the "
        "env's pitch program: Figs. 3-6 and 9 redrawn, a section appended to report.md",
    )
    return ap


def fly_closed_loop(vehicle: str) -> dict[str, Any]:
    """One dispersion-off flight of ``vehicle`` (physical model) with the PID autopilot."""
    import gymnasium as gym

    import flexrocket_env  # noqa: F401
    from agents.controllers.pid import PIDController
    from agents.rollout import EveryStep, rollout

    kw: dict[str, Any] = {"vehicle": vehicle, "model": "physical", "dispersion": "off"}
    env = gym.make("flexrocket/FlexRocket-v0", **kw)
    ctrl = PIDController.from_env(env)
    core = env.unwrapped.core
    mu = core.mu
    phi_mid = core.modes.phi(0.5 * core.p0[PARAMS.at.length_m]) if mu else np.zeros(0)
    rows: list[tuple[float, ...]] = []

    def record(info: Any, rows_flown: Any) -> None:  # a batch of one rocket
        y = core.Y[0]
        mid = float(phi_mid @ y[8 : 8 + mu]) if mu else 0.0
        i = {c: float(info[c][0]) for c in _CL_INFO}
        rows.append((*(i[c] for c in _CL_INFO[:7]), mid, *(i[c] for c in _CL_INFO[7:])))

    ep = rollout(env, ctrl, 0, observers=[EveryStep(record)])
    env.close()
    data = np.array(rows)
    return {
        "data": {c: data[:, i] for i, c in enumerate(CL_COLUMNS)},
        "reason": str(ep.reason[0]),
        "t_end": float(ep.t_end_s[0]),
        "env_kwargs": kw,
    }


def closed_loop_figures(runs: dict[str, dict[str, Any]]) -> dict[str, bytes]:
    """PNG bytes of the closed-loop Figs. 3-6 and 9."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    deg = 180.0 / math.pi
    labels = {c.key: c.label for c in CASES}
    out = {}
    for number, (name, caption) in CLOSED_LOOP_FIGURES.items():
        fig = Figure(figsize=(7.5, 4.8), constrained_layout=True)
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        if number in (3, 4, 5):
            col, ylab, scale = {
                3: ("y_m", "height Y (m)", 1.0),
                4: ("x_m", "horizontal displacement X (m)", 1.0),
                5: ("theta1_rad", "pitch angle theta1 (deg)", deg),
            }[number]
            for key, run in runs.items():
                d = run["data"]
                ax.plot(d["t_s"], d[col] * scale, label=labels[key])
            if number == 5:
                d = runs["high_flex"]["data"]
                ax.plot(d["t_s"], d["pitch_ref_rad"] * deg, "k:", label="pitch program")
            ax.set_ylabel(ylab)
        elif number == 6:
            d = runs["high_flex"]["data"]
            ax.plot(d["t_s"], d["tip_defl_m"], color="tab:red", label="tip, x = L")
            ax.plot(d["t_s"], d["mid_defl_m"], "--", color="tab:blue", label="midpoint, x = L/2")
            ax.set_ylabel("deflection (m)")
        else:
            d = runs["high_flex"]["data"]
            ax.plot(
                d["t_s"],
                d["gimbal_torque_Nm"],
                color="tab:red",
                label="torque of the body on the nozzle, about +z",
            )
            ax.set_ylabel("gimbal torque (N m)")
        ax.set_xlabel("time (s)")
        ax.set_title(f"Fig. {number} (closed loop): {caption}", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        out[name] = buf.getvalue()
    return out


def closed_loop_section(runs: dict[str, dict[str, Any]]) -> str:
    """The markdown section appended to report.md."""
    deg = 180.0 / math.pi
    lines = [
        "",
        "## Closed loop: physical model flown by the PID autopilot",
        "",
        "The open-loop gimbal profile of Eqs. 69-70 makes the `physical` rockets tumble "
        "(above).  Here the same three rockets, with the `physical` model options, fly the "
        "env `flexrocket/FlexRocket-v0` (kwargs `vehicle=paper_rigid / paper_low_flex / "
        "paper_high_flex`, `dispersion=off`, torque mode, 50 Hz control) along its pitch "
        "program, steered by the gain-scheduled PID autopilot of `agents/pid.py` "
        "(`configs/baselines/pid.yaml`).  RK4 substeps per control step are the env's "
        "automatic choice per rocket (omega h <= 0.85 for the highest free-flight mode).",
        "",
        "| rocket | env kwargs | end | t (s) | pitch error RMS (deg) | max abs tip (m) "
        "| max q alpha (Pa rad) | max abs root moment (N m) | max abs torque (N m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    labels = {c.key: c.label for c in CASES}
    for key, run in runs.items():
        d = run["data"]
        e = d["pitch_ref_rad"] - d["theta1_rad"]
        kw = ", ".join(f"{k}={v}" for k, v in run["env_kwargs"].items())
        lines.append(
            f"| {labels[key]} | {kw} | {run['reason']} | {run['t_end']:.2f} | "
            f"{math.sqrt(float(np.mean(e**2))) * deg:.3f} | "
            f"{float(np.max(np.abs(d['tip_defl_m']))):.4f} | "
            f"{float(np.max(d['qalpha_Pa_rad'])):.0f} | "
            f"{float(np.max(np.abs(d['root_moment_Nm']))):.0f} | "
            f"{float(np.max(np.abs(d['gimbal_torque_Nm']))):.0f} |"
        )
    lines += ["", "Figures (closed loop):", ""]
    for number, (name, caption) in CLOSED_LOOP_FIGURES.items():
        lines.append(f"- Fig. {number}: `{name}`: {caption}")
    lines.append("")
    lines.append(
        "Data: `cl_rigid.csv`, `cl_low_flex.csv`, `cl_high_flex.csv` (columns "
        + ", ".join(CL_COLUMNS)
        + ")."
    )
    return "\n".join(lines) + "\n"


def run_closed_loop(out_dir: Path) -> list[Path]:
    """Fly the three rockets, write the figures and CSVs, append the section to report.md."""
    runs = {c.key: fly_closed_loop(c.vehicle) for c in CASES}
    files = closed_loop_figures(runs)
    for key, run in runs.items():
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(CL_COLUMNS)
        d = run["data"]
        for i in range(d["t_s"].size):
            w.writerow([f"{d[c][i]:.9g}" for c in CL_COLUMNS])
        files[f"cl_{key}.csv"] = buf.getvalue().encode()
    paths = []
    for name, data in files.items():
        write_atomic(out_dir / name, data)
        paths.append(out_dir / name)
    report = out_dir / "report.md"
    text = report.read_text() if report.exists() else ""
    marker = "\n## Closed loop: physical model flown by the PID autopilot"
    if marker in text:
        text = text[: text.index(marker)].rstrip("\n") + "\n"
    write_atomic(report, (text + closed_loop_section(runs)).encode())
    paths.append(report)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (0 success, 2 bad input or output directory)."""
    args = list(sys.argv[1:] if argv is None else argv)
    a = build_parser().parse_args(args)
    try:
        settings = ReproduceSettings(
            model=a.model,
            freq=a.freq,
            alpha_unit=a.alpha_unit,
            t_end=a.t_end,
            sensitivity=not a.no_sensitivity,
            sensitivity_output_dt=a.sensitivity_output_dt,
            progress=not a.quiet,
        )
        result = reproduce(
            a.out, settings, force=a.force, command=shlex.join(["flexrocket", "reproduce", *args])
        )
    except ReproduceError as err:
        print(f"flexrocket reproduce: error: {err}", file=sys.stderr)
        return 2
    lost = {k: r.loss_of_control_s for k, r in result.runs.items() if r.loss_of_control_s}
    print(
        f"wrote {len(result.files)} files to {result.out_dir} in {result.wall_s:.1f} s "
        f"(model {settings.model}; report: {result.out_dir / 'report.md'})"
    )
    for key, t in lost.items():
        print(f"  {key}: control lost at {t:.2f} s (see report.md)")
    if a.closed_loop:
        try:
            paths = run_closed_loop(result.out_dir)
        except ImportError as err:
            print(f"flexrocket reproduce: error: --closed-loop needs {err.name}", file=sys.stderr)
            return 2
        print(f"closed loop: wrote {len(paths)} files (section appended to report.md)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
