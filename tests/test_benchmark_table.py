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


def test_tiny_grid_table_and_resume(capsys, tmp_path):
    run, md, img = tmp_path / "run", tmp_path / "b.md", tmp_path / "img"
    args = ["--algorithms", "td3", "--tasks", "v0_torque", "--seeds", "3", "--budget", "256"]
    args += ["--eval-episodes", "2", "--curve-points", "1", "--curve-episodes", "1"]
    args += ["--run", str(run), "--out", str(md), "--images-dir", str(img)]
    assert main(args) == 0, capsys.readouterr().err
    text = md.read_text()
    assert command_of(text) == shlex.join(["flexrocket", "benchmark", *args])
    (rows,) = parse_markdown(text).values()
    assert [r["algorithm"] for r in rows] == [
        ALGORITHMS["td3"].label,
        *(f"*{v}* (reference)" for v in REFERENCES.values()),
    ]
    assert rows[0]["seeds ok / failed / not run"] == "1 / 0 / 0"
    assert 0.0 <= float(rows[0]["success"]) <= 1.0
    assert float(rows[1]["success"]) == 1.0  # the PID reaches burnout on both episodes
    assert (img / "benchmark_v0_torque.png").read_bytes()[:4] == b"\x89PNG"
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
    assert main([*other, "--out", str(tmp_path / "c.md"), "--no-images"]) == 2
    err = capsys.readouterr().err.strip()
    assert "manifest" in err and "eval_episodes" in err and "\n" not in err
    assert cell.stat().st_mtime_ns == before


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
        assert (DOC.parent / "images" / "benchmark" / f"benchmark_{t}.png").is_file()
