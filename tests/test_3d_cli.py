"""The CLIs on 3-D vehicles: `flexrocket simulate` and `flexrocket modes`."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from flexrocket_env import cli
from flexrocket_env.config import ConfigError, builtin_vehicles, load_vehicle, load_vehicle3d
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.frequencies import free_flight_hz, natural_hz
from flexrocket_env.dynamics.frequencies3d import frequencies3d
from flexrocket_env.dynamics.params import PAPER
from flexrocket_env.dynamics.simulate import CSV_COLUMNS


def test_simulate_3d_writes_planar_columns_first(tmp_path, capsys) -> None:
    out = tmp_path / "f3d.csv"
    rc = cli.main(
        ["simulate", "--vehicle", "paper_high_flex_3d", "--t-end", "1", "--out", str(out)]
    )
    assert rc == 0, capsys.readouterr().err
    with out.open() as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert tuple(header[: len(CSV_COLUMNS)]) == CSV_COLUMNS
    assert header[len(CSV_COLUMNS)] == "z_m" and "yaw_rad" in header
    data = np.array(rows[1:], dtype=float)
    col = {n: data[:, i] for i, n in enumerate(header)}
    # paper gimbal drives the pitch plane only: no out-of-plane motion at all
    assert np.all(col["z_m"] == 0.0) and np.all(col["yaw_rad"] == 0.0)
    assert col["y_m"][-1] > 5.0  # it climbs
    assert out.with_suffix(".yaml").is_file()


def test_modes_3d_json_against_the_planar_closed_forms(capsys) -> None:
    rc = cli.main(["modes", "--vehicle", "paper_high_flex_3d", "--t", "20", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    p = ix.pack(load_vehicle("paper_high_flex"), PAPER)
    nat_planar = natural_hz(p, 20.0)
    ff_planar = free_flight_hz(p, 20.0)
    nat = np.array(out["natural_hz"])
    # two planes of an axisymmetric beam: pitch modes then yaw modes, equal
    assert nat.size == 4 and np.allclose(nat[:2], nat[2:], rtol=1e-12)
    # the 24-element FE beam converges at second order: 4.5e-3 worst error at this size
    # (docs/3d-formulation.md), so 1 % separates a real disagreement from discretisation
    assert np.allclose(nat[:2], nat_planar, rtol=1e-2)
    # free flight from the linearised 3-D kernel vs the planar condensed eigenproblem: the
    # FE beam converges to it at second order (error / 4 per halving of the elements)
    errs = []
    for n in (24, 48):
        v = load_vehicle3d("paper_high_flex_3d", {"beam.n_elements": n})
        ff = np.array(frequencies3d(v, "paper", 20.0)["free_flight_hz"])
        assert np.allclose(ff[::2], ff[1::2], rtol=1e-9)  # one per plane
        errs.append(np.abs(ff[::2] / ff_planar - 1))
    assert np.all(errs[1] < 5e-3)
    assert np.all((errs[0] / errs[1] > 3.5) & (errs[0] / errs[1] < 4.5))
    assert np.allclose(
        out["free_flight_hz"],
        frequencies3d(load_vehicle3d("paper_high_flex_3d"), "paper", 20.0)["free_flight_hz"],
        rtol=1e-12,
    )
    assert np.all(np.array(out["effective_hz"]) < nat)  # thrust softens


def test_3d_vehicles_are_kept_apart() -> None:
    assert not any(n.endswith("_3d") for n in builtin_vehicles())
    with pytest.raises(ConfigError, match="is a 3-D vehicle; allowed here: planar vehicles"):
        load_vehicle("paper_high_flex_3d", kind="planar")
    with pytest.raises(ConfigError, match="is a planar vehicle; allowed here: 3d vehicles"):
        load_vehicle3d("paper_high_flex")
