"""``flexrocket evaluate`` end to end on a tiny budget."""

from __future__ import annotations

import csv
import sys

import pytest

pytest.importorskip("control")
pytest.importorskip("matplotlib")

from flexrocket_env import cli  # noqa: E402
from flexrocket_env.cli import evaluate  # noqa: E402


def test_subcommands_registered():
    assert cli.SUBCOMMANDS["evaluate"] == "flexrocket_env.cli.evaluate:main"
    assert cli.SUBCOMMANDS["design"] == "flexrocket_env.cli.design:main"


def test_evaluate_end_to_end(tmp_path, capsys):
    out = tmp_path / "eval"
    rc = cli.main(
        [
            "evaluate",
            "--controller",
            "pid",
            "zero",
            "--controller",
            "lqr",
            "--episodes",
            "3",
            "--seed",
            "5",
            "--dispersion",
            "nominal",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    printed = capsys.readouterr().out
    assert "success_rate" in printed and "pid" in printed
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
        header = rows[0].keys()
    assert list(header)[:3] == ["controller", "episodes", "success_rate"]
    by = {r["controller"]: r for r in rows}
    assert set(by) == {"pid", "zero", "lqr"}
    assert float(by["zero"]["success_rate"]) == 0.0
    assert float(by["pid"]["success_rate"]) == 1.0
    assert float(by["lqr"]["success_rate"]) == 1.0
    assert all(int(r["episodes"]) == 3 for r in rows)
    for name in ("summary.md", "episodes.csv", "config.yaml", "episode_pid.png"):
        assert (out / name).is_file()
    assert not list(out.glob(".*"))  # no temp files left behind
    import yaml

    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["command"].startswith("flexrocket evaluate")
    assert cfg["controllers"]["lqr"]["env_kwargs"]["observation_mode"] == "full_state"
    assert cfg["controllers"]["pid"]["controller"]["type"] == "pid"
    # episode k uses seed S + k for every controller
    with open(out / "episodes.csv") as fh:
        seeds = {}
        for r in csv.DictReader(fh):
            seeds.setdefault(r["controller"], []).append(int(r["seed"]))
    assert all(s == [5, 6, 7] for s in seeds.values())


def test_bad_controller_is_a_clear_error(capsys):
    assert evaluate.main(["--controller", "bogus", "--episodes", "1", "--quiet"]) == 2
    assert "must be pid, lqr, zero" in capsys.readouterr().err


def test_sb3_path_without_module_is_a_clear_error(monkeypatch, capsys, tmp_path):
    monkeypatch.setitem(sys.modules, "agents.controllers.sb3", None)  # import raises ImportError
    (tmp_path / "model.zip").touch()  # the path must exist (a missing one: test_hostile_cli)
    rc = evaluate.main(["--controller", str(tmp_path / "model.zip"), "--episodes", "1", "--quiet"])
    assert rc == 2
    assert "agents/controllers/sb3.py" in capsys.readouterr().err


def test_sb3_model_path_runs(tmp_path):
    pytest.importorskip("agents.controllers.sb3")
    sb3 = pytest.importorskip("stable_baselines3")
    import gymnasium as gym

    import flexrocket_env  # noqa: F401

    model = sb3.PPO("MlpPolicy", gym.make("flexrocket/FlexRocket-v0"), n_steps=64, seed=0)
    path = tmp_path / "tiny.zip"
    model.save(path)
    # the resolved config beside the model names the algorithm and the env kwargs
    (tmp_path / "tiny_config.yaml").write_text(
        "algo: ppo\nenv_kwargs: {action_mode: torque, observation_mode: sensors}\n"
    )
    out = tmp_path / "ev"
    args = ["--controller", str(path), "zero", "--episodes", "1", "--out", str(out), "--quiet"]
    assert evaluate.main(args) == 0
    with open(out / "summary.csv") as fh:
        names = [r["controller"] for r in csv.DictReader(fh)]
    assert names == ["sb3:tiny.zip", "zero"]
