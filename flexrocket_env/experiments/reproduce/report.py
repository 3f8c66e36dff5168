"""``report.md``: runs, loss of control, claims, figures, sensitivity, option set, errata, cost."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from flexrocket_env.dynamics.params import to_dict
from flexrocket_env.dynamics.simulate import paper_gimbal

from .cases import CASES, CaseRun, ReproduceSettings
from .claims import Claim
from .figures import FIGURES
from .sensitivity import SensitivityRow
from .tumble import TumbleRow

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


def report_markdown(
    runs: dict[str, CaseRun],
    claims: list[Claim],
    sens: list[SensitivityRow],
    tumble: list[TumbleRow],
    settings: ReproduceSettings,
    command: str,
    wall: dict[str, float],
) -> str:
    """The markdown text of ``report.md``.

    Parameters
    ----------
    runs : case key -> run, for the keys of :data:`CASES`.
    claims : the rows of :func:`paper_claims`.
    sens : the rows of :func:`sensitivity_study` (empty: no sensitivity section).
    tumble : the rows of :func:`tumble_study` (empty: the explanation without its table).
    settings : the run's settings.
    command : the command line to quote.
    wall : step name -> wall time (s), for the cost table.

    Returns
    -------
    str
    """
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

    L += _runs_section(runs)
    L += _loss_section(runs)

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

    L += _sensitivity_section(sens, settings)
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


def _runs_section(runs: dict[str, CaseRun]) -> list[str]:
    """'Runs': one row per case (file, stiffness, end state, RK4 step, status)."""
    L: list[str] = []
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
    return L


def _loss_section(runs: dict[str, CaseRun]) -> list[str]:
    """'Loss of control': when and how each case lost it (nothing when none did)."""
    L: list[str] = []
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
    return L


def _sensitivity_section(sens: list[SensitivityRow], settings: ReproduceSettings) -> list[str]:
    """'Sensitivity': the pitch table of :func:`sensitivity_study` and its conclusions."""
    L: list[str] = []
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
    return L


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


def _first_time(t: NDArray[np.float64], mask: NDArray[np.bool_]) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def _fmt(x: float, nd: int = 3) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{nd}f}"
