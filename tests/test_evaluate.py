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


# -- batched episodes: the same as one single env per episode --------------------------------
_SHORT = {"dispersion": "dispersed", "action_mode": "torque", "max_episode_steps": 120}


def _one_env_per_episode(name, env_id, episodes, seed):
    """The evaluation as it flew before batching: one single env, episode k seeded S + k."""
    import gymnasium as gym

    from agents.evaluation import make_controller, run_episode

    ctrl, kw, _ = make_controller(name, _SHORT, {}, env_id)
    env = gym.make(env_id, **kw)
    return [run_episode(env, ctrl, seed + k) for k in range(episodes)]


def _fields(results):
    return [{k: v for k, v in r.__dict__.items() if k != "trace"} for r in results]


@pytest.mark.parametrize(
    "env_id, name",
    [
        ("flexrocket/FlexRocket-v0", "pid"),
        ("flexrocket/FlexRocket-v0", "agents/pretrained/flexrocket_v0_torque_standalone.zip"),
        pytest.param("flexrocket/FlexRocket3D-v1", "lqr", marks=pytest.mark.slow),
    ],
)
def test_batched_episodes_equal_single_env_episodes(env_id, name):
    """Every batch size flies the single env's episodes exactly: the seeds, the flights (a
    PID, a frame-stacking stand-alone policy, the 3-D LQR on full-state rows), the metrics."""
    from agents.evaluation import evaluate

    if name.endswith(".zip"):
        pytest.importorskip("stable_baselines3")
    want = _fields(_one_env_per_episode(name, env_id, 3, 40))
    assert {w["seed"] for w in want} == {40, 41, 42} and want[0] != want[1]
    for batch in (2, None):  # 2 + 1 rockets; one batch of 3
        (s,) = evaluate([name], 3, 40, dict(_SHORT), None, False, env_id, batch=batch)
        assert _fields(s.episodes) == want, batch
        assert s.episodes[0].trace is not None and s.episodes[1].trace is None


def test_batch_and_threads_are_checked(capsys):
    from agents.evaluation import batch_size
    from agents.evaluation import evaluate as evaluate_fn

    assert batch_size(100) == 64 and batch_size(5) == 5 and batch_size(5, 2) == 2
    for bad in (0, 5000, 2.0, True):
        with pytest.raises(ValueError, match=r"batch: must be a whole number in \[1, 4096\]"):
            batch_size(10, bad)
    with pytest.raises(ValueError, match="threads: must be a whole number in"):
        evaluate_fn(["zero"], 1, 0, dict(_SHORT), progress=False, threads=0)
    for argv, opt in ((["--batch", "0"], "--batch"), (["--threads", "x"], "--threads")):
        assert evaluate.main(["--controller", "zero", "--quiet", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{opt}: must be a whole number" in err[0], err
