"""Loading vehicle configs from YAML (``yaml.safe_load``) into validated dataclasses.

Layers: the built-in file (``configs/vehicles/NAME.yaml``) or a user YAML path, then dotted
``key=value`` overrides (``--set body.n_modes=4``).  Unknown keys are errors.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .atomic import write_atomic
from .dynamics.params import ConfigError, Vehicle, from_dict, to_dict, with_overrides

__all__ = [
    "CONFIG_PACKAGE",
    "ConfigError",
    "builtin_config_dir",
    "builtin_vehicles",
    "is_3d_vehicle",
    "load_vehicle",
    "parse_overrides",
    "read_config",
    "read_yaml",
    "dump_yaml",
    "write_resolved_config",
]

DEFAULT_VEHICLE = "paper_high_flex"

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
    """Parse a YAML mapping with ``yaml.safe_load``; errors name the file.

    An empty file is an empty mapping.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ConfigError(f"{p}: cannot read ({e.strerror})") from None
    return _parse_mapping(text, str(p))


def _parse_mapping(text: str, where: str) -> dict[str, Any]:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: not valid YAML ({e})") from None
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


def load_vehicle(
    name_or_path: str | Path = DEFAULT_VEHICLE, overrides: Mapping[str, Any] | None = None
) -> Vehicle:
    """Load a built-in vehicle by name, or a vehicle YAML file by path, with overrides."""
    s = str(name_or_path)
    if is_3d_vehicle(s):
        raise ConfigError(
            f"vehicle: {s!r} is a 3-D vehicle; load it with "
            "flexrocket_env.dynamics.params3d.load_vehicle3d"
        )
    if s.endswith((".yaml", ".yml")) or "/" in s:
        data = read_yaml(s)
        where = s
    else:
        f = _vehicle_dir() / f"{s}.yaml"
        if not f.is_file():
            raise ConfigError(
                f"vehicle: unknown vehicle {s!r}; built-in: {builtin_vehicles()} "
                "(or give a path to a YAML file)"
            )
        data = yaml.safe_load(f.read_text())
        where = f"configs/vehicles/{s}.yaml"
    try:
        v = from_dict(Vehicle, data)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    return with_overrides(v, overrides) if overrides else v


def parse_overrides(items: Iterable[str]) -> dict[str, Any]:
    """Parse ``key=value`` strings; values are YAML scalars (``2``, ``1e9``, ``[1, 2]``)."""
    out: dict[str, Any] = {}
    for it in items:
        if "=" not in it:
            raise ConfigError(f"--set {it!r}: expected dotted.key=value")
        k, v = it.split("=", 1)
        out[k.strip()] = yaml.safe_load(v)
    return out


def dump_yaml(obj: Any) -> str:
    """YAML text of a dataclass or mapping (for the resolved config beside results)."""
    data = obj if isinstance(obj, Mapping) else to_dict(obj)
    return yaml.safe_dump(data, sort_keys=False)


def write_resolved_config(path: str | Path, data: Mapping[str, Any]) -> Path:
    """Write ``data`` as YAML atomically (temporary file, then rename) and return the path."""
    return write_atomic(path, dump_yaml(dict(data)))
