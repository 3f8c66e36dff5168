"""Reproduction of the paper's numerical example: three rockets, Figs. 2-9, data and a report.

The paper (Banerjee, *Dynamics of a Variable-Mass, Flexible-Body System*) simulates a rigid, a
low-flexibility (36 x EI) and a high-flexibility rocket for 70 s with the open-loop gimbal
profile of Eqs. (69)-(70), and shows the results in Figs. 2-9.  :func:`reproduce` runs the same
three cases, writes one CSV per case (:data:`flexrocket_env.dynamics.simulate.CSV_COLUMNS`),
the resolved configuration as YAML, one PNG per paper figure, and ``report.md``: the paper's
stated results against ours, each row computed from the simulated data, the option set and
every deviation from the printed equations, the loss of control of the ``physical`` model, and
a one-option-at-a-time sensitivity study of the ``paper`` option set.

One module per concern:

========================  ========================================================================
:mod:`.cases`             the three cases, :class:`ReproduceSettings`, :func:`run_case`
:mod:`.claims`            the paper's stated results against ours (:func:`paper_claims`)
:mod:`.sensitivity`       one option of the ``paper`` set switched at a time
:mod:`.tumble`            thrust path x aerodynamic moment form of the rigid rocket
:mod:`.figures`           Figs. 2-9 (:func:`make_figures`)
:mod:`.report`            ``report.md`` (:func:`report_markdown`)
:mod:`.run`               :func:`reproduce`: orchestration and atomic output
:mod:`.closed_loop`       ``--closed-loop``: the ``physical`` rockets flown by the PID
========================  ========================================================================

Outputs are staged in a hidden directory inside the output directory and moved into place
file by file (``os.replace``) only when everything has been produced, ``report.md`` last, so
an interrupted run never leaves a half-written file that looks complete.

matplotlib and tqdm (the ``plot`` extra) are imported lazily inside the functions that use
them; figures use matplotlib's object-oriented API on the Agg canvas and never touch pyplot's
global state.  :mod:`.closed_loop` imports :mod:`agents` (and python-control through it), so
this package does not import it: ``flexrocket reproduce`` needs only the ``plot`` extra.

>>> from flexrocket_env.experiments.reproduce import ReproduceSettings
>>> ReproduceSettings(model="physical").model
'physical'
"""

from .cases import (
    CASES,
    PAPER_STATED_HZ,
    Case,
    CaseRun,
    ReproduceError,
    ReproduceSettings,
    load_case_vehicles,
    loss_of_control_time,
    run_case,
    value_at,
)
from .claims import Claim, paper_claims
from .figures import FIGURES, make_figures
from .report import ERRATA, report_markdown
from .run import ReproduceResult, check_output_dir, reproduce
from .sensitivity import SENSITIVITY_TIMES, SWITCHES, SensitivityRow, sensitivity_study
from .tumble import TUMBLE_GRID, TumbleRow, tumble_study

__all__ = [
    "CASES",
    "Case",
    "CaseRun",
    "Claim",
    "ERRATA",
    "FIGURES",
    "PAPER_STATED_HZ",
    "ReproduceError",
    "ReproduceResult",
    "ReproduceSettings",
    "SENSITIVITY_TIMES",
    "SWITCHES",
    "SensitivityRow",
    "TUMBLE_GRID",
    "TumbleRow",
    "check_output_dir",
    "load_case_vehicles",
    "loss_of_control_time",
    "make_figures",
    "paper_claims",
    "report_markdown",
    "reproduce",
    "run_case",
    "sensitivity_study",
    "tumble_study",
    "value_at",
]
