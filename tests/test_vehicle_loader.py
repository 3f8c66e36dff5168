"""One vehicle loader and one validation path for the planar and the 3-D vehicle schema."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from flexrocket_env.config import (
    builtin_vehicles,
    builtin_vehicles3d,
    load_vehicle,
    load_vehicle3d,
    read_config,
    vehicle_kind,
)
from flexrocket_env.dynamics.params import (
    Atmosphere,
    ConfigError,
    Propulsion,
    Vehicle,
    VehicleCommon,
    from_dict,
    to_dict,
)
from flexrocket_env.dynamics.params3d import Vehicle3D

DYNAMICS = Path(__file__).resolve().parents[1] / "flexrocket_env" / "dynamics"


def test_load_vehicle_returns_the_files_model() -> None:
    for name in builtin_vehicles():
        assert type(load_vehicle(name)) is Vehicle, name
    for name in builtin_vehicles3d():
        v = load_vehicle(name)
        assert type(v) is Vehicle3D, name
        assert load_vehicle3d(name) == v
    assert set(builtin_vehicles()).isdisjoint(builtin_vehicles3d())


def test_the_two_schemas_share_their_common_sections() -> None:
    v2, v3 = load_vehicle("paper_high_flex"), load_vehicle("paper_high_flex_3d")
    assert isinstance(v2, VehicleCommon) and isinstance(v3, VehicleCommon)
    assert type(v2.propulsion) is type(v3.propulsion) is Propulsion
    assert type(v2.atmosphere) is type(v3.atmosphere) is Atmosphere
    assert isinstance(v3.nozzle, type(v2.nozzle)) and isinstance(v3.aero, type(v2.aero))
    # the paper's 3-D vehicle is the planar one: same propulsion, thrust and exhaust velocity
    assert v3.propulsion == v2.propulsion and v3.atmosphere == v2.atmosphere
    assert v3.thrust_N == v2.thrust_N and v3.exhaust_velocity_mps == v2.exhaust_velocity_mps


def test_one_validation_path_round_trips_both_schemas() -> None:
    for name in ("paper_high_flex", "paper_high_flex_3d", "tank_aft_heavy_3d"):
        v = load_vehicle(name)
        assert from_dict(type(v), to_dict(v)) == v


@pytest.mark.parametrize(
    ("name", "overrides", "pattern"),
    [
        ("paper_high_flex_3d", {"beam.n_elements": 1}, r"beam.n_elements: 1 .*allowed \[2, 400\]"),
        ("paper_high_flex_3d", {"modes.n_modes": 21}, r"modes.n_modes: 21 .*allowed \[0, 20\]"),
        ("paper_high_flex_3d", {"propulsion.isp_s": 0.0}, r"propulsion.isp_s: 0.0 .*allowed \(0.0"),
        ("paper_high_flex", {"propulsion.isp_s": -1.0}, r"propulsion.isp_s: -1.0 .*allowed \(0.0"),
        ("paper_high_flex_3d", {"aero.axial_alpha": "x"}, r"aero.axial_alpha: must be one of"),
        ("paper_high_flex_3d", {"body.n_modes": 2}, r"unknown key 'body'"),
        ("paper_high_flex", {"beam.n_elements": 2}, r"unknown key 'beam'"),
    ],
)
def test_errors_name_the_field_and_the_allowed_range(name, overrides, pattern) -> None:
    with pytest.raises(ConfigError, match=pattern):
        load_vehicle(name, overrides)


def test_overrides_reach_fields_absent_from_the_file() -> None:
    data, _ = read_config("paper_high_flex_3d", "vehicles")
    assert "bending_stiffness_yaw_Nm2" not in data["beam"]  # a default field, not in the file
    ei = data["beam"]["bending_stiffness_Nm2"]
    v = load_vehicle("paper_high_flex_3d", {"beam.bending_stiffness_yaw_Nm2": [2 * e for e in ei]})
    assert v.beam.bending_stiffness_yaw_Nm2 == tuple(2 * e for e in ei)


def test_a_3d_yaml_path_is_recognised_by_its_beam_section(tmp_path) -> None:
    data = to_dict(load_vehicle("paper_high_flex_3d"))
    f = tmp_path / "mine.yaml"
    f.write_text(yaml.safe_dump(data))
    assert vehicle_kind(data) == "3d" and type(load_vehicle(str(f))) is Vehicle3D
    del data["beam"]["n_elements"]  # a default
    data["beam"]["tank_end_m"] = -1.0
    f.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"mine.yaml: beam.tank_end_m: -1.0 is out of range"):
        load_vehicle(str(f))
    with pytest.raises(ConfigError, match="kind: must be one of"):
        load_vehicle("paper_high_flex", kind="2d")


def test_the_dynamics_layer_reads_no_files() -> None:
    """File IO (yaml, importlib.resources, open) lives in flexrocket_env.config."""
    for path in DYNAMICS.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert not any(n.split(".")[0] in ("yaml", "importlib") for n in names), path
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "open":
                raise AssertionError(f"{path.name}: opens a file")
