"""User ``key=value`` text and user YAML files: a value that names a choice is that choice.

YAML 1.1 (``yaml.safe_load``) reads ``off``/``on``/``yes``/``no`` as booleans, so
``--env-kwargs dispersion=off`` used to fail with "got False" (issue 20).  Every parser of
user text goes through :mod:`flexrocket_env.yamlcore` (YAML 1.2 core schema).
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

import flexrocket_env  # noqa: F401  (registers the envs)
from flexrocket_env.cli import main as cli_main
from flexrocket_env.config import ConfigError, load_vehicle, parse_overrides, read_yaml
from flexrocket_env.yamlcore import load_yaml, parse_value

#: the repository's configs folder (installed as package data)
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("off", "off"),
        ("on", "on"),
        ("yes", "yes"),
        ("no", "no"),
        ("Off", "Off"),
        ("true", True),
        ("False", False),
        ("null", None),
        ("~", None),
        ("", None),
        ("4", 4),
        ("010", 10),  # YAML 1.1: octal 8
        ("0o17", 15),
        ("0x1f", 31),
        ("1e9", 1e9),  # YAML 1.1: the string "1e9"
        ("3e-4", 3e-4),
        ("-2.5", -2.5),
        ("1:30", "1:30"),  # YAML 1.1: sexagesimal 90
        ("2024-01-01", "2024-01-01"),  # YAML 1.1: a date
        ("lin_3e-4", "lin_3e-4"),
        ("[32, 32]", [32, 32]),
        ("{dispersion: off, w_bending: 5}", {"dispersion": "off", "w_bending": 5}),
        ("'on'", "on"),
    ],
)
def test_values_follow_the_yaml_1_2_core_schema(text, value):
    assert parse_value(text) == value
    assert type(parse_value(text)) is type(value)


def test_special_floats():
    assert parse_value(".inf") == math.inf
    assert parse_value("-.inf") == -math.inf
    assert math.isnan(parse_value(".nan"))


def test_package_configs_read_the_same_under_both_schemas():
    """The shipped YAML files were written schema-neutral; keep them so (and the golden data)."""
    files = sorted(CONFIGS.glob("*/*.y*ml"))
    assert len(files) >= 10
    for f in files:
        text = f.read_text()
        assert load_yaml(text) == yaml.safe_load(text), f.name


def test_parse_overrides_keeps_choices_and_names_the_option():
    assert parse_overrides(["dispersion=off", "action_mode=torque"], "--env-kwargs") == {
        "dispersion": "off",
        "action_mode": "torque",
    }
    with pytest.raises(ConfigError, match=r"--env-kwargs 'dispersion': expected dotted.key"):
        parse_overrides(["dispersion"], "--env-kwargs")
    with pytest.raises(ConfigError, match=r"--set '=4': expected dotted.key=value"):
        parse_overrides(["=4"])


def test_bad_yaml_value_says_how_to_quote():
    with pytest.raises(ConfigError) as e:
        parse_overrides(["net=[1,"], "--hyperparams")
    msg = str(e.value)
    assert "--hyperparams net=[1,: the value is not valid YAML" in msg
    assert """net='"[1,"'""" in msg
    # the advice works: the quoted form parses as the string
    assert parse_overrides(["""net="[1," """.strip()]) == {"net": "[1,"}
    # "=" alone was YAML 1.1's value tag: a crash (ConstructorError) before, a string now
    assert parse_overrides(["name=="]) == {"name": "="}


def test_simulate_set_model_gravity_off(tmp_path, capsys):
    out = tmp_path / "f.csv"
    argv = ["simulate", "--set", "model.gravity=off", "--set", "model.aero=off"]
    assert cli_main([*argv, "--t-end", "0.2", "--out", str(out)]) == 0, capsys.readouterr().err
    side = yaml.safe_load(out.with_suffix(".yaml").read_text())
    assert side["model"]["gravity"] == "off"
    assert side["model"]["aero"] == "off"


def test_simulate_bad_choice_lists_the_choices(tmp_path, capsys):
    out = tmp_path / "f.csv"
    argv = ["simulate", "--set", "model.gravity=yes", "--t-end", "0.2", "--out", str(out)]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err
    assert "model.gravity: must be one of ['midpoint', 'distributed', 'off'], got 'yes'" in err
    assert not out.exists()


def test_train_env_kwargs_dispersion_off_parses():
    """``flexrocket train --algo sac --env-kwargs dispersion=off`` (resolve only; no training)."""
    pytest.importorskip("stable_baselines3")
    from agents.training import resolve_config

    cfg = resolve_config(
        "sac",
        env_kwargs=["dispersion=off", "action_mode=torque"],
        hyperparams=["learning_rate=1e-4", "policy_kwargs.net_arch=[32,32]"],
        timesteps=200000,
    )
    assert cfg.hyperparams["env_kwargs"]["dispersion"] == "off"
    assert cfg.hyperparams["env_kwargs"]["action_mode"] == "torque"
    assert cfg.hyperparams["learning_rate"] == 1e-4
    assert cfg.hyperparams["policy_kwargs"]["net_arch"] == [32, 32]
    # residual=null (README, PID guidance) is None, not the string "null"
    cfg = resolve_config("ppo", hyperparams=["residual=null", "guide=pid"])
    assert cfg.hyperparams["residual"] is None
    assert cfg.hyperparams["guide"] == "pid"


def test_train_config_file_with_unquoted_off(tmp_path):
    pytest.importorskip("stable_baselines3")
    from agents.training import resolve_config

    f = tmp_path / "hp.yml"
    f.write_text("default:\n  env_kwargs:\n    dispersion: off\n")
    cfg = resolve_config("sac", config=f)
    assert cfg.hyperparams["env_kwargs"]["dispersion"] == "off"


def test_dispersion_file_with_unquoted_off(tmp_path):
    pytest.importorskip("pyarrow")
    from flexrocket_env.experiments.montecarlo import load_dispersion

    f = tmp_path / "d.yaml"
    f.write_text("base_level: off\nparameters:\n  wind_peak_mps: 3.0\n")
    assert read_yaml(f)["base_level"] == "off"
    assert load_dispersion(f).base_level == "off"


def test_vehicle_file_is_read_with_the_core_schema(tmp_path):
    text = (CONFIGS / "vehicles" / "paper_high_flex.yaml").read_text()
    assert "name: paper_high_flex\n" in text
    f = tmp_path / "v.yaml"
    f.write_text(text.replace("name: paper_high_flex\n", "name: no\n"))
    v = load_vehicle(f)
    assert v.name == "no"  # YAML 1.1: False, and "name: must be a string"
    assert v.body == load_vehicle("paper_high_flex").body


def test_boolean_for_a_choice_says_how_to_quote():
    """A YAML 1.1 reader elsewhere (or Python) passing False for 'off' gets told to quote."""
    with pytest.raises(
        ConfigError, match=r"YAML 1.1 reads off as False: quote it, dispersion: 'off'"
    ):
        gym.make("flexrocket/FlexRocket-v0", dispersion=False)


def test_number_for_a_string_field_says_how_to_quote(tmp_path, capsys):
    out = tmp_path / "f.csv"
    assert cli_main(["simulate", "--set", "name=1.5", "--t-end", "0.1", "--out", str(out)]) == 2
    assert """name: must be a string, got 1.5 (quote it: --set "name='1.5'")""" in (
        capsys.readouterr().err
    )
    argv = ["simulate", "--set", "name='1.5'", "--t-end", "0.1", "--out", str(out)]
    assert cli_main(argv) == 0
    assert yaml.safe_load(out.with_suffix(".yaml").read_text())["vehicle"]["name"] == "1.5"
