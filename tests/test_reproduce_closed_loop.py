"""``flexrocket reproduce --closed-loop``: the PID-flown physical rockets, Figs. 3-6 and 9."""

from __future__ import annotations

import csv

import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("control")

from flexrocket_env.cli import reproduce as cli  # noqa: E402
from flexrocket_env.experiments.reproduce import closed_loop  # noqa: E402


def test_closed_loop_section_and_figures(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "report.md").write_text("# report\n\nopen-loop part\n")
    paths = closed_loop.run_closed_loop(out)
    names = {p.name for p in paths}
    for name, _ in closed_loop.CLOSED_LOOP_FIGURES.values():
        assert name in names and (out / name).stat().st_size > 1000
    text = (out / "report.md").read_text()
    assert text.startswith("# report\n\nopen-loop part\n")
    assert "## Closed loop: physical model flown by the PID autopilot" in text
    assert text.count("| burnout |") == 3  # all three rockets reach burnout
    with open(out / "cl_high_flex.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[-1]["t_s"]) == pytest.approx(70.0)
    assert max(abs(float(r["tip_defl_m"])) for r in rows) > 0.0
    # appending again replaces the section instead of duplicating it
    closed_loop.run_closed_loop(out)
    assert (out / "report.md").read_text().count("## Closed loop") == 1


def test_closed_loop_flag_is_optional():
    a = cli.build_parser().parse_args([])
    assert a.closed_loop is False
    assert cli.build_parser().parse_args(["--closed-loop"]).closed_loop
