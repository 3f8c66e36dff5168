"""flexrocket bench runs end to end on a tiny budget and prints the ratios."""

from __future__ import annotations

from flexrocket_env.cli.bench import main


def test_benchmark_quick(capsys):
    assert main(["--quick", "--steps", "200"]) == 0
    out = capsys.readouterr().out
    assert "ratio FlexRocket / CartPole" in out
    assert "CartPoleVectorEnv" in out
    assert "x real time" in out
    assert "paper_high_flex" in out and "reference" in out
    assert "FlexRocket3D-v0" in out and "paper_high_flex_3d" in out
    assert "order-n kernel" in out and "3-D" in out
