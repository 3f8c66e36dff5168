"""``flexrocket benchmark`` (docs/benchmark.md): option checks, a tiny grid, the resume
manifest, and the committed document carrying the command that made it."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from agents import training
from flexrocket_env import ENV_ID_3D
from flexrocket_env.cli.benchmark import build_parser, main
from flexrocket_env.config import ConfigError
from flexrocket_env.experiments import benchmark
from flexrocket_env.experiments.benchmark import (
    ALGORITHMS,
    COLUMNS,
    REFERENCES,
    TASKS,
    command_of,
    parse_markdown,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "benchmark.md"


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["--budget", "5"], "--budget"),
        (["--algorithms", "dqn"], "--algorithms"),
        (["--tasks", "v9"], "--tasks"),
        (["--seeds", "1", "1"], "--seeds"),
        (["--seeds", "-1"], "--seeds"),
        (["--eval-seed", "7"], "--eval-seed"),
        (["--eval-episodes", "0"], "--eval-episodes"),
        (["--algorithms", "ppo", "ppo"], "--algorithms"),
    ],
)
def test_bad_options_are_one_line_errors(args, flag, capsys, tmp_path):
    out = ["--run", str(tmp_path / "r"), "--out", str(tmp_path / "b.md"), "--no-images"]
    assert main([*args, *out]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and flag in err, err
    assert not (tmp_path / "r").exists()


def test_output_is_not_replaced_without_force(capsys, tmp_path):
    md = tmp_path / "b.md"
    md.write_text("mine")
    assert main(["--run", str(tmp_path / "r"), "--out", str(md), "--no-images"]) == 2
    assert "--out" in capsys.readouterr().err and md.read_text() == "mine"


def test_residual_is_planar_only():
    with pytest.raises(ConfigError, match="planar"):
        training.resolve_config(
            "ppo", env_id=ENV_ID_3D, config=ALGORITHMS["residual_ppo"].config, timesteps=100
        )


def _tiny(tmp_path: Path, images: bool) -> list[str]:
    args = ["--algorithms", "td3", "--tasks", "v0_torque", "--seeds", "3", "--budget", "256"]
    args += ["--eval-episodes", "2", "--curve-points", "1", "--curve-episodes", "1"]
    args += ["--run", str(tmp_path / "run"), "--out", str(tmp_path / "b.md")]
    return args + (["--images-dir", str(tmp_path / "img")] if images else ["--no-images"])


def test_tiny_grid_table_and_resume(capsys, tmp_path, monkeypatch):
    """One cell (TD3 before its first update: a few hundred env steps) and the PID; the
    other references and the figure in the slow test below."""
    monkeypatch.setattr(benchmark, "REFERENCES", {"pid": "PID"})
    args = _tiny(tmp_path, images=False)
    md, run = tmp_path / "b.md", tmp_path / "run"
    assert main(args) == 0, capsys.readouterr().err
    text = md.read_text()
    assert command_of(text) == shlex.join(["flexrocket", "benchmark", *args])
    (rows,) = parse_markdown(text).values()
    assert [r["algorithm"] for r in rows] == [ALGORITHMS["td3"].label, "*PID* (reference)"]
    assert rows[0]["seeds ok / failed / not run"] == "1 / 0 / 0"
    assert 0.0 <= float(rows[0]["success"]) <= 1.0
    assert float(rows[1]["success"]) == 1.0  # the PID reaches burnout on both episodes
    cell = run / "v0_torque" / "td3" / "seed_3" / "cell.json"
    result = json.loads(cell.read_text())
    assert result["status"] == "ok" and result["train"]["env_steps"] >= 256
    assert result["metrics"]["episodes"] == 2
    assert (run / "benchmark.yaml").is_file() and (cell.parent / "config.yaml").is_file()
    # resume: the finished cell is kept, not trained again
    before = cell.stat().st_mtime_ns
    capsys.readouterr()
    assert main([*args, "--force"]) == 0
    assert "done earlier (kept)" in capsys.readouterr().err
    assert cell.stat().st_mtime_ns == before
    # other settings: the manifest refuses them (one line, exit 2), nothing changes
    other = [a if a != "2" else "3" for a in args]  # --eval-episodes 3
    assert main([*other, "--out", str(tmp_path / "c.md")]) == 2
    err = capsys.readouterr().err.strip()
    assert "manifest" in err and "eval_episodes" in err and "\n" not in err
    assert cell.stat().st_mtime_ns == before
    # the table alone from the run folder (nothing trained); not from a folder without a grid
    assert main([*args, "--table-only", "--out", str(tmp_path / "d.md")]) == 0
    assert parse_markdown((tmp_path / "d.md").read_text()) == parse_markdown(text)
    empty = ["--run", str(tmp_path / "none"), "--out", str(tmp_path / "e.md")]
    assert main([*args, "--table-only", *empty]) == 2
    assert "--table-only" in capsys.readouterr().err


@pytest.mark.slow  # the three references on full episodes and the figure: about a minute
def test_tiny_grid_with_references_and_figure(capsys, tmp_path):
    args = _tiny(tmp_path, images=True)
    assert main(args) == 0, capsys.readouterr().err
    (rows,) = parse_markdown((tmp_path / "b.md").read_text()).values()
    assert [r["algorithm"] for r in rows] == [
        ALGORITHMS["td3"].label,
        *(f"*{v}* (reference)" for v in REFERENCES.values()),
    ]
    assert all(float(r["success"]) == 1.0 for r in rows[1:])  # PID, PID-LR, LQR
    assert (tmp_path / "img" / "benchmark_v0_torque.png").read_bytes()[:4] == b"\x89PNG"


def test_committed_document_carries_its_command_and_parses():
    text = DOC.read_text()
    cmd = command_of(text)
    assert cmd is not None and cmd.startswith("flexrocket benchmark")
    a = build_parser().parse_args(shlex.split(cmd)[2:])
    tables = parse_markdown(text)
    assert len(tables) == len(a.tasks) == len(TASKS)
    assert f"{a.budget:,} env steps per training run" in text
    for rows in tables.values():
        assert len(rows) == len(a.algorithms) + len(REFERENCES)
        assert all(set(r) == set(COLUMNS) for r in rows)
    for t in a.tasks:  # the learning curves the command drew
        assert (DOC.parent / "benchmark" / f"benchmark_{t}.png").is_file()


@pytest.mark.slow  # SBX's first compile and an LSTM: about a minute on a loaded machine
def test_tiny_grid_recurrent_and_residual_on_v1(capsys, tmp_path):
    """The recurrent policy flies through the one episode loop with its LSTM state, and the
    PID residual trains and flies on FlexRocket-v1 (its PID built for the v1 task)."""
    args = ["--algorithms", "recurrent_ppo", "residual_ppo", "--tasks", "v1_severe"]
    args += ["--seeds", "0", "--budget", "300", "--eval-episodes", "2", "--curve-points", "1"]
    args += ["--curve-episodes", "1", "--run", str(tmp_path / "r"), "--out"]
    args += [str(tmp_path / "b.md"), "--no-images"]
    assert main(args) == 0, capsys.readouterr().err
    (rows,) = parse_markdown((tmp_path / "b.md").read_text()).values()
    by = {r["algorithm"]: r for r in rows}
    assert by[ALGORITHMS["recurrent_ppo"].label]["seeds ok / failed / not run"] == "1 / 0 / 0"
    residual, pid = by[ALGORITHMS["residual_ppo"].label], by["*PID* (reference)"]
    # 300 env steps of PPO barely move a policy that starts as the PID (zero residual)
    assert residual["success"] == pid["success"] == "1.00"
    assert abs(float(residual["pitch RMS (deg)"]) - float(pid["pitch RMS (deg)"])) < 0.05
