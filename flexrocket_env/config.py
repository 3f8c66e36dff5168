"""Loading vehicle configs from YAML (core schema, :mod:`.yamlcore`) into validated dataclasses.

Layers: the built-in file (``configs/vehicles/NAME.yaml``) or a user YAML path, then dotted
``key=value`` overrides (``--set body.n_modes=4``).  Unknown keys are errors.

One loader serves both models: :func:`load_vehicle` returns a planar
:class:`~.dynamics.params.Vehicle` for a file with a ``body`` section and a 3-D
:class:`~.dynamics.params3d.Vehicle3D` for one with a ``beam`` section (``kind`` insists on
one); both go through the one validation path :func:`.dynamics.params.from_dict` and
:func:`.dynamics.params.with_overrides`.  This module does the file IO (the dynamics layer
does none).
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .atomic import write_atomic
from .dynamics.params import ConfigError, Vehicle, from_dict, to_dict, with_overrides
from .dynamics.params3d import Vehicle3D
from .yamlcore import load_yaml, parse_overrides

__all__ = [
    "CONFIG_PACKAGE",
    "ConfigError",
    "VEHICLE_KINDS",
    "builtin_config_dir",
    "builtin_vehicles",
    "builtin_vehicles3d",
    "is_3d_vehicle",
    "vehicle_kind",
    "load_vehicle",
    "load_vehicle3d",
    "parse_overrides",
    "read_config",
    "read_yaml",
    "dump_yaml",
    "write_resolved_config",
]

DEFAULT_VEHICLE = "paper_high_flex"
#: vehicle kinds: the schema of each and the section that tells a file's kind
VEHICLE_KINDS: dict[str, type] = {"planar": Vehicle, "3d": Vehicle3D}

#: The package of the built-in configs: the repository's ``configs/`` folder, installed under
#: this name (``setup.py``) so that the distribution does not claim the import name ``configs``.
CONFIG_PACKAGE = "flexrocket_env.configs"


def builtin_config_dir(kind: str) -> Any:
    """The folder (an ``importlib.resources`` Traversable) of the built-in configs of one kind:
    ``vehicles``, ``baselines``, ``sb3`` or ``dispersions``."""
    return resources.files(CONFIG_PACKAGE) / kind


def _vehicle_dir() -> Any:
    return builtin_config_dir("vehicles")


def builtin_vehicles() -> list[str]:
    """Names of the planar vehicles shipped in ``configs/vehicles`` (3-D ones end in ``_3d``)."""
    return sorted(
        p.name[:-5]
        for p in _vehicle_dir().iterdir()
        if p.name.endswith(".yaml") and not p.name.endswith("_3d.yaml")
    )


def builtin_vehicles3d() -> list[str]:
    """Names of the 3-D vehicles shipped in ``configs/vehicles`` (``*_3d.yaml``)."""
    return sorted(p.name[:-5] for p in _vehicle_dir().iterdir() if p.name.endswith("_3d.yaml"))


def is_3d_vehicle(name_or_path: str | Path) -> bool:
    """True for a 3-D vehicle: a built-in ``*_3d`` name, or a YAML file with a ``beam`` section."""
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or "/" in s:
        try:
            return "beam" in read_yaml(s)
        except ConfigError:
            return False
    return s.endswith("_3d") and (_vehicle_dir() / f"{s}.yaml").is_file()


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Parse a YAML mapping (YAML 1.2 core schema: ``off`` is a string); errors name the file.

    An empty file is an empty mapping.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ConfigError(f"{p}: cannot read ({e.strerror})") from None
    return _parse_mapping(text, str(p))


def _parse_mapping(text: str, where: str) -> dict[str, Any]:
    data = load_yaml(text, where)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: the top level must be a mapping")
    return data


def read_config(name_or_path: str | Path, kind: str) -> tuple[dict[str, Any], str]:
    """Parse a built-in config ``configs/KIND/NAME.yaml`` or a YAML file given by path.

    A string ending in ``.yaml``/``.yml`` or containing ``/`` is a path.  Returns the mapping
    and where it came from (for error messages).  An unknown built-in name is an error that
    lists the built-in ones.
    """
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or "/" in s:
        return read_yaml(s), s
    d = builtin_config_dir(kind)
    f = d / f"{s}.yaml"
    if not f.is_file():
        names = sorted(x.name[:-5] for x in d.iterdir() if x.name.endswith(".yaml"))
        raise ConfigError(
            f"{kind}: unknown built-in {s!r}; built-in: {names} (or give a path to a YAML file)"
        )
    where = f"configs/{kind}/{s}.yaml"
    return _parse_mapping(f.read_text(), where), where


def vehicle_kind(data: Mapping[str, Any]) -> str:
    """``3d`` for a vehicle mapping with a ``beam`` section, else ``planar``."""
    return "3d" if isinstance(data, Mapping) and "beam" in data else "planar"


def _read_vehicle(name_or_path: str | Path) -> tuple[dict[str, Any], str]:
    s = str(name_or_path)
    if s.endswith((".yaml", ".yml")) or "/" in s:
        return read_yaml(s), s
    f = _vehicle_dir() / f"{s}.yaml"
    if not f.is_file():
        raise ConfigError(
            f"vehicle: unknown vehicle {s!r}; built-in: {builtin_vehicles()} (planar), "
            f"{builtin_vehicles3d()} (3-D), or give a path to a YAML file"
        )
    where = f"configs/vehicles/{s}.yaml"
    return _parse_mapping(f.read_text(), where), where


def load_vehicle(
    name_or_path: str | Path = DEFAULT_VEHICLE,
    overrides: Mapping[str, Any] | None = None,
    *,
    kind: str | None = None,
) -> Vehicle | Vehicle3D:
    """Load a built-in vehicle by name, or a vehicle YAML file by path, with overrides.

    Returns the vehicle of the file's model: a :class:`~.dynamics.params.Vehicle` (planar,
    a ``body`` section) or a :class:`~.dynamics.params3d.Vehicle3D` (a ``beam`` section).
    ``kind`` (``planar`` or ``3d``) insists on one model; a file of the other is an error.
    ``overrides``: dotted ``key=value`` pairs (``{"body.n_modes": 3}``); unknown keys raise.
    """
    if kind is not None and kind not in VEHICLE_KINDS:
        raise ConfigError(f"kind: must be one of {list(VEHICLE_KINDS)} or None, got {kind!r}")
    data, where = _read_vehicle(name_or_path)
    found = vehicle_kind(data)
    if kind is not None and found != kind:
        names = builtin_vehicles() if kind == "planar" else builtin_vehicles3d()
        raise ConfigError(
            f"vehicle: {str(name_or_path)!r} is a {'3-D' if found == '3d' else 'planar'} "
            f"vehicle; allowed here: {kind} vehicles (built-in: {names})"
        )
    try:
        v = from_dict(VEHICLE_KINDS[found], data)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    return with_overrides(v, overrides) if overrides else v


def load_vehicle3d(
    name_or_path: str | Path, overrides: Mapping[str, Any] | None = None
) -> Vehicle3D:
    """:func:`load_vehicle` of a 3-D vehicle (``paper_high_flex_3d`` or a YAML path)."""
    v = load_vehicle(name_or_path, overrides, kind="3d")
    assert isinstance(v, Vehicle3D)
    return v


def dump_yaml(obj: Any) -> str:
    """YAML text of a dataclass or mapping (for the resolved config beside results)."""
    data = obj if isinstance(obj, Mapping) else to_dict(obj)
    return yaml.safe_dump(data, sort_keys=False)


def write_resolved_config(path: str | Path, data: Mapping[str, Any]) -> Path:
    """Write ``data`` as YAML atomically (temporary file, then rename) and return the path."""
    return write_atomic(path, dump_yaml(dict(data)))
