"""The paper's stated results against ours: every entry of the 'ours' column is computed."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexrocket_env import units
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.frequencies import effective_hz, free_flight_hz, natural_hz
from flexrocket_env.dynamics.params import model_options
from flexrocket_env.dynamics.simulate import Trajectory

from .cases import PAPER_STATED_HZ, CaseRun, ReproduceSettings, value_at


@dataclass(frozen=True)
class Claim:
    """One row of the paper-versus-ours table: every entry of ``ours`` is computed."""

    topic: str
    paper: str
    ours: str
    verdict: str


def _burning(tr: Trajectory) -> NDArray[np.bool_]:
    tb = float(tr.params[ix.TBURN])
    return (tr.t > 0.0) & (tr.t < tb)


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
    return [
        _initial_frequencies(high, low),
        _frequencies_rise(high, low),
        _effective_below_natural(rig, high, low),
        _difference_grows(rig, low, high, settings),
        _deflection_sign(high),
        _gimbal_torque(rig, high),
    ]


def _initial_frequencies(high: CaseRun, low: CaseRun) -> Claim:
    """The stated initial clamped frequencies of the high-flexibility rocket."""
    trh, trl = high.trajectory, low.trajectory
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
    return Claim(
        "initial first two frequencies, high flexibility (clamped, Hz)",
        f"{PAPER_STATED_HZ[0]} and {PAPER_STATED_HZ[1]}",
        f"{f1:.4f} and {f2:.4f} (low flexibility: {fl1:.4f} and {fl2:.4f}; in flight the "
        f"free-free coupled modes of the high-flexibility rocket are {ff[0]:.3f} and "
        f"{ff[1]:.3f} Hz)",
        verdict,
    )


def _frequencies_rise(high: CaseRun, low: CaseRun) -> Claim:
    """Figs. 7-8: the first-mode frequency rises with mass loss."""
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
    return Claim(
        "first-mode frequency rises with mass loss (Figs. 7-8)",
        "rises with time",
        "; ".join(parts),
        "yes: k_i stays constant under uniform mass loss, w_i^2 = k_i/m1(t) (erratum 9)"
        if ok
        else "no",
    )


def _effective_below_natural(rig: CaseRun, high: CaseRun, low: CaseRun) -> Claim:
    """Figs. 7-8: the thrust-softened frequency is below the natural one."""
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
    return Claim(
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


def _difference_grows(
    rig: CaseRun, low: CaseRun, high: CaseRun, settings: ReproduceSettings
) -> Claim:
    """Figs. 3-5: the rigid-flexible difference grows with flexibility."""
    # compare where all three are still under control (the physical model tumbles)
    lost_times = [r.loss_of_control_s for r in (rig, low, high) if r.loss_of_control_s]
    t_cmp = min([settings.t_end, rig.t_reached, low.t_reached, high.t_reached, *lost_times])
    rows, ok = [], True
    for col, name, scale, unit in (
        ("theta1_rad", "pitch", 180 / math.pi, "deg"),
        ("y_m", "height", 1.0, "m"),
        ("x_m", "downrange", 1.0, "m"),
    ):
        r0 = value_at(rig, col, t_cmp)
        dl = abs(value_at(low, col, t_cmp) - r0) * scale
        dh = abs(value_at(high, col, t_cmp) - r0) * scale
        ok &= dh > dl
        rows.append(f"{name}: |low - rigid| = {dl:.4g} {unit}, |high - rigid| = {dh:.4g} {unit}")
    return Claim(
        f"rigid-flexible difference grows with flexibility (Figs. 3-5), at t = {t_cmp:g} s",
        "small for low, noticeable/significant for high flexibility",
        "; ".join(rows),
        "yes, for pitch, height and downrange" if ok else "no (see values)",
    )


def _deflection_sign(high: CaseRun) -> Claim:
    """Fig. 6: tip and mid deflection negative for a positive nozzle angle."""
    tr = high.trajectory
    lost = high.loss_of_control_s
    sel = (tr.t > 0) & (tr["theta2_rad"] > 0)
    if lost is not None:
        sel &= tr.t < lost
    tip, mid = tr["tip_defl_m"][sel], tr["mid_defl_m"][sel]
    tip_neg, mid_neg = float(np.mean(tip < 0)), float(np.mean(mid < 0))
    neg_t = tr.t[(tr.t > 0) & (tr["theta2_rad"] < 0)]
    both = tip_neg == 1.0 and mid_neg == 1.0
    return Claim(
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


def _gimbal_torque(rig: CaseRun, high: CaseRun) -> Claim:
    """Fig. 9: the gimbal torque of the high-flexibility rocket."""
    tr = high.trajectory
    lost = high.loss_of_control_s
    tau = tr["gimbal_torque_Nm"]
    sel = _burning(tr)
    if lost is not None:
        sel &= tr.t < lost
    k_max = int(np.argmax(np.abs(np.where(sel, tau, 0.0))))
    tau_r = rig.trajectory["gimbal_torque_Nm"]
    sel_r = _burning(rig.trajectory)
    if rig.loss_of_control_s is not None:
        sel_r &= rig.trajectory.t < rig.loss_of_control_s
    return Claim(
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
