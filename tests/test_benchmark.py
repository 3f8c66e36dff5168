"""flexrocket bench runs end to end on a tiny budget and prints consistent numbers."""

from __future__ import annotations

import math
import re

import pytest

from flexrocket_env.cli.bench import main


def _num(s: str) -> float:
    return float(s.replace(",", ""))


def test_benchmark_quick(capsys):
    assert main(["--quick", "--steps", "200"]) == 0
    check_output(capsys.readouterr().out)


def check_output(out: str) -> None:
    """The printed numbers of ``--quick``: present, positive and consistent."""
    # single env: the printed ratio is the quotient of the two printed rates
    fr = _num(re.search(r"FlexRocket-v0\s+([\d,]+)", out).group(1))
    cp = _num(re.search(r"CartPole-v1\s+([\d,]+)", out).group(1))
    ratio = float(re.search(r"ratio FlexRocket / CartPole = ([\d.]+)", out).group(1))
    assert fr > 0 and cp > 0
    assert ratio == pytest.approx(fr / cp, rel=1e-3, abs=2e-3)
    # vector table: one row per quick N, positive rates, ratio column = quotient
    rows = re.findall(r"^\s+(\d+)\s+([\d,]+)\s+([\d,]+)\s+([\d.]+)", out, flags=re.M)
    assert [int(r[0]) for r in rows] == [1, 64]
    for _, r, c, q in rows:
        assert _num(r) > 0 and _num(c) > 0
        assert float(q) == pytest.approx(_num(r) / _num(c), rel=2e-3, abs=2e-3)
    f3 = re.search(r"single env\s+([\d,]+)\s+ratio to CartPole-v1 = ([\d.]+)", out)
    assert _num(f3.group(1)) > 0
    assert float(f3.group(2)) == pytest.approx(_num(f3.group(1)) / cp, rel=2e-3, abs=2e-4)
    assert len(re.findall(r"vector N=\d+\s+[\d,]+", out)) == 2
    # kernel timings and flights: positive, and the real-time factor is 2 s / wall
    us = re.findall(r"^\s+(planar|3-D)\s+([\d.]+) us", out, flags=re.M)
    assert [u[0] for u in us] == ["planar", "3-D"] and all(float(u[1]) > 0 for u in us)
    # 3-D modal update: three positive costs and their printed ratio (each cost to 1e-3 ms)
    ms = dict(re.findall(r"(resolve|interpolate|frozen) ([\d.]+) ms", out))
    assert sorted(ms) == ["frozen", "interpolate", "resolve"] and float(ms["resolve"]) > 0
    q = float(re.search(r"re-solved / interpolated = ([\d.]+)", out).group(1))
    r, i = float(ms["resolve"]), float(ms["interpolate"])
    if i >= 0.01:  # else the printed interpolation cost is too coarse for the quotient
        assert (r - 5e-4) / (i + 5e-4) - 0.05 <= q <= (r + 5e-4) / (i - 5e-4) + 0.05, (r, i, q)
    flights = re.findall(r"^\s+(\S+)\s+(rk4|reference)\s+wall\s+([\d.]+) s\s+([\d.]+) x", out, re.M)
    names = [(f[0], f[1]) for f in flights]
    assert names == [
        (v, i)
        for v in ("paper_rigid", "paper_low_flex", "paper_high_flex")
        for i in ("rk4", "reference")
    ] + [("paper_high_flex_3d", "rk4")]
    for _, _, wall, x in flights:
        # wall is printed to 1 ms, x to 0.1: x wall = 2 s within the rounding of both
        w, x = float(wall), float(x)
        # the true factor lies in [x - 0.05, x + 0.05], so the wall time in 2 / that interval
        lo, hi = 2.0 / (x + 0.05) - 0.0005, (2.0 / (x - 0.05) if x > 0.05 else math.inf) + 0.0005
        assert x > 0 and lo - 1e-9 <= w <= hi + 1e-9, (w, x)
