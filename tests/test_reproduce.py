"""``flexrocket reproduce``: the paper's claims checked from the CSVs the command writes.

One end-to-end run of the command (module-scoped fixture) feeds the claim tests; the claims are
recomputed here from the CSV columns, never read back from ``report.md``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from flexrocket_env import cli
from flexrocket_env.config import load_vehicle
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.frequencies import natural_hz
from flexrocket_env.dynamics.modes import cantilever_roots
from flexrocket_env.dynamics.params import model_options
from flexrocket_env.dynamics.simulate import CSV_COLUMNS, simulate
from flexrocket_env.experiments import reproduce as rp

pytest.importorskip("matplotlib", reason="the reproduction figures need the 'plot' extra")

KEYS = ("rigid", "low_flex", "high_flex")
T_BURN = 70.0


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """CSV written by Trajectory.to_csv -> column name -> array."""
    with open(path) as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Run ``flexrocket reproduce`` once for the module (default options)."""
    d = tmp_path_factory.mktemp("reproduce") / "paper"
    assert cli.main(["reproduce", "--out", str(d), "--quiet"]) == 0
    return d


@pytest.fixture(scope="module")
def csvs(out: Path) -> dict[str, dict[str, np.ndarray]]:
    return {k: read_csv(out / f"{k}.csv") for k in KEYS}


def at(c: dict[str, np.ndarray], col: str, t: float) -> float:
    return float(np.interp(t, c["t_s"], c[col]))


# -- outputs -----------------------------------------------------------------------------------


def test_all_outputs_written_and_nothing_partial_left(out: Path) -> None:
    names = {p.name for p in out.iterdir()}
    expected = {f"{k}.csv" for k in KEYS} | {"config.yaml", "report.md"}
    expected |= {name for name, _ in rp.FIGURES.values()}
    expected |= {name.replace(".png", ".json") for name, _ in rp.FIGURES.values()}  # sidecars
    assert names == expected  # no staging directory or temporary file left behind
    for name, _ in rp.FIGURES.values():
        head = (out / name).read_bytes()[:8]
        assert head == b"\x89PNG\r\n\x1a\n", name
        side = json.loads((out / name.replace(".png", ".json")).read_text())
        assert any(ax["lines"] for ax in side["axes"]), name  # the data it draws


def test_csv_schema_and_config(out: Path, csvs: dict[str, dict[str, np.ndarray]]) -> None:
    for k in KEYS:
        with open(out / f"{k}.csv") as fh:
            header = fh.readline().strip().split(",")
        assert tuple(header[: len(CSV_COLUMNS)]) == CSV_COLUMNS
        c = csvs[k]
        assert c["t_s"][0] == 0.0 and c["t_s"][-1] == pytest.approx(70.0)
        assert all(np.isfinite(v).all() for v in c.values())
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["model"]["name"] == "paper"
    assert cfg["command"].startswith("flexrocket reproduce --out")
    assert set(cfg["vehicles"]) == set(KEYS)
    assert cfg["vehicles"]["low_flex"]["body"]["bending_stiffness_Nm2"] == pytest.approx(
        36 * cfg["vehicles"]["high_flex"]["body"]["bending_stiffness_Nm2"]
    )
    assert {"numpy", "scipy", "matplotlib", "python"} <= set(cfg["versions"])
    assert all(r["diverged_at_s"] is None for r in cfg["runs"].values())


def test_report_has_its_sections(out: Path) -> None:
    text = (out / "report.md").read_text()
    for heading in (
        "## The paper's stated results against ours",
        "## Sensitivity",
        "## Deviations from the printed equations",
        "## Option set used",
    ):
        assert heading in text


# -- the paper's claims, from the CSVs ---------------------------------------------------------


def test_initial_frequencies_follow_from_ei_not_the_stated_values(
    csvs: dict[str, dict[str, np.ndarray]],
) -> None:
    """Erratum 8: f_i = lambda_i^2/(2 pi) sqrt(EI/(m1 L^3)) = 0.6129, 3.8408 Hz, not 1.05, 6.6."""
    v = load_vehicle("paper_high_flex")
    b = v.body
    lam = cantilever_roots(2)
    f = lam**2 / (2 * math.pi) * math.sqrt(b.bending_stiffness_Nm2 / (b.mass_kg * b.length_m**3))
    c = csvs["high_flex"]
    assert c["f1_nat_hz"][0] == pytest.approx(f[0], rel=1e-8)
    assert c["f2_nat_hz"][0] == pytest.approx(f[1], rel=1e-8)
    assert f[0] == pytest.approx(0.6129, abs=1e-4) and f[1] == pytest.approx(3.8408, abs=1e-4)
    assert c["f1_nat_hz"][0] < 1.05 / 1.7  # the stated values are ~1.71 x ours
    # 36 x EI: frequencies 6 x
    assert csvs["low_flex"]["f1_nat_hz"][0] == pytest.approx(6 * f[0], rel=1e-8)


def test_frequencies_increase_with_time(csvs: dict[str, dict[str, np.ndarray]]) -> None:
    for k in ("low_flex", "high_flex"):
        c = csvs[k]
        burn = (c["t_s"] > 0) & (c["t_s"] < T_BURN)
        assert np.all(np.diff(c["f1_nat_hz"]) > 0), k
        assert np.all(np.diff(c["f1_eff_hz"][burn]) > 0), k
        # uniform mass loss: w^2 = k/m1(t)
        ratio = c["f1_nat_hz"][-1] / c["f1_nat_hz"][0]
        assert ratio == pytest.approx(math.sqrt(c["mass1_kg"][0] / c["mass1_kg"][-1]), rel=1e-8)


def test_effective_below_natural_during_burn(csvs: dict[str, dict[str, np.ndarray]]) -> None:
    for k in ("low_flex", "high_flex"):
        c = csvs[k]
        burn = (c["t_s"] > 0) & (c["t_s"] < T_BURN)
        assert burn.sum() > 1000
        assert np.all(c["f1_eff_hz"][burn] < c["f1_nat_hz"][burn]), k
    # thrust softening is stronger for the more flexible body
    hi, lo = csvs["high_flex"], csvs["low_flex"]
    assert hi["f1_eff_hz"][1] / hi["f1_nat_hz"][1] < lo["f1_eff_hz"][1] / lo["f1_nat_hz"][1]


def test_rigid_flexible_difference_grows_with_flexibility(
    csvs: dict[str, dict[str, np.ndarray]],
) -> None:
    r, lo, hi = csvs["rigid"], csvs["low_flex"], csvs["high_flex"]
    for col in ("theta1_rad", "y_m", "x_m"):
        d_low = abs(at(lo, col, 70.0) - at(r, col, 70.0))
        d_high = abs(at(hi, col, 70.0) - at(r, col, 70.0))
        assert d_high > d_low > 0, col
    # the pitch difference of the high-flexibility rocket grows over the flight
    d30 = abs(at(hi, "theta1_rad", 30.0) - at(r, "theta1_rad", 30.0))
    d70 = abs(at(hi, "theta1_rad", 70.0) - at(r, "theta1_rad", 70.0))
    assert d70 > d30 > 0


def test_tip_and_mid_deflection_negative_for_positive_nozzle_angle(
    csvs: dict[str, dict[str, np.ndarray]],
) -> None:
    c = csvs["high_flex"]
    pos = (c["t_s"] > 0) & (c["theta2_rad"] > 0)
    assert pos.sum() > 5000
    assert np.all(c["tip_defl_m"][pos] < 0)
    assert np.all(c["mid_defl_m"][pos] < 0)
    # pinned: our deflection stays negative also where Eq. 70 makes theta2 slightly negative
    # (about 59 < t < 70 s); the paper does not discuss that interval
    neg = (c["t_s"] > 0) & (c["theta2_rad"] < 0)
    assert neg.any() and np.all(c["tip_defl_m"][neg] < 0)
    # the tip deflects more than the midpoint
    assert np.all(np.abs(c["tip_defl_m"][pos]) > np.abs(c["mid_defl_m"][pos]))


def test_gimbal_profile_is_eqs_69_70(csvs: dict[str, dict[str, np.ndarray]]) -> None:
    c = csvs["high_flex"]
    t = c["t_s"]
    ref = np.where(
        t < 10,
        2.618e-3 * t,
        2.618e-2 * (1 - (t - 10) / 60) + 5.236e-3 * np.sin(np.pi * (t - 10) / 30),
    )
    np.testing.assert_allclose(c["theta2_rad"], ref, rtol=1e-8, atol=1e-12)


def test_rigid_case_is_the_mu_zero_model_exactly(csvs: dict[str, dict[str, np.ndarray]]) -> None:
    direct = simulate(load_vehicle("paper_rigid"), "paper", "paper", t_end=70.0)
    c = csvs["rigid"]
    assert direct.n_modes == 0
    for col in CSV_COLUMNS:
        # the CSV keeps 10 significant digits: relative rounding error <= 5e-10
        np.testing.assert_allclose(c[col], direct[col], rtol=5.1e-10, atol=0.0, err_msg=col)
    assert np.all(c["tip_defl_m"] == 0) and np.all(c["q1_m"] == 0)


def test_distributed_gravity_removes_the_high_minus_rigid_pitch_difference() -> None:
    """Pins the sensitivity finding: the weight at mid-length (Eqs. 64-65) bends the beam."""
    rig, high = load_vehicle("paper_rigid"), load_vehicle("paper_high_flex")
    diffs = {}
    for gravity in ("midpoint", "distributed"):
        opts = model_options("paper", gravity=gravity)
        th = [
            simulate(v, opts, "paper", t_end=70.0, output_dt=1.0)["theta1_rad"][-1]
            for v in (rig, high)
        ]
        diffs[gravity] = math.degrees(th[1] - th[0])
    assert diffs["midpoint"] > 5.0
    assert abs(diffs["distributed"]) < 0.3 * diffs["midpoint"]


# -- options -----------------------------------------------------------------------------------


def test_freq_paper_stated_and_alpha_unit_are_applied() -> None:
    vs = rp.load_case_vehicles("paper_stated", "rad")
    p = ix.pack(vs["high_flex"], model_options("paper"))
    np.testing.assert_allclose(natural_hz(p, 0.0), [1.05, 6.6], rtol=1e-12)
    assert all(v.aero.alpha_unit == "rad" for v in vs.values())
    assert all(v.body.frequency_source == "stated" for v in vs.values())
    assert rp.load_case_vehicles()["rigid"].aero.alpha_unit == "deg"


def test_physical_model_tumbles_and_is_reported(tmp_path: Path) -> None:
    settings = rp.ReproduceSettings(
        model="physical", output_dt=0.05, sensitivity=False, progress=False
    )
    res = rp.reproduce(tmp_path / "phys", settings, command="test")
    for k in KEYS:
        c = read_csv(tmp_path / "phys" / f"{k}.csv")
        assert all(np.isfinite(v).all() for v in c.values())
        # the nose falls below the horizon within seconds
        below = c["t_s"][(c["theta1_rad"] < 0) | (c["theta1_rad"] > np.pi)]
        assert below.size and below[0] < 15.0
        run = res.runs[k]
        assert run.loss_of_control_s == pytest.approx(below[0], abs=1e-9)
        if run.diverged_at is not None:
            assert c["t_s"][-1] < run.diverged_at
    assert res.runs["high_flex"].diverged_at is not None  # q exceeds the body length
    text = (tmp_path / "phys" / "report.md").read_text()
    assert "## Loss of control" in text and "T l_cg sin(theta2)" in text


# -- bad input and reliability -----------------------------------------------------------------


def test_refuses_non_empty_out_without_force(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    d = tmp_path / "busy"
    d.mkdir()
    (d / "keep.txt").write_text("mine")
    assert cli.main(["reproduce", "--out", str(d), "--quiet"]) == 2
    assert "--force" in capsys.readouterr().err
    assert [p.name for p in d.iterdir()] == ["keep.txt"]


def test_refuses_unwritable_out(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = tmp_path / "a_file"
    f.write_text("x")
    assert cli.main(["reproduce", "--out", str(f / "sub"), "--quiet"]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert cli.main(["reproduce", "--out", str(f), "--quiet"]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_bad_model_value_is_a_usage_error(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["reproduce", "--model", "nonsense"]) == 2  # one line, no usage block
    err = capsys.readouterr().err
    assert "invalid choice" in err and "--model" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(rp.ReproduceError, match="model"):
        rp.ReproduceSettings(model="nonsense")
    with pytest.raises(rp.ReproduceError, match="t_end"):
        rp.ReproduceSettings(t_end=-1.0)


def test_force_replaces_our_files_only(tmp_path: Path) -> None:
    d = tmp_path / "again"
    d.mkdir()
    (d / "keep.txt").write_text("mine")
    (d / "rigid.csv").write_text("stale")
    settings = rp.ReproduceSettings(t_end=2.0, sensitivity=False, progress=False)
    rp.reproduce(d, settings, force=True, command="test")
    assert (d / "keep.txt").read_text() == "mine"
    assert read_csv(d / "rigid.csv")["t_s"][-1] == pytest.approx(2.0)


def test_interrupted_run_leaves_no_complete_looking_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def boom(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(rp.run, "make_figures", boom)  # where reproduce() looks it up
    settings = rp.ReproduceSettings(t_end=1.0, sensitivity=False, progress=False)
    d = tmp_path / "new"
    with pytest.raises(KeyboardInterrupt):
        rp.reproduce(d, settings, command="test")
    assert not d.exists()  # created by the run, removed again: no CSV without its report
    d.mkdir()
    (d / "keep.txt").write_text("mine")
    with pytest.raises(KeyboardInterrupt):
        rp.reproduce(d, settings, force=True, command="test")
    assert [p.name for p in d.iterdir()] == ["keep.txt"]
