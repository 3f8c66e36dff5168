"""Config validation: bad vehicle configs fail at load, naming the field and the allowed range."""

from __future__ import annotations

import math
import re

import pytest

from flexrocket_env.config import ConfigError, load_vehicle, parse_overrides
from flexrocket_env.dynamics import layout as ix
from flexrocket_env.dynamics.params import (
    PAPER,
    PHYSICAL,
    ModelOptions,
    Vehicle,
    model_options,
    to_dict,
    with_overrides,
)


@pytest.mark.parametrize(
    ("overrides", "pattern"),
    [
        ({"body.mass_kg": -1.0}, r"body\.mass_kg: -1\.0 is out of range, allowed \(0\.0, inf\]"),
        ({"body.n_modes": -1}, r"body\.n_modes: -1 is out of range, allowed \[0, 40\]"),
        ({"body.n_modes": 1.5}, r"body\.n_modes: must be a whole number"),
        (
            {"body.modal_damping": [1.5]},
            r"body\.modal_damping: 1\.5 is out of range.*\[0\.0, 1\.0\]",
        ),
        (
            {"propulsion.burn_time_s": 80.0},
            r"propulsion\.burn_time_s: 80\.0 s burns .* allowed \[0, 70",
        ),
        ({"body.bogus": 1}, r"unknown key 'body\.bogus'; allowed here: \["),
        ({"nosecone.length_m": 1}, r"unknown key 'nosecone'"),
    ],
)
def test_bad_override_fails_with_field_and_range(overrides: dict, pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        load_vehicle("paper_high_flex", overrides)


# Nested sections are validated too (a regression guard: they once were not).
@pytest.mark.parametrize(
    ("overrides", "pattern"),
    [
        ({"nozzle.mass_kg": -5.0}, r"nozzle\.mass_kg: -5\.0 is out of range, allowed \[0\.0"),
        ({"nozzle.inertia_about_gimbal_kgm2": 0.0}, r"nozzle\.inertia_about_gimbal_kgm2: 0\.0"),
        ({"aero.alpha_unit": "grad"}, r"aero\.alpha_unit: must be one of \['deg', 'rad'\]"),
        ({"atmosphere.rho0_kgpm3": -1.0}, r"atmosphere\.rho0_kgpm3: -1\.0 is out of range"),
    ],
)
def test_bad_nested_field_fails_at_load(overrides: dict, pattern: str) -> None:
    try:
        load_vehicle("paper_high_flex", overrides)
    except ConfigError as e:
        assert re.search(pattern, str(e)), str(e)
        return
    pytest.fail(f"{overrides} loaded without error")


def test_with_overrides_returns_validated_copy(high_flex: Vehicle) -> None:
    v = with_overrides(high_flex, {"body.n_modes": 4, "aero.alpha_unit": "rad"})
    assert v.body.n_modes == 4 and v.aero.alpha_unit == "rad"
    assert high_flex.body.n_modes == 2  # the original is untouched (frozen)
    with pytest.raises(ConfigError, match=r"--set body\.length: unknown key 'body\.length'"):
        with_overrides(high_flex, {"body.length": 3.0})
    with pytest.raises(ConfigError, match=r"body\.length_m: 0\.0 is out of range, allowed \(0\.0"):
        with_overrides(high_flex, {"body.length_m": 0.0})


def test_yaml_file_errors_name_the_file(tmp_path) -> None:
    data = to_dict(load_vehicle("paper_rigid"))
    data["body"]["extra_field"] = 3
    import yaml

    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"bad\.yaml: body\.extra_field: unknown key"):
        load_vehicle(str(f))
    del data["body"]["extra_field"]
    del data["propulsion"]["isp_s"]
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"propulsion\.isp_s: required field is missing"):
        load_vehicle(str(f))
    with pytest.raises(ConfigError, match="unknown vehicle 'no_such_rocket'"):
        load_vehicle("no_such_rocket")


def test_propellant_must_be_below_body_mass() -> None:
    with pytest.raises(ConfigError, match=r"propulsion\.propellant_mass_kg: .* must be below"):
        load_vehicle("paper_high_flex", {"body.mass_kg": 30000.0})


def test_stated_frequencies_need_n_modes_values() -> None:
    with pytest.raises(ConfigError, match=r"body\.stated_frequencies_hz: needs at least n_modes=3"):
        load_vehicle("paper_high_flex", {"body.frequency_source": "stated", "body.n_modes": 3})


def test_model_options() -> None:
    assert PAPER.thrust_path == "centroid" and PHYSICAL.thrust_path == "gimbal"
    o = model_options("physical", jet_damping=True)
    assert o.jet_damping and o.name == "physical+custom"
    with pytest.raises(ConfigError, match=r"model: unknown option\(s\) \['jetdamping'\]"):
        model_options("paper", jetdamping=True)
    with pytest.raises(ConfigError, match=r"model\.gravity: must be one of"):
        ModelOptions(gravity="up")
    with pytest.raises(ConfigError, match="model: must be 'paper' or 'physical'"):
        model_options("fancy")


def test_parse_overrides() -> None:
    assert parse_overrides(["body.n_modes=4", "aero.alpha_unit=rad", "x.y=[1, 2]"]) == {
        "body.n_modes": 4,
        "aero.alpha_unit": "rad",
        "x.y": [1, 2],
    }
    with pytest.raises(ConfigError, match="expected dotted.key=value"):
        parse_overrides(["body.n_modes"])


def test_derived_quantities_follow_overrides(high_flex: Vehicle) -> None:
    # a derived value must follow an override (the phys2d anti-example in STYLE.md)
    v = with_overrides(high_flex, {"propulsion.isp_s": 300.0})
    assert v.thrust_N == pytest.approx(high_flex.thrust_N * 300 / 267, rel=1e-14)
    p = ix.pack(v, PAPER)
    assert p[ix.THRUST] == v.thrust_N
    assert ix.pack(v, model_options("paper", thrust=False))[ix.THRUST] == 0.0
    # stated frequency source: k_i = m1(0) (2 pi f_i)^2 reproduces the stated 1.05, 6.6 Hz
    s = with_overrides(high_flex, {"body.frequency_source": "stated"})
    k = ix.modal_stiffness(s)
    f = [math.sqrt(ki / s.body.mass_kg) / (2 * math.pi) for ki in k]
    assert f == pytest.approx([1.05, 6.6], rel=1e-14)
