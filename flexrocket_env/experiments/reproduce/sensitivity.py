"""One option of the ``paper`` set switched at a time: pitch of the three cases at probe times."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from flexrocket_env.dynamics.params import ModelOptions, Vehicle, model_options

from .cases import CaseRun, run_case, value_at


@dataclass(frozen=True)
class SensitivityRow:
    """Pitch (deg) at the probe times for the three cases with one option switched.

    ``pitch_deg[key][k]`` is NaN where the run stopped before ``times[k]``.
    """

    label: str
    change: str
    times: tuple[float, ...]
    pitch_deg: dict[str, tuple[float, ...]]
    lost_s: dict[str, float | None]


#: (label, description of the change, model-option overrides, alpha-unit switch)
SWITCHES: tuple[tuple[str, str, dict[str, str], bool], ...] = (
    ("gravity", "gravity: midpoint -> distributed", {"gravity": "distributed"}, False),
    ("thrust_path", "thrust_path: centroid -> gimbal", {"thrust_path": "gimbal"}, False),
    (
        "geometric_stiffness",
        "geometric_stiffness: tip_load -> axial_load",
        {"geometric_stiffness": "axial_load"},
        False,
    ),
    (
        "geometric_stiffness",
        "geometric_stiffness: tip_load -> off",
        {"geometric_stiffness": "off"},
        False,
    ),
    ("alpha_unit", "aero.alpha_unit switched", {}, True),
)

SENSITIVITY_TIMES = (30.0, 70.0)


def _sensitivity_row(
    label: str, change: str, runs: dict[str, CaseRun], times: Sequence[float]
) -> SensitivityRow:
    pitch = {
        k: tuple(math.degrees(value_at(r, "theta1_rad", t)) for t in times) for k, r in runs.items()
    }
    return SensitivityRow(
        label, change, tuple(times), pitch, {k: r.loss_of_control_s for k, r in runs.items()}
    )


def sensitivity_study(
    vehicles: dict[str, Vehicle],
    *,
    baseline: dict[str, CaseRun] | None = None,
    t_end: float = 70.0,
    output_dt: float = 0.5,
    times: Sequence[float] = SENSITIVITY_TIMES,
    tick: Callable[[str], None] | None = None,
) -> list[SensitivityRow]:
    """Switch one option of the ``paper`` set at a time; pitch at ``times`` for each case.

    Rows: the ``paper`` baseline, gravity midpoint -> distributed, thrust_path centroid ->
    gimbal, geometric_stiffness tip_load -> axial_load and -> off, the alpha unit switched
    (deg <-> rad), and the complete ``physical`` set for reference.

    Parameters
    ----------
    vehicles : case key -> vehicle (alpha unit and frequency source already applied).
    baseline : runs of the ``paper`` set to reuse for the baseline row (None: simulate).
    t_end : end time (s).
    output_dt : output spacing of the runs (s).
    times : probe times (s).
    tick : called with a short description after every simulation (progress).

    Returns
    -------
    list of SensitivityRow
    """
    times = tuple(t for t in times if t <= t_end + 1e-9) or (t_end,)

    def run_all(opts: ModelOptions, vehs: dict[str, Vehicle], what: str) -> dict[str, CaseRun]:
        out = {}
        for key, v in vehs.items():
            out[key] = run_case(key, v, opts, t_end=t_end, output_dt=output_dt)
            if tick:
                tick(f"sensitivity {what} {key}")
        return out

    paper = model_options("paper")
    rows = [
        _sensitivity_row(
            "paper",
            "baseline (paper set)",
            baseline if baseline is not None else run_all(paper, vehicles, "baseline"),
            times,
        )
    ]
    for label, change, overrides, alpha_switch in SWITCHES:
        vehs = vehicles
        if alpha_switch:
            unit = vehicles["rigid"].aero.alpha_unit
            other = "rad" if unit == "deg" else "deg"
            change = f"aero.alpha_unit: {unit} -> {other}"
            vehs = {k: _with_alpha_unit(v, other) for k, v in vehicles.items()}
            opts = paper
        else:
            # model_options(..., name=...) collides with its own name= (params.py), so the
            # label is set afterwards
            name = "paper+" + ",".join(f"{k}={v}" for k, v in overrides.items())
            opts = replace(model_options("paper", **overrides), name=name)
        rows.append(_sensitivity_row(label, change, run_all(opts, vehs, label), times))
    phys = model_options("physical")
    rows.append(
        _sensitivity_row(
            "physical",
            "all options of the physical set",
            run_all(phys, vehicles, "physical"),
            times,
        )
    )
    return rows


def _with_alpha_unit(v: Vehicle, unit: str) -> Vehicle:
    return replace(v, aero=replace(v.aero, alpha_unit=unit))
