"""The README's ``flexrocket identify`` recovery table: synthetic flights, seeded noise, fits.

    python tests/identify_recovery.py          # every case (a few minutes of CPU)
    python tests/identify_recovery.py --quick  # the first (one-mode) case only

Each case is a ``flexrocket simulate`` flight with perturbed ``--set`` values, seeded Gaussian
noise on the measured columns (:data:`NOISE`, as ``tests/test_identify.py``), and a
``flexrocket identify`` fit starting from the nominal vehicle, with the options of
``tests/test_identify.py`` (the first case is its default-run test, the others its ``slow``
range test).  One JSON line per case is printed: the case, the fitted keys, the estimates,
their standard errors and the relative errors.  ``tests/readme_figures.py`` keeps this output
(``--refresh identify``) in ``docs/measurements/identify.json``, from which the README table
is rendered.

A plain file beside ``tests/readme_figures.py`` (a development tool), not part of the
installed package.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: sensor-like noise (1 sigma) of the measured columns, seeded (tests/test_identify.py)
NOISE = {"theta1_rad": 2e-6, "theta1_rate_radps": 5e-6, "gimbal_torque_Nm": 0.05}
EI_KEY, ZETA_KEY = "body.bending_stiffness_Nm2", "body.modal_damping"

#: (name, EI factor, zeta, centre-of-pressure shift m, modes, flight s, seed, known --set,
#: fitted keys, identify options)
CASES = [
    (
        "one_mode",
        1.25,
        0.02,
        0.0,
        1,
        1.0,
        1,
        ["body.n_modes=1", "body.modal_damping=0.02"],
        [EI_KEY],
        ["--window", "0.3", "--windows", "3", "--dt", "0.01", "--max-nfev", "12"],
    ),
    *[
        (
            name,
            ei,
            zeta,
            dcp,
            2,
            3.0,
            3,
            ["model.aero=normal_force"],
            [EI_KEY, ZETA_KEY],
            ["--window", "0.5", "--windows", "6", "--dt", "0.005", "--max-nfev", "15"],
        )
        for name, ei, zeta, dcp in (
            ("soft_low_damping_cp_aft", 0.7, 0.005, -1.0),
            ("stiff_high_damping_cp_fore", 1.3, 0.03, 1.0),
            ("nominal_1pct", 1.0, 0.01, 0.0),
        )
    ],
]


def flight(tmp: Path, sets: list[str], t_end: float, seed: int, name: str = "") -> Path:
    """A simulated flight with ``--set`` values and seeded noise on the measured columns
    (files named by ``name``, or by the seed)."""
    name = name or str(seed)
    from flexrocket_env.cli import simulate

    clean = tmp / f"clean_{name}.csv"
    argv = ["--model", "paper", "--t-end", str(t_end), "--out", str(clean)]
    for s in sets:
        argv += ["--set", s]
    with contextlib.redirect_stdout(io.StringIO()):
        if simulate.main(argv) != 0:
            raise RuntimeError(f"flexrocket simulate {' '.join(argv)} failed")
    header = clean.read_text().splitlines()[0]
    data = np.loadtxt(clean, delimiter=",", skiprows=1)
    names = header.split(",")
    rng = np.random.default_rng(seed)
    for c, s in NOISE.items():
        data[:, names.index(c)] += rng.normal(0.0, s, data.shape[0])
    noisy = tmp / f"flight_{name}.csv"
    np.savetxt(noisy, data, delimiter=",", header=header, comments="", fmt="%.12g")
    return noisy


def run_case(case: tuple, tmp: Path) -> dict:
    """Fly, add noise and fit one case; its JSON record."""
    import torch

    from flexrocket_env.cli import identify
    from flexrocket_env.config import load_vehicle

    name, ei_f, zeta, dcp, modes, t_end, seed, known, keys, opts = case
    v = load_vehicle("paper_high_flex")
    ei0 = v.body.bending_stiffness_Nm2
    truth = [f"{EI_KEY}={ei_f * ei0}"]
    if ZETA_KEY in keys:
        truth.append(f"{ZETA_KEY}={zeta}")
    if dcp:
        truth.append(f"aero.center_of_pressure_m={v.aero.center_of_pressure_m + dcp}")
    path = flight(tmp, [*known, *truth], t_end, seed, name)
    argv = ["--vehicle", "paper_high_flex", "--flight", str(path), "--fit", ",".join(keys)]
    for s in known:
        argv += ["--set", s]
    argv += [*opts, "--jacobian", "central", "--json"]
    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            if identify.main(argv) != 0:
                raise RuntimeError(f"flexrocket identify {' '.join(argv)} failed")
    finally:
        torch.set_num_threads(saved)
    out = json.loads(buf.getvalue().strip().splitlines()[-1])
    want = {EI_KEY: ei_f * ei0, ZETA_KEY: zeta}
    return {
        "case": name,
        "ei_factor": ei_f,
        "zeta": zeta,
        "cp_shift_m": dcp,
        "modes": modes,
        "flight_s": t_end,
        "fitted": keys,
        "estimates": out["estimates"],
        "std_errors": out["std_errors"],
        "errors": {k: out["estimates"][k] / want[k] - 1.0 for k in keys},
        "identify": " ".join(["flexrocket identify", *argv[:3], "FLIGHT.csv", *argv[4:]]),
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the first (one-mode) case only")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        for case in CASES[:1] if a.quick else CASES:
            print(json.dumps(run_case(case, Path(d))), flush=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
