"""The paper's three cases, the run settings, and one simulated (possibly truncated) case."""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics.params import ModelOptions, Vehicle
from flexrocket_env.dynamics.simulate import SimulationDiverged, Trajectory, simulate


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


def value_at(run: CaseRun, column: str, t: float) -> float:
    """Value of the trajectory column ``column`` at time ``t`` (s), linearly interpolated; NaN
    beyond the end of the run."""
    tr = run.trajectory
    if t > tr.t[-1] + 1e-9:
        return math.nan
    return float(np.interp(t, tr.t, tr[column]))
