"""Reproduction of the paper's numerical example: three rockets, Figs. 2-9, data and a report.

The paper (Banerjee, *Dynamics of a Variable-Mass, Flexible-Body System*) simulates a rigid, a
low-flexibility (36 x EI) and a high-flexibility rocket for 70 s with the open-loop gimbal
profile of Eqs. (69)-(70), and shows the results in Figs. 2-9.  :func:`reproduce` runs the same
three cases, writes one CSV per case (:data:`flexrocket_env.dynamics.simulate.CSV_COLUMNS`),
the resolved configuration as YAML, one PNG per paper figure, and ``report.md``: the paper's
stated results against ours, each row computed from the simulated data, the option set and
every deviation from the printed equations, the loss of control of the ``physical`` model, and
a one-option-at-a-time sensitivity study of the ``paper`` option set.

Outputs are staged in a hidden directory inside the output directory and moved into place
file by file (``os.replace``) only when everything has been produced, ``report.md`` last, so
an interrupted run never leaves a half-written file that looks complete.

matplotlib and tqdm (the ``plot`` extra) are imported lazily inside the functions that use
them; figures use matplotlib's object-oriented API on the Agg canvas and never touch pyplot's
global state.

>>> from flexrocket_env.reproduce import ReproduceSettings
>>> ReproduceSettings(model="physical").model
'physical'
"""

from __future__ import annotations

import math
import os
import platform
import re
import shutil
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import units
from .atomic import write_atomic
from .config import ConfigError, dump_yaml, load_vehicle
from .dynamics import layout as ix
from .dynamics.frequencies import effective_hz, free_flight_hz, natural_hz
from .dynamics.params import ModelOptions, Vehicle, model_options, to_dict
from .dynamics.simulate import SimulationDiverged, Trajectory, paper_gimbal, simulate

__all__ = [
    "CASES",
    "Case",
    "CaseRun",
    "Claim",
    "FIGURES",
    "ReproduceError",
    "ReproduceResult",
    "ReproduceSettings",
    "SensitivityRow",
    "check_output_dir",
    "load_case_vehicles",
    "loss_of_control_time",
    "make_figures",
    "paper_claims",
    "reproduce",
    "run_case",
    "sensitivity_study",
]


class ReproduceError(RuntimeError):
    """The reproduction cannot run (bad output directory, missing extra, bad setting)."""


@dataclass(frozen=True)
class Case:
    """One of the paper's three rocket models.

    Attributes
    ----------
    key : short name; the CSV is ``<key>.csv``.
    vehicle : built-in vehicle config (``configs/vehicles/<vehicle>.yaml``).
    label : legend text.
    """

    key: str
    vehicle: str
    label: str


#: The paper's three simulations, in its order.
CASES: tuple[Case, ...] = (
    Case("rigid", "paper_rigid", "rigid"),
    Case("low_flex", "paper_low_flex", "low flexibility (36 x EI)"),
    Case("high_flex", "paper_high_flex", "high flexibility (EI)"),
)

#: Paper figure number -> (file name, caption as printed, typo "frquency" corrected).
FIGURES: dict[int, tuple[str, str]] = {
    2: ("fig2_gimbal.png", "Prescribed motion time history of the nozzle gimbal angle."),
    3: (
        "fig3_height.png",
        "Height of the rocket from the ground vs time, given by three rocket models.",
    ),
    4: (
        "fig4_downrange.png",
        "Horizontal displacement of the rocket vs time, given by three rocket models.",
    ),
    5: ("fig5_pitch.png", "Pitch angle of the rocket vs time, given by three rocket models."),
    6: (
        "fig6_deflection.png",
        "Tip and midpoint deflection of the high-flexibility rocket model vs time.",
    ),
    7: (
        "fig7_freq_high.png",
        "First mode frequency of high-flexibility rocket model vs time with mass loss only "
        "(dotted line) and under the combined action of mass loss and thrust.",
    ),
    8: (
        "fig8_freq_low.png",
        "First mode frequency of low-flexibility rocket model vs time with mass loss only "
        "(dotted line) and under the combined action of mass loss and thrust.",
    ),
    9: (
        "fig9_torque.png",
        "Gimbal torque in the high-flexibility rocket simulation with specified gimbal motion "
        "vs time.",
    ),
}

#: The paper's stated initial clamped frequencies of the high-flexibility rocket (Hz).
PAPER_STATED_HZ = (1.05, 6.6)

_FREQ_SOURCE = {"from_ei": "from_ei", "paper_stated": "stated"}


@dataclass(frozen=True)
class ReproduceSettings:
    """Settings of one reproduction run.

    Parameters
    ----------
    model : ``"paper"`` (the printed example with errata 1-3 fixed) or ``"physical"``.
    freq : ``"from_ei"`` (modal stiffness from EI) or ``"paper_stated"`` (calibrated to the
        YAML's ``stated_frequencies_hz``, i.e. ``body.frequency_source=stated``).
    alpha_unit : ``"deg"``, ``"rad"`` or None (keep the vehicle files' ``aero.alpha_unit``).
    t_end : simulated flight time (s); the paper's is 70 s.
    output_dt : spacing of the CSV samples (s).
    sensitivity : run the one-option-at-a-time sensitivity study.
    sensitivity_output_dt : output spacing of the sensitivity runs (s); only pitch at a few
        times is used there, so a coarse grid saves the per-sample output cost.
    progress : show a tqdm progress bar on stderr.
    """

    model: str = "paper"
    freq: str = "from_ei"
    alpha_unit: str | None = None
    t_end: float = 70.0
    output_dt: float = 0.01
    sensitivity: bool = True
    sensitivity_output_dt: float = 0.5
    progress: bool = True

    def __post_init__(self) -> None:
        if self.model not in ("paper", "physical"):
            raise ReproduceError(f"model: must be 'paper' or 'physical', got {self.model!r}")
        if self.freq not in _FREQ_SOURCE:
            raise ReproduceError(f"freq: must be one of {sorted(_FREQ_SOURCE)}, got {self.freq!r}")
        if self.alpha_unit not in (None, "deg", "rad"):
            raise ReproduceError(
                f"alpha_unit: must be 'deg', 'rad' or None, got {self.alpha_unit!r}"
            )
        for name in ("t_end", "output_dt", "sensitivity_output_dt"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ReproduceError(f"{name}: must be a finite number > 0 s, got {v!r}")
        if self.output_dt > self.t_end:
            raise ReproduceError(
                f"output_dt: {self.output_dt!r} s must not exceed t_end={self.t_end!r} s"
            )


@dataclass
class CaseRun:
    """A simulated case, possibly truncated where the simulation diverged.

    Attributes
    ----------
    key : case key (``rigid``, ``low_flex``, ``high_flex``) or a sensitivity label.
    vehicle : the resolved vehicle.
    options : the model options used.
    trajectory : the simulated trajectory, up to ``t_reached`` (s).
    t_requested : the requested end time (s).
    diverged_at : time (s) at which :class:`SimulationDiverged` was raised, or None.
    message : the divergence message ("" if none).
    wall_s : wall time of the case including re-runs (s).
    """

    key: str
    vehicle: Vehicle
    options: ModelOptions
    trajectory: Trajectory
    t_requested: float
    diverged_at: float | None = None
    message: str = ""
    wall_s: float = 0.0

    @property
    def t_reached(self) -> float:
        """Last simulated time (s)."""
        return float(self.trajectory.t[-1])

    @property
    def loss_of_control_s(self) -> float | None:
        """See :func:`loss_of_control_time`."""
        return loss_of_control_time(self.trajectory, self.diverged_at)


@dataclass(frozen=True)
class Claim:
    """One row of the paper-versus-ours table: every entry of ``ours`` is computed."""

    topic: str
    paper: str
    ours: str
    verdict: str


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


# -- cases -------------------------------------------------------------------------------------


def load_case_vehicles(freq: str = "from_ei", alpha_unit: str | None = None) -> dict[str, Vehicle]:
    """The three vehicles of :data:`CASES` with the frequency source and alpha unit applied.

    Parameters
    ----------
    freq : ``"from_ei"`` or ``"paper_stated"`` (sets ``body.frequency_source=stated``).
    alpha_unit : ``"deg"``, ``"rad"`` or None (keep the files' value).

    Returns
    -------
    dict
        Case key -> :class:`Vehicle`.
    """
    if freq not in _FREQ_SOURCE:
        raise ReproduceError(f"freq: must be one of {sorted(_FREQ_SOURCE)}, got {freq!r}")
    overrides: dict[str, Any] = {"body.frequency_source": _FREQ_SOURCE[freq]}
    if alpha_unit is not None:
        overrides["aero.alpha_unit"] = alpha_unit
    return {c.key: load_vehicle(c.vehicle, overrides) for c in CASES}


_T_IN_MESSAGE = re.compile(r"at t = ([-+0-9.eE]+) s")


def _failure_time(err: SimulationDiverged) -> float | None:
    m = _T_IN_MESSAGE.search(str(err))
    if not m:
        return None
    try:
        return float(m.group(1))
    except ValueError:  # pragma: no cover - the pattern only matches numbers
        return None


def run_case(
    key: str,
    vehicle: Vehicle,
    options: ModelOptions,
    *,
    t_end: float = 70.0,
    output_dt: float = 0.01,
) -> CaseRun:
    """Simulate one case with the paper's gimbal profile, truncating at a divergence.

    If :func:`simulate` raises :class:`SimulationDiverged` (a tumbling rocket: a modal
    coordinate exceeds the body length, or the state becomes non-finite), the run is repeated
    up to one output sample before the reported time, so that the returned trajectory is
    finite and ends where the model still holds.

    Parameters
    ----------
    key : case label.
    vehicle, options : as for :func:`simulate`.
    t_end : requested end time (s).
    output_dt : output sample spacing (s).

    Returns
    -------
    CaseRun
        The (possibly truncated) run.
    """
    start = time.perf_counter()
    end = float(t_end)
    diverged_at: float | None = None
    message = ""
    for _ in range(40):
        try:
            traj = simulate(vehicle, options, "paper", t_end=end, output_dt=output_dt)
        except SimulationDiverged as err:
            t_fail = _failure_time(err)
            if diverged_at is None:
                diverged_at, message = (t_fail if t_fail is not None else end), str(err)
            if t_fail is None or t_fail >= end:
                t_fail = 0.8 * end  # unknown time: back off geometrically
            new_end = output_dt * math.floor(t_fail / output_dt - 1e-9) - output_dt
            end = new_end if 0.0 < new_end < end else 0.8 * min(end, t_fail)
            if end < output_dt:
                raise
            continue
        return CaseRun(
            key,
            vehicle,
            options,
            traj,
            float(t_end),
            diverged_at,
            message,
            time.perf_counter() - start,
        )
    raise ReproduceError(f"{key}: could not find a finite truncation of the diverging run")


def loss_of_control_time(traj: Trajectory, diverged_at: float | None = None) -> float | None:
    """First time the rocket is out of control, or None.

    Out of control: the nose falls below the horizon (pitch theta1 leaves [0, 180] deg from a
    vertical start), or the simulation diverged, whichever comes first.

    Parameters
    ----------
    traj : a trajectory.
    diverged_at : time (s) at which the run diverged, if it did.

    Returns
    -------
    float or None
        Time (s).
    """
    th = traj["theta1_rad"]
    out = np.flatnonzero((th < 0.0) | (th > np.pi))
    t_pitch = float(traj.t[out[0]]) if out.size else None
    times = [x for x in (t_pitch, diverged_at) if x is not None]
    return min(times) if times else None


def _first_time(t: NDArray[np.float64], mask: NDArray[np.bool_]) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


# -- claims ------------------------------------------------------------------------------------


def _at(run: CaseRun, column: str, t: float) -> float:
    """Column value at time t (linear interpolation), NaN beyond the run."""
    tr = run.trajectory
    if t > tr.t[-1] + 1e-9:
        return math.nan
    return float(np.interp(t, tr.t, tr[column]))


def _burning(tr: Trajectory) -> NDArray[np.bool_]:
    tb = float(tr.params[ix.TBURN])
    return (tr.t > 0.0) & (tr.t < tb)


def _fmt(x: float, nd: int = 3) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{nd}f}"


def paper_claims(runs: dict[str, CaseRun], settings: ReproduceSettings) -> list[Claim]:
    """The paper's stated results against ours, each computed from the runs' data.

    Parameters
    ----------
    runs : case key -> run, for the keys of :data:`CASES`.
    settings : the run's settings (frequency source, model).

    Returns
    -------
    list of Claim
    """
    rig, low, high = runs["rigid"], runs["low_flex"], runs["high_flex"]
    claims: list[Claim] = []
    trh, trl = high.trajectory, low.trajectory

    # 1. initial frequencies
    f1, f2 = float(trh["f1_nat_hz"][0]), float(trh["f2_nat_hz"][0])
    fl1, fl2 = float(trl["f1_nat_hz"][0]), float(trl["f2_nat_hz"][0])
    ff = free_flight_hz(trh.params, 0.0)
    if high.vehicle.body.frequency_source == "stated":
        verdict = (
            "equal by construction: --freq paper_stated calibrates the modal stiffness "
            "k_i = m1(0) (2 pi f_i)^2 to the stated values (erratum 8)"
        )
    else:
        verdict = (
            f"no: the stated values are {PAPER_STATED_HZ[0] / f1:.3f} and "
            f"{PAPER_STATED_HZ[1] / f2:.3f} x ours. A uniform cantilever with the paper's EI, "
            f"m1, L has f_i = lambda_i^2/(2 pi) sqrt(EI/(m1 L^3)); the ratio f2/f1 = "
            f"{f2 / f1:.3f} matches the stated {PAPER_STATED_HZ[1] / PAPER_STATED_HZ[0]:.3f}, "
            "so the paper's EI or mass differs by a common factor (erratum 8; "
            "--freq paper_stated reproduces the stated values)"
        )
    claims.append(
        Claim(
            "initial first two frequencies, high flexibility (clamped, Hz)",
            f"{PAPER_STATED_HZ[0]} and {PAPER_STATED_HZ[1]}",
            f"{f1:.4f} and {f2:.4f} (low flexibility: {fl1:.4f} and {fl2:.4f}; in flight the "
            f"free-free coupled modes of the high-flexibility rocket are {ff[0]:.3f} and "
            f"{ff[1]:.3f} Hz)",
            verdict,
        )
    )

    # 2. frequencies rise with mass loss
    parts, ok = [], True
    for run in (high, low):
        tr = run.trajectory
        nat, eff = tr["f1_nat_hz"], tr["f1_eff_hz"]
        m = tr["mass1_kg"]
        rises = bool(np.all(np.diff(nat) > 0) and np.all(np.diff(eff[_burning(tr)]) > 0))
        ok &= rises
        closed = math.sqrt(m[0] / m[-1])
        parts.append(
            f"{run.key}: f1_nat {nat[0]:.3f} -> {nat[-1]:.3f} Hz over 0-{tr.t[-1]:g} s "
            f"(x{nat[-1] / nat[0]:.4f}; sqrt(m1(0)/m1(t)) = {closed:.4f}), "
            f"{'strictly increasing' if rises else 'NOT monotonic'}"
        )
    claims.append(
        Claim(
            "first-mode frequency rises with mass loss (Figs. 7-8)",
            "rises with time",
            "; ".join(parts),
            "yes: k_i stays constant under uniform mass loss, w_i^2 = k_i/m1(t) (erratum 9)"
            if ok
            else "no",
        )
    )

    # 3. effective below natural
    parts, ok = [], True
    for run in (high, low):
        tr = run.trajectory
        sel = _burning(tr)
        nat, eff = tr["f1_nat_hz"][sel], tr["f1_eff_hz"][sel]
        below = bool(np.all(eff < nat))
        ok &= below
        ratio = eff / nat
        p_ax = ix.pack(run.vehicle, model_options(run.options, geometric_stiffness="axial_load"))
        ax0 = float(effective_hz(p_ax, 0.0)[0] / natural_hz(p_ax, 0.0)[0])
        span = (
            f"{ratio.min():.4f} throughout"
            if ratio.max() - ratio.min() < 5e-5
            else f"{ratio.min():.4f} to {ratio.max():.4f}"
        )
        parts.append(
            f"{run.key}: f1_eff/f1_nat = {span} for 0 < t < "
            f"burnout ({'all below' if below else 'NOT all below'}); with the "
            f"inertia-relieved axial load instead of the tip load: {ax0:.4f} at t = 0"
        )
    claims.append(
        Claim(
            "effective (thrust-softened) frequency below natural (Figs. 7-8)",
            "solid curve below dashed curve",
            "; ".join(parts),
            (
                f"yes, with the {rig.options.geometric_stiffness} geometric stiffness "
                "(erratum 2: the printed sign would stiffen). After burnout (no thrust) "
                "the two coincide"
            )
            if ok
            else "no",
        )
    )

    # 4. rigid-flexible difference grows with flexibility
    # compare where all three are still under control (the physical model tumbles)
    lost_times = [r.loss_of_control_s for r in (rig, low, high) if r.loss_of_control_s]
    t_cmp = min([settings.t_end, rig.t_reached, low.t_reached, high.t_reached, *lost_times])
    rows, ok = [], True
    for col, name, scale, unit in (
        ("theta1_rad", "pitch", 180 / math.pi, "deg"),
        ("y_m", "height", 1.0, "m"),
        ("x_m", "downrange", 1.0, "m"),
    ):
        r0 = _at(rig, col, t_cmp)
        dl = abs(_at(low, col, t_cmp) - r0) * scale
        dh = abs(_at(high, col, t_cmp) - r0) * scale
        ok &= dh > dl
        rows.append(f"{name}: |low - rigid| = {dl:.4g} {unit}, |high - rigid| = {dh:.4g} {unit}")
    claims.append(
        Claim(
            f"rigid-flexible difference grows with flexibility (Figs. 3-5), at t = {t_cmp:g} s",
            "small for low, noticeable/significant for high flexibility",
            "; ".join(rows),
            "yes, for pitch, height and downrange" if ok else "no (see values)",
        )
    )

    # 5. deflection sign
    tr = trh
    lost = high.loss_of_control_s
    sel = (tr.t > 0) & (tr["theta2_rad"] > 0)
    if lost is not None:
        sel &= tr.t < lost
    tip, mid = tr["tip_defl_m"][sel], tr["mid_defl_m"][sel]
    tip_neg, mid_neg = float(np.mean(tip < 0)), float(np.mean(mid < 0))
    neg_t = tr.t[(tr.t > 0) & (tr["theta2_rad"] < 0)]
    both = tip_neg == 1.0 and mid_neg == 1.0
    claims.append(
        Claim(
            "tip and mid deflection negative for a positive nozzle angle (Fig. 6)",
            "negative",
            f"of the {sel.sum()} samples with theta2 > 0"
            f"{f' before loss of control at {lost:g} s' if lost is not None else ''}: tip < 0 in "
            f"{100 * tip_neg:.1f} %, mid < 0 in {100 * mid_neg:.1f} %; tip range "
            f"[{tip.min():.4g}, {tip.max():.4g}] m, mid range [{mid.min():.4g}, "
            f"{mid.max():.4g}] m"
            + (
                f"; theta2 itself is negative for {neg_t[0]:.2f} < t < {neg_t[-1]:.2f} s "
                "(Eq. 70), and the deflection stays negative there"
                if neg_t.size and np.all(tr["tip_defl_m"][np.isin(tr.t, neg_t)] < 0)
                else ""
            ),
            "yes: the lateral thrust accelerates the body and its distributed inertia bends "
            "it backwards"
            if both
            else "no: our model disagrees for part of the flight (values at left)",
        )
    )

    # 6. gimbal torque
    tau = tr["gimbal_torque_Nm"]
    sel = _burning(tr)
    if lost is not None:
        sel &= tr.t < lost
    k_max = int(np.argmax(np.abs(np.where(sel, tau, 0.0))))
    tau_r = rig.trajectory["gimbal_torque_Nm"]
    sel_r = _burning(rig.trajectory)
    if rig.loss_of_control_s is not None:
        sel_r &= rig.trajectory.t < rig.loss_of_control_s
    claims.append(
        Claim(
            "gimbal torque history, high flexibility (Fig. 9)",
            "plotted only; no values stated",
            f"torque of the body on the nozzle about +z during the burn: min {tau[sel].min():.4g}"
            f" N m, max {tau[sel].max():.4g} N m (largest |tau| {abs(tau[k_max]):.4g} N m = "
            f"{abs(tau[k_max]) / (units.LBF * units.FT):.4g} lbf ft at t = {tr.t[k_max]:.2f} s);"
            f" at t = {tr.t[-1]:g} s: {tau[-1]:.4g} N m. Rigid rocket for comparison: min "
            f"{tau_r[sel_r].min():.4g}, max {tau_r[sel_r].max():.4g} N m; the difference is the "
            "elastic oscillation excited by the gimbal-rate jumps",
            "not comparable numerically; sign: Eq. 72 gives -tau (erratum 4). The rate jumps "
            "of Eqs. 69-70 at t = 0 and 10 s need torque impulses, which are not in the "
            "samples (erratum 6)",
        )
    )
    return claims


# -- sensitivity -------------------------------------------------------------------------------

#: (label, description of the change, model-option overrides, alpha-unit switch)
_SWITCHES: tuple[tuple[str, str, dict[str, str], bool], ...] = (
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
        k: tuple(math.degrees(_at(r, "theta1_rad", t)) for t in times) for k, r in runs.items()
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
    for label, change, overrides, alpha_switch in _SWITCHES:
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


@dataclass(frozen=True)
class TumbleRow:
    """Rigid rocket, ``paper`` set with one thrust path and one aerodynamic moment form."""

    thrust_path: str
    aero: str
    times: tuple[float, ...]
    pitch_deg: tuple[float, ...]
    lost_s: float | None


#: (thrust_path, aero) combinations of :func:`tumble_study`.
TUMBLE_GRID: tuple[tuple[str, str], ...] = tuple(
    (tp, ae) for tp in ("centroid", "gimbal") for ae in ("printed", "normal_force", "off")
)


def tumble_study(
    vehicle: Vehicle,
    *,
    t_end: float = 70.0,
    output_dt: float = 0.5,
    times: Sequence[float] = SENSITIVITY_TIMES,
    tick: Callable[[str], None] | None = None,
) -> list[TumbleRow]:
    """Which options make the open-loop rocket tumble: thrust path x aerodynamic moment form.

    The rigid vehicle with the ``paper`` set, for every combination of :data:`TUMBLE_GRID`.

    Parameters
    ----------
    vehicle : the rigid vehicle.
    t_end, output_dt : as for :func:`run_case` (s).
    times : probe times for the pitch (s).
    tick : progress callback.

    Returns
    -------
    list of TumbleRow
    """
    times = tuple(t for t in times if t <= t_end + 1e-9) or (t_end,)
    rows = []
    for tp, ae in TUMBLE_GRID:
        opts = replace(model_options("paper", thrust_path=tp, aero=ae), name=f"paper+{tp},{ae}")
        run = run_case("rigid", vehicle, opts, t_end=t_end, output_dt=output_dt)
        pitch = tuple(math.degrees(_at(run, "theta1_rad", t)) for t in times)
        rows.append(TumbleRow(tp, ae, times, pitch, run.loss_of_control_s))
        if tick:
            tick(f"tumble study {tp}/{ae}")
    return rows


def _with_alpha_unit(v: Vehicle, unit: str) -> Vehicle:
    return replace(v, aero=replace(v.aero, alpha_unit=unit))


# -- figures -----------------------------------------------------------------------------------

_STYLE = {
    "rigid": {"color": "black", "linestyle": "-", "linewidth": 1.6},
    "low_flex": {"color": "tab:blue", "linestyle": "--", "linewidth": 1.6},
    "high_flex": {"color": "tab:red", "linestyle": "-.", "linewidth": 1.6},
}


def _subtitle(runs: dict[str, CaseRun], settings: ReproduceSettings, imperial: bool) -> str:
    v = runs["high_flex"].vehicle
    src = "from EI" if v.body.frequency_source == "from_ei" else "calibrated to stated values"
    return (
        f"flexrocket: model '{settings.model}', frequencies {src}, alpha in "
        f"{v.aero.alpha_unit}, SI units" + (" (paper's unit on the right axis)" if imperial else "")
    )


def _zoom_time(runs: dict[str, CaseRun], keys: Sequence[str], t_end: float) -> float | None:
    """End of the zoomed time window when a case lost control, else None."""
    lost = [runs[k].loss_of_control_s for k in keys if runs[k].loss_of_control_s is not None]
    if not lost:
        return None
    return min(t_end, max(2.0 * max(lost), 1.0))


def _new_figure(
    number: int,
    runs: dict[str, CaseRun],
    settings: ReproduceSettings,
    *,
    imperial: bool = True,
    zoom: float | None = None,
) -> tuple[Any, list[Any]]:
    """A figure with the paper's caption; one axis, or two (full run, zoom) when ``zoom``."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ReproduceError("figures need matplotlib: pip install 'flexrocket[plot]'") from err
    fig = Figure(figsize=(8.0, 5.0 if zoom is None else 8.0), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    caption = textwrap.fill(f"Fig. {number}  {FIGURES[number][1]}", 80)
    fig.suptitle(caption, fontsize=11, fontweight="bold")
    axes = [
        fig.add_subplot(1 if zoom is None else 2, 1, i + 1) for i in range(1 + (zoom is not None))
    ]
    axes[0].set_title(_subtitle(runs, settings, imperial), fontsize=8, color="0.35")
    if zoom is not None:
        axes[1].set_title(
            f"zoom: the first {zoom:.1f} s, up to and after the loss of control",
            fontsize=8,
            color="0.35",
        )
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("time t (s)")
        ax.set_xlim(-0.02 * settings.t_end, 1.02 * settings.t_end)
    if zoom is not None:
        axes[1].set_xlim(0.0, zoom)
    return fig, axes


def _autoscale_y(ax: Any, t_max: float) -> None:
    """Fit the y-limits to the data of ``ax`` with t <= t_max."""
    lo, hi = math.inf, -math.inf
    for line in ax.get_lines():
        x = np.asarray(line.get_xdata(), dtype=float)
        y = np.asarray(line.get_ydata(), dtype=float)
        sel = (x <= t_max) & np.isfinite(y)
        if sel.any():
            lo, hi = min(lo, float(y[sel].min())), max(hi, float(y[sel].max()))
    if math.isfinite(lo):
        pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
        ax.set_ylim(lo - pad, hi + pad)


def _secondary(ax: Any, factor: float, label: str) -> None:
    """Right axis showing the left axis divided by ``factor`` (SI per imperial unit)."""
    sec = ax.secondary_yaxis("right", functions=(lambda v: v / factor, lambda v: v * factor))
    sec.set_ylabel(label)


def _mark_loss(ax: Any, runs: dict[str, CaseRun], keys: Sequence[str]) -> None:
    """Vertical line at each loss of control (cases within 0.5 s share one line)."""
    events = sorted(
        (runs[k].loss_of_control_s, k) for k in keys if runs[k].loss_of_control_s is not None
    )
    groups: list[list[tuple[float, str]]] = []
    for ev in events:
        if groups and ev[0] - groups[-1][0][0] < 0.5:
            groups[-1].append(ev)
        else:
            groups.append([ev])
    for g in groups:
        t0 = g[0][0]
        color = _STYLE[g[0][1]]["color"] if len(g) == 1 else "0.3"
        ax.axvline(t0, color=color, linestyle=":", linewidth=1.2)
        names = ", ".join(f"{k} {t:.1f} s" for t, k in g)
        ax.text(
            t0,
            0.98,
            f" control lost: {names}",
            rotation=90,
            va="top",
            ha="right",
            fontsize=7,
            color=color,
            transform=ax.get_xaxis_transform(),
        )


def _finish(
    axes: list[Any],
    zoom: float | None,
    ylabel: str,
    sec: tuple[float, str] | None,
    legend_loc: str = "best",
) -> None:
    for ax in axes:
        ax.set_ylabel(ylabel)
        if sec is not None:
            _secondary(ax, *sec)
    axes[0].legend(fontsize=8, loc=legend_loc)
    if zoom is not None:
        _autoscale_y(axes[1], zoom)


def _three_model_figure(
    number: int,
    column: str,
    ylabel: str,
    sec: tuple[float, str],
    runs: dict[str, CaseRun],
    settings: ReproduceSettings,
) -> Any:
    keys = [c.key for c in CASES]
    zoom = _zoom_time(runs, keys, settings.t_end)
    fig, axes = _new_figure(number, runs, settings, zoom=zoom)
    for ax in axes:
        for case in CASES:
            run = runs[case.key]
            tr = run.trajectory
            label = case.label
            if run.diverged_at is not None:
                label += f" (simulation stops at {run.t_reached:.1f} s)"
            ax.plot(tr.t, tr[column], label=label, **_STYLE[case.key])
        _mark_loss(ax, runs, keys)
    _finish(axes, zoom, ylabel, sec)
    return fig


def make_figures(
    runs: dict[str, CaseRun],
    out_dir: Path,
    settings: ReproduceSettings,
    tick: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write Figs. 2-9 as PNG files into ``out_dir``.

    When a case lost control (``physical`` model), each figure that shows it gets a second
    panel zoomed on the first seconds.

    Parameters
    ----------
    runs : case key -> run.
    out_dir : directory (exists).
    settings : the run's settings (for the subtitle and time axis).
    tick : called after every figure (progress).

    Returns
    -------
    list of Path
        The written files, in figure order.
    """
    deg = math.pi / 180.0
    lbf_ft = units.LBF * units.FT
    high, low = runs["high_flex"], runs["low_flex"]
    figs: dict[int, Any] = {}

    # Fig. 2: the input, Eqs. 69-70, and the simulated nozzle angle
    fig, axes = _new_figure(2, runs, settings)
    t = np.linspace(0.0, settings.t_end, 2001)
    tr = high.trajectory
    for ax in axes:
        ax.plot(t, paper_gimbal().angle(t), color="black", label="Eqs. 69-70 (prescribed)")
        ax.plot(
            tr.t,
            tr["theta2_rad"],
            color="tab:red",
            linestyle="--",
            label="simulated (high flexibility)",
        )
    _finish(axes, None, "nozzle angle theta2 (rad)", (deg, "theta2 (deg)"))
    figs[2] = fig

    figs[3] = _three_model_figure(
        3, "y_m", "height Y (m)", (units.FT, "height (ft)"), runs, settings
    )
    figs[4] = _three_model_figure(
        4,
        "x_m",
        "horizontal displacement X (m)",
        (units.FT, "horizontal displacement (ft)"),
        runs,
        settings,
    )
    figs[5] = _three_model_figure(
        5, "theta1_rad", "pitch angle theta1 (rad)", (deg, "pitch angle (deg)"), runs, settings
    )

    # Fig. 6: deflections of the high-flexibility model
    zoom = _zoom_time(runs, ["high_flex"], settings.t_end)
    fig, axes = _new_figure(6, runs, settings, zoom=zoom)
    tr = high.trajectory
    neg = tr["theta2_rad"] < 0
    for ax in axes:
        ax.plot(tr.t, tr["tip_defl_m"], color="tab:red", label="tip, x = L")
        ax.plot(tr.t, tr["mid_defl_m"], color="tab:blue", linestyle="--", label="midpoint, x = L/2")
        if neg.any():
            ax.fill_between(
                tr.t,
                0,
                1,
                where=neg,
                color="0.85",
                transform=ax.get_xaxis_transform(),
                label="nozzle angle theta2 < 0",
            )
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        _mark_loss(ax, runs, ["high_flex"])
    _finish(axes, zoom, "deflection (m)", (units.FT, "deflection (ft)"))
    figs[6] = fig

    # Figs. 7-8: first-mode frequency, natural (mass loss only) and effective (with thrust)
    f_low = low.vehicle.body.stated_frequencies_hz
    for number, run, stated, stated_label in (
        (7, high, PAPER_STATED_HZ[0], f"paper's stated initial f1 = {PAPER_STATED_HZ[0]} Hz"),
        (
            8,
            low,
            f_low[0] if f_low else math.nan,
            "vehicle file's stated f1 (1.05 Hz x sqrt(36), not printed in the paper)",
        ),
    ):
        fig, axes = _new_figure(number, runs, settings, imperial=False)
        ax = axes[0]
        tr = run.trajectory
        burn = tr.t < float(tr.params[ix.TBURN])
        ax.plot(tr.t, tr["f1_nat_hz"], "k--", label="mass loss only (natural, f1_nat_hz)")
        ax.plot(
            tr.t[burn],
            tr["f1_eff_hz"][burn],
            "k-",
            label="mass loss and thrust (effective, f1_eff_hz)",
        )
        if not burn.all():
            ax.plot(
                tr.t[~burn],
                tr["f1_eff_hz"][~burn],
                "ko",
                markerfacecolor="none",
                label="effective at burnout (thrust off: equals natural)",
            )
        if math.isfinite(stated):
            ax.plot([0.0], [stated], "o", color="tab:orange", label=stated_label)
        _mark_loss(ax, runs, [run.key])
        _finish(axes, None, "first-mode frequency (Hz)", None, legend_loc="lower right")
        figs[number] = fig

    # Fig. 9: gimbal torque, high flexibility
    zoom = _zoom_time(runs, ["high_flex"], settings.t_end)
    fig, axes = _new_figure(9, runs, settings, zoom=zoom)
    tr = high.trajectory
    for ax in axes:
        ax.plot(
            tr.t,
            tr["gimbal_torque_Nm"],
            color="tab:red",
            label="torque of the body on the nozzle, about +z (Eq. 72 gives its negative)",
        )
        _mark_loss(ax, runs, ["high_flex"])
    _finish(axes, zoom, "gimbal torque (N m)", (lbf_ft, "gimbal torque (lbf ft)"))
    figs[9] = fig

    paths = []
    for number in sorted(figs):
        path = out_dir / FIGURES[number][0]
        figs[number].savefig(path)
        paths.append(path)
        if tick:
            tick(f"figure {number}")
    return paths


# -- report ------------------------------------------------------------------------------------

#: Deviations from the printed equations (documentation; derivations in docs/paper-notes.md).
ERRATA: tuple[str, ...] = (
    "Eq. 65, Z1 row 2: m1(w2^2 - th2dot^2) q2 -> m1(w2^2 - th1dot^2) q2 (centrifugal "
    "softening from the body rate; erratum 1).",
    "Eq. 65 geometric stiffness: the printed +6 mdot Ve/(5L) phi_i(L) phi_j(L) stiffens (mdot "
    "Ve = +T); implemented -(6T/(5L)) phi_i(L) phi_j(L) (erratum 2).",
    "Eq. A4: + M2 Pi mu^-1 tau, not minus (erratum 3).",
    "Eq. 72 returns -tau; we report tau, the torque of the body on the nozzle about +z "
    "(erratum 4).",
    "Appendix step 4 refers to Eq. 53, not 54; Eq. 32's m sum is (mdot/n) sum; Eq. 43 is "
    "reconstructed (erratum 5).",
    "Eqs. 69-70: the gimbal rate jumps at t = 0 and 10 s; integration restarts there, the "
    "torque impulses are not sampled (erratum 6).",
    "Initial conditions are not stated: vertical, at rest, Y = 0, q = 0; Q = 2425 lb/ft^2 is "
    "unused (erratum 7).",
    "The stated 1.05 and 6.6 Hz do not follow from EI, m1, L (0.6129 and 3.8408 Hz); both are "
    "supported (--freq) (erratum 8).",
    "Uniform mass loss: constant modal stiffness, w_i^2 = k_i/m1(t) (erratum 9).",
    "Eq. 71 (kinematics) is missing: Xdot = u1 cos th1 - u2 sin th1, Ydot = u1 sin th1 + u2 "
    "cos th1; alpha = atan2(u2, u1).",
    "J1 is undefined in the paper: J1 = m1 L^2/3 + m1 |q|^2 (Eq. 27 with the deformation "
    "term), and X1 row 3 carries the 2 w m1 q.qdot term (d(J1)/dt w) that printed Eq. 62 "
    "drops.",
    "The angle-of-attack unit is not stated; default deg (Cy slope ~2.4 per rad, a slender "
    "body); rad is an option (--alpha-unit).",
    "The normal_force aerodynamic form (physical set only) needs a centre of pressure; "
    "0.75 L = 45 ft is assumed (not in the paper).",
    "Burnout at 70 s (39 slug/s x 70 s = 2730 slug of propellant) is an assumption; the "
    "derived columns of the last sample, t = 70 s (thrust_N, f1_eff_hz), use the thrust-off "
    "value.",
)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("flexrocket", "numpy", "scipy", "numba", "matplotlib", "PyYAML", "tqdm"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    from .dynamics._jit import HAVE_NUMBA

    out["jit"] = "numba" if HAVE_NUMBA else "python (no numba)"
    return out


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(h.replace("|", "\\|") for h in header) + " |"]
    lines.append("|" + "---|" * len(header))
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _physical_explanation(runs: dict[str, CaseRun]) -> list[str]:
    """Numbers for the 'why does the physical model tumble' paragraph, from the vehicle."""
    v = runs["rigid"].vehicle
    m1, m2, L = v.body.mass_kg, v.nozzle.mass_kg, v.body.length_m
    r2, J2, T = v.nozzle.cg_aft_of_gimbal_m, v.nozzle.inertia_about_gimbal_kgm2, v.thrust_N
    M = m1 + m2
    l_cg = (0.5 * m1 * L - m2 * r2) / M  # mass centre forward of O
    i_cg = m1 * L**2 / 3 + J2 - M * l_cg**2
    th2 = float(paper_gimbal().angle(np.array(10.0)))
    m_phys = T * l_cg * math.sin(th2)
    m_paper = T * (0.5 * L - l_cg) * math.sin(th2)
    acc = m_phys / i_cg
    return [
        f"At lift-off the mass centre is l_cg = {l_cg:.3f} m forward of the gimbal point O, "
        f"the pitch inertia about it is {i_cg:.4g} kg m^2 and T = {T:.5g} N.",
        f"With the thrust through O (physical), theta2 = {math.degrees(th2):.2f} deg (its value "
        f"at 10 s) gives a moment about the mass centre T l_cg sin(theta2) = {m_phys:.4g} N m, "
        f"a pitch acceleration of {acc:.3f} rad/s^2: one radian in about "
        f"{math.sqrt(2 / acc):.1f} s.",
        f"With the thrust at the centroid (L/2, w(L/2)) of the burning particles (paper, "
        f"Eq. 62) its line of action passes only {0.5 * L - l_cg:.3f} m from the mass centre: "
        f"{m_paper:.4g} N m, {m_phys / m_paper:.0f} times less. That is why the paper's "
        "open-loop flight is smooth and the physical one tumbles: a gimballed engine steers "
        "the rocket, and the open-loop profile needs a controller around it.",
    ]


def _report(
    runs: dict[str, CaseRun],
    claims: list[Claim],
    sens: list[SensitivityRow],
    tumble: list[TumbleRow],
    settings: ReproduceSettings,
    command: str,
    wall: dict[str, float],
) -> str:
    opts = runs["rigid"].options
    v = runs["high_flex"].vehicle
    L: list[str] = []
    L.append("# Reproduction of Banerjee's flexible-rocket example (Figs. 2-9)\n")
    L.append(f"Command: `{command}`\n")
    L.append(
        f"Model option set `{settings.model}`, frequencies `{v.body.frequency_source}` "
        f"(`--freq {settings.freq}`), angle of attack in `{v.aero.alpha_unit}`, "
        f"gimbal profile Eqs. 69-70, {settings.t_end:g} s from rest, vertical, on the ground. "
        "Errata, derivations and decisions: `docs/paper-notes.md` in the repository.\n"
    )

    L.append("## Runs\n")
    rows = []
    for case in CASES:
        r = runs[case.key]
        tr = r.trajectory
        lost = r.loss_of_control_s
        rows.append(
            [
                f"`{case.key}.csv`",
                case.label,
                f"{r.vehicle.body.bending_stiffness_Nm2:.4g}" if r.vehicle.body.n_modes else "-",
                f"{r.t_reached:g}",
                f"{tr['y_m'][-1]:.1f}",
                f"{tr['x_m'][-1]:.1f}",
                f"{math.degrees(tr['theta1_rad'][-1]):.3f}",
                f"{tr.meta['dt_s']:.3g}",
                "completed" if lost is None else f"control lost at {lost:.2f} s",
            ]
        )
    L.append(
        _md_table(
            [
                "file",
                "model",
                "EI (N m^2)",
                "t end (s)",
                "height (m)",
                "downrange (m)",
                "pitch (deg)",
                "RK4 step (s)",
                "status",
            ],
            rows,
        )
    )
    L.append("")

    if any(r.diverged_at is not None or r.loss_of_control_s is not None for r in runs.values()):
        L.append("## Loss of control\n")
        L.append(
            "With this option set the open-loop gimbal profile does not fly the rocket: it "
            "tumbles. Loss of control is the first time the nose falls below the horizon "
            "(theta1 outside [0, 180] deg) or the simulation diverges, whichever comes first. "
            "A diverged run (a modal coordinate larger than the body, or a non-finite state) is "
            "re-run to one output sample before the divergence, and its CSV ends there.\n"
        )
        rows = []
        for case in CASES:
            r = runs[case.key]
            tr = r.trajectory
            below = _first_time(tr.t, (tr.t > 1.0) & (tr["y_m"] < 0))
            big_alpha = _first_time(tr.t, np.abs(tr["alpha_rad"]) > math.radians(10))
            rows.append(
                [
                    case.key,
                    _opt(r.loss_of_control_s),
                    _opt(big_alpha),
                    _opt(below),
                    _opt(r.diverged_at),
                    r.message or "-",
                ]
            )
        L.append(
            _md_table(
                [
                    "case",
                    "control lost (s)",
                    "|alpha| > 10 deg (s)",
                    "height < 0 (s, no ground model)",
                    "simulation diverged (s)",
                    "message",
                ],
                rows,
            )
        )
        L.append("")
        L.append(
            "Why: the thrust acts through the gimbal point O, so a nozzle angle turns the "
            "whole rocket. See 'Thrust through the gimbal' below for the numbers and for which "
            "options make the difference.\n"
        )

    L.append("## The paper's stated results against ours\n")
    L.append("Every entry of the 'ours' column is computed from the simulated data of this run.\n")
    L.append(
        _md_table(
            ["result", "paper", "ours", "agrees?"],
            [[c.topic, c.paper, c.ours, c.verdict] for c in claims],
        )
    )
    L.append("")

    L.append("## Figures\n")
    for number, (name, caption) in FIGURES.items():
        L.append(f"- Fig. {number}: [`{name}`]({name}) - {caption}")
    L.append("")

    if sens:
        L.append("## Sensitivity: which options of the `paper` set drive the difference\n")
        L.append(
            "One option of the `paper` set switched at a time (same vehicles, frequency source "
            "and gimbal profile). Pitch theta1 in degrees. The baseline row is the runs above"
            + ("" if settings.model == "paper" else " re-simulated with the `paper` set")
            + f"; the other runs use an output spacing of {settings.sensitivity_output_dt:g} s "
            "(the RK4 step is unchanged, only fewer samples are stored). 'lost t' marks a run "
            "that lost control (see above for the definition) before the probe time.\n"
        )
        times = sens[0].times
        header = ["option switched"]
        for t in times:
            header += [f"rigid {t:g} s", f"low {t:g} s", f"high {t:g} s", f"high-rigid {t:g} s"]
        rows = []
        for s in sens:
            row = [s.change]
            for k, t in enumerate(times):
                vals = {key: s.pitch_deg[key][k] for key in ("rigid", "low_flex", "high_flex")}
                for key in ("rigid", "low_flex", "high_flex"):
                    row.append(_pitch_cell(vals[key], s.lost_s[key], t))
                d = vals["high_flex"] - vals["rigid"]
                lost = [s.lost_s[x] for x in ("rigid", "high_flex") if s.lost_s[x] is not None]
                row.append(
                    "n/a" if not math.isfinite(d) or (lost and min(lost) <= t) else f"{d:+.3f}"
                )
            rows.append(row)
        L.append(_md_table(header, rows))
        L.append("")
        L += _sensitivity_summary(sens)
        L.append("")

    L += _tumble_section(tumble, runs)
    L.append("## Option set used\n")
    L.append(_md_table(["option", "value"], [[k, f"`{v}`"] for k, v in to_dict(opts).items()]))
    L.append("")
    L.append(
        f"Vehicle fields that are not in the paper: aero.alpha_unit = `{v.aero.alpha_unit}`, "
        f"aero.center_of_pressure_m = {v.aero.center_of_pressure_m:g} m (normal_force form "
        f"only), propulsion.burn_time_s = {v.propulsion.burn_time_s:g} s, "
        f"body.frequency_source = `{v.body.frequency_source}`. The full resolved configuration, "
        "command line and library versions are in `config.yaml`.\n"
    )

    L.append("## Deviations from the printed equations\n")
    L += [f"{i}. {e}" for i, e in enumerate(ERRATA, 1)]
    L.append("")

    L.append("## Cost\n")
    L.append(_md_table(["step", "wall time (s)"], [[k, f"{v:.2f}"] for k, v in wall.items()]))
    L.append("")
    return "\n".join(L)


def _tumble_section(tumble: list[TumbleRow], runs: dict[str, CaseRun]) -> list[str]:
    """The thrust-path explanation, and the thrust path x aero table when computed."""
    L = ["## Thrust through the gimbal: why the open-loop profile flies only in the paper\n"]
    L += [f"- {s}" for s in _physical_explanation(runs)]
    L.append("")
    if not tumble:
        return L
    L.append(
        "Rigid rocket, `paper` set, gimbal profile of Eqs. 69-70, with each thrust path and "
        "aerodynamic moment form (pitch in deg; 'lost' as defined under 'Loss of control': "
        "nose below the horizon or diverged):\n"
    )
    times = tumble[0].times
    header = ["thrust_path", "aero"] + [f"pitch {t:g} s" for t in times] + ["control lost (s)"]
    rows = []
    for r in tumble:
        cells = [_pitch_cell(p, r.lost_s, t) for p, t in zip(r.pitch_deg, times)]
        rows.append([r.thrust_path, r.aero, *cells, _opt(r.lost_s)])
    L.append(_md_table(header, rows))
    L.append("")
    by = {(r.thrust_path, r.aero): r for r in tumble}
    g_off, g_pr = by[("gimbal", "off")], by[("gimbal", "printed")]
    if g_off.lost_s is not None:
        L.append(
            f"- Without aerodynamics, the thrust through O tumbles the rocket (control lost at "
            f"{g_off.lost_s:.1f} s); the thrust at the centroid "
            + (
                f"keeps it up for longer ({by[('centroid', 'off')].lost_s:.1f} s)."
                if by[("centroid", "off")].lost_s is not None
                else "does not."
            )
        )
    if g_pr.lost_s is None:
        L.append(
            "- With the printed aerodynamic moment qbar As (Lm Cm + 0.0212 L alpha), Cm = 0.149 "
            "alpha > 0 is a strong weathercock (restoring) moment when alpha is in degrees; it "
            f"keeps even the thrust-through-O rocket nose-up (pitch {g_pr.pitch_deg[-1]:.1f} deg "
            f"at {times[-1]:g} s): it pitches over but does not tumble."
        )
    nf = by[("gimbal", "normal_force")]
    if nf.lost_s is not None:
        L.append(
            "- With the normal force Cy = -0.0425 alpha at the assumed centre of pressure "
            f"0.75 L (forward of the mass centre, so destabilising) it tumbles at "
            f"{nf.lost_s:.1f} s; for a rigid rocket that is the `physical` set."
        )
    L.append("")
    return L


def _opt(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def _pitch_cell(value: float, lost: float | None, t: float) -> str:
    if lost is not None and lost <= t:
        return f"lost {lost:.1f} s"
    return _fmt(value)


def _sensitivity_summary(sens: list[SensitivityRow]) -> list[str]:
    """Computed one-line conclusions: which switch moves high-minus-rigid the most."""
    base = sens[0]
    k = len(base.times) - 1
    t = base.times[k]

    def diff(s: SensitivityRow) -> float:
        lost = [s.lost_s[x] for x in ("rigid", "high_flex") if s.lost_s[x] is not None]
        if lost and min(lost) <= t:
            return math.nan
        return s.pitch_deg["high_flex"][k] - s.pitch_deg["rigid"][k]

    d0 = diff(base)
    out = [f"- Baseline high-minus-rigid pitch at {t:g} s: {d0:+.3f} deg."]
    moved = []
    for s in sens[1:]:
        d = diff(s)
        if math.isfinite(d):
            moved.append((abs(d - d0), s, d))
        else:
            lost = min(x for x in s.lost_s.values() if x is not None)
            out.append(f"- {s.change}: the rocket loses control (first at {lost:.1f} s).")
    for _, s, d in sorted(moved, key=lambda m: -m[0]):
        share = 100 * (d0 - d) / d0 if d0 else math.nan
        if share > 100:
            effect = f"removes all of the baseline difference and reverses it ({share:.0f} %)"
        elif share > 0:
            effect = f"removes {share:.0f} % of the baseline difference"
        else:
            effect = f"adds {-share:.0f} % to the baseline difference"
        rigid_shift = s.pitch_deg["rigid"][k] - base.pitch_deg["rigid"][k]
        out.append(
            f"- {s.change}: high-minus-rigid {d:+.3f} deg; {effect}"
            + (
                f"; the rigid rocket's own pitch moves by {rigid_shift:+.2f} deg, so this "
                "switch changes the whole flight, not only the flexible part."
                if abs(rigid_shift) > 1.0
                else "."
            )
        )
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


def _write_text(path: Path, text: str) -> Path:
    return write_atomic(path, text)


def _file_mode() -> int:
    """Permission bits an ordinary ``open(..., "w")`` would give under the current umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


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
    n_sens = (len(_SWITCHES) + 1 + (settings.model != "paper")) * len(CASES)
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
            _write_text(stage / "config.yaml", dump_yaml(config))
            wall["total"] = time.perf_counter() - t_start
            report = _report(runs, claims, sens, tumble, settings, command, wall)
            _write_text(stage / "report.md", report)
            tick("report")

        # move into place: data first, report last
        names = [f"{c.key}.csv" for c in CASES] + ["config.yaml"]
        names += [p.name for p in fig_paths] + ["report.md"]
        files = []
        mode = _file_mode()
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
