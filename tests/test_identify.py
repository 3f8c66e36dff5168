"""``flexrocket identify`` (issue 18 item 2): recovery of stiffness and damping from flights.

Synthetic flights come from ``flexrocket simulate --set`` with perturbed values; seeded
Gaussian noise of a few times below the elastic signal is added to the measured columns
(attitude, pitch rate, gimbal torque).  The fit must recover EI within 2 % and the modal
damping within 20 % (the issue's figures) and report standard errors that cover the error.
The default run flies one short one-mode case; the ranges (EI x 0.7-1.3, damping 0.5-3 %,
centre of pressure +-1 m, two modes) are ``slow``.  The forward-mode Jacobian is checked
against central differences of the same torch model, and every bad input is one line, exit
status 2, before the fit starts.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="torch (the 'diff' extra) not installed")

from identify_recovery import CASES, EI_KEY, NOISE, ZETA_KEY, flight, run_case  # noqa: E402

from flexrocket_env.cli import identify as cli_identify  # noqa: E402
from flexrocket_env.cli import simulate as cli_simulate  # noqa: E402
from flexrocket_env.config import load_vehicle  # noqa: E402
from flexrocket_env.dynamics.params import model_options  # noqa: E402
from flexrocket_env.torchdyn import identify as idf  # noqa: E402

EI0 = load_vehicle("paper_high_flex").body.bending_stiffness_Nm2


@pytest.fixture(autouse=True)
def _one_torch_thread():
    saved = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(saved)


def identify(capsys, argv: list[str]) -> dict:
    assert cli_identify.main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_recovers_stiffness_from_a_short_noisy_flight(tmp_path, capsys) -> None:
    """One mode, damping known (2 %), EI 25 % above the nominal: within 2 %, inside 4 sigma."""
    sets = ["body.n_modes=1", "body.modal_damping=0.02"]
    path = flight(tmp_path, [*sets, f"body.bending_stiffness_Nm2={1.25 * EI0}"], 1.0, seed=1)
    out = identify(capsys, [
        "--vehicle", "paper_high_flex", "--flight", str(path),
        "--fit", "body.bending_stiffness_Nm2", "--set", sets[0], "--set", sets[1],
        "--window", "0.3", "--windows", "3", "--dt", "0.01", "--max-nfev", "12",
        "--jacobian", "central",
    ])  # fmt: skip
    est = out["estimates"]["body.bending_stiffness_Nm2"]
    err = est / (1.25 * EI0) - 1.0
    assert abs(err) < 0.02, out
    std = out["std_errors"]["body.bending_stiffness_Nm2"]
    assert 0 < std < 0.01 * EI0 and abs(est - 1.25 * EI0) < 4 * std, out
    # the fit reaches the noise: residual RMS within 30 % of the added noise
    for c, s in NOISE.items():
        assert 0.7 * s < out["residual_rms"][c] < 1.3 * s, (c, out["residual_rms"])


def test_forward_jacobian_equals_central_differences(tmp_path) -> None:
    """Autograd through the window model equals central differences of the same model."""
    path = flight(tmp_path, ["body.n_modes=1", "body.modal_damping=0.02"], 0.3, seed=2)
    v = load_vehicle("paper_high_flex", {"body.n_modes": 1, "body.modal_damping": [0.01]})
    fl = idf.read_flight(path, idf.DEFAULT_CHANNELS)
    jacs = {}
    for mode in ("forward", "central"):

        def grab(fun, x0, jac, mode=mode, **kw):
            jacs[mode] = jac(x0 * 1.01)
            raise StopIteration

        saved = idf.least_squares
        idf.least_squares = grab
        try:
            with pytest.raises(StopIteration):
                keys = ["body.bending_stiffness_Nm2", "body.modal_damping", idf.MISALIGNMENT]
                idf.fit(fl, v, model_options("paper"), keys, window_s=0.1, n_windows=2,
                        dt_max=0.01, jacobian=mode)  # fmt: skip
        finally:
            idf.least_squares = saved
    a, b = jacs["forward"], jacs["central"]
    assert a.shape == b.shape == (2 * 11 * 3, 3 + 2 * 4)
    scale = np.abs(a).max(axis=0)
    assert (scale > 0).all()
    assert np.abs(a - b).max(axis=0).max() / scale.min() < 1e-5
    assert (np.abs(a - b).max(axis=0) / scale).max() < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES[1:], ids=[c[0] for c in CASES[1:]])
def test_recovers_stiffness_and_damping_over_the_ranges(tmp_path, case) -> None:
    """Two modes, normal-force aero (the centre of pressure acts): EI within 2 %, the damping
    (of every mode, so of the first) within 20 %, starting from the nominal vehicle (the
    cases of ``tests/identify_recovery.py``, which tables them in the README)."""
    out = run_case(case, tmp_path)
    print(f"{out['case']}: errors {out['errors']}")
    assert abs(out["errors"][EI_KEY]) < 0.02, out
    assert abs(out["errors"][ZETA_KEY]) < 0.20, out


# -- inputs are checked before the fit --------------------------------------------------------
BAD = [
    (["--fit", "body.stiffness"], "allowed: body.length_m"),
    (["--fit", "body.n_modes"], "--fit: unknown key 'body.n_modes'"),
    (["--fit", "body.mass_kg,body.mass_kg"], "repeated"),
    (["--fit", ""], "--fit"),
    (["--fit", "aero.center_of_pressure_m"], "does not enter the planar model"),
    (["--measure", "pitch"], "--measure: unknown column 'pitch'; allowed: theta1_rad"),
    (["--window", "0"], "--window"),
    (["--window", "nan"], "--window"),
    (["--windows", "0"], "--windows"),
    (["--dt", "1"], "--dt"),
    (["--max-nfev", "-1"], "--max-nfev"),
    (["--jacobian", "reverse"], "--jacobian"),
    (["--vehicle", "paper_high_flex_3d"], "planar vehicles only"),
    (["--set", "body.mass_kg=-1"], "body.mass_kg"),
    (["--window", "50"], "window_s"),
]


@pytest.fixture(scope="module")
def short_csv(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("flight")
    out = folder / "f.csv"
    assert cli_simulate.main(["--t-end", "0.2", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("extra, text", BAD, ids=[b[1][:24] for b in BAD])
def test_bad_inputs_are_one_line_and_exit_2(short_csv, capsys, extra, text) -> None:
    argv = ["--vehicle", "paper_high_flex", "--flight", str(short_csv), "--fit",
            "body.bending_stiffness_Nm2"]  # fmt: skip
    assert cli_identify.main([*argv, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("flexrocket identify: error:"), err
    assert text in err, err


def test_bad_flight_files_and_out_folder(tmp_path, short_csv, capsys) -> None:
    base = ["--vehicle", "paper_high_flex", "--fit", "body.bending_stiffness_Nm2"]
    missing = tmp_path / "m.csv"
    missing.write_text("t_s,theta2_rad\n0,0\n0.01,0\n0.02,0\n")
    code = 'import os; os.system("touch pwned")'
    hostile = tmp_path / "h.csv"
    hostile.write_text(f"t_s,theta2_rad\n{code}\n")
    full = tmp_path / "full"
    full.mkdir()
    (full / "keep.txt").write_text("x")
    cases = [
        (["--flight", str(tmp_path / "none.csv")], "--flight"),
        (["--flight", str(missing)], "missing column(s) theta1_rad"),
        (["--flight", str(hostile)], "not a numeric CSV"),
        (["--flight", str(short_csv), "--out", str(full)], "--out"),
    ]
    for extra, text in cases:
        assert cli_identify.main([*base, *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and text in err, err
    assert not (tmp_path / "pwned").exists() and not Path("pwned").exists()
    assert sorted(p.name for p in full.iterdir()) == ["keep.txt"]


def test_out_folder_gets_the_summary_and_plots(tmp_path, short_csv, capsys) -> None:
    """A one-window fit of EI on the nominal flight: the folder holds fit.json and two PNGs."""
    pytest.importorskip("matplotlib")
    out = tmp_path / "fit"
    argv = ["--vehicle", "paper_high_flex", "--flight", str(short_csv), "--fit",
            "body.bending_stiffness_Nm2", "--window", "0.1", "--windows", "1", "--dt", "0.01",
            "--max-nfev", "2", "--jacobian", "central", "--initial", "record",
            "--out", str(out)]  # fmt: skip
    assert cli_identify.main(argv) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fit.json", "fit.png", "residuals.png"]
    summary = json.loads((out / "fit.json").read_text())
    assert set(summary) >= {"estimates", "std_errors", "residual_rms", "command"}
    assert (out / "fit.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
