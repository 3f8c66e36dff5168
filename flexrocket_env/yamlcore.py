"""The one reader of user-written YAML text: the YAML 1.2 core schema, and ``key=value`` pairs.

PyYAML implements YAML 1.1, whose implicit types surprise a user who types a choice or a
number on the command line: ``off``, ``on``, ``yes`` and ``no`` are booleans (so
``--env-kwargs dispersion=off`` arrived as ``False``), ``1e9`` without a dot is a string,
``1:30`` is the sexagesimal integer 90, ``010`` is octal 8 and ``2024-01-01`` a date.  The
YAML 1.2 core schema (https://yaml.org/spec/1.2.2/#1032-tag-resolution) keeps only
``true``/``false`` as booleans, ``null``/``~``/empty as null, decimal, ``0o`` and ``0x``
integers and decimal floats with ``.inf``/``.nan``; everything else is a string.
:class:`CoreLoader` is ``yaml.SafeLoader`` with those resolvers, and every place that reads
user text goes through :func:`load_yaml` (files) or :func:`parse_overrides` (``--set``,
``--env-kwargs``, ``--hyperparams``).  Files written by ``yaml.safe_dump`` read back the same
under both schemas (it quotes every string that YAML 1.1 would resolve).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any

import yaml

from .dynamics.params import ConfigError

__all__ = ["CoreLoader", "load_yaml", "parse_overrides", "parse_value"]


class CoreLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` resolving plain scalars by the YAML 1.2 core schema."""

    yaml_implicit_resolvers: dict = {}


_INT10 = re.compile(r"^[-+]?[0-9]+$")
_INT8 = re.compile(r"^0o[0-7]+$")
_INT16 = re.compile(r"^0x[0-9a-fA-F]+$")
_CORE = [
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", ["~", "n", "N", ""]),
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", list("tTfF")),
    ("tag:yaml.org,2002:int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", list("-+0123456789")),
    (
        "tag:yaml.org,2002:float",
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?(?:\.inf|\.Inf|\.INF)|\.nan|\.NaN|\.NAN)$",
        list("-+.0123456789"),
    ),
    # merge keys (<<) are a YAML 1.1 extension that PyYAML's SafeLoader supports; keep them
    ("tag:yaml.org,2002:merge", r"^(?:<<)$", ["<"]),
]
for _tag, _rx, _first in _CORE:
    CoreLoader.add_implicit_resolver(_tag, re.compile(_rx), _first)


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    s = loader.construct_scalar(node)
    if _INT8.match(s):
        return int(s[2:], 8)
    if _INT16.match(s):
        return int(s, 16)
    if _INT10.match(s):
        return int(s, 10)  # "010" is ten, not octal eight
    raise yaml.constructor.ConstructorError(None, None, f"not an integer: {s!r}", node.start_mark)


def _construct_float(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> float:
    s = str(loader.construct_scalar(node))
    low = s.lower()
    if low.endswith(".inf"):
        return -math.inf if s.startswith("-") else math.inf
    if low == ".nan":
        return math.nan
    return float(s)


CoreLoader.add_constructor("tag:yaml.org,2002:int", _construct_int)
CoreLoader.add_constructor("tag:yaml.org,2002:float", _construct_float)


def load_yaml(text: str, where: str = "YAML text") -> Any:
    """Parse YAML text with the core schema; a syntax error is a :class:`ConfigError`."""
    try:
        return yaml.load(text, Loader=CoreLoader)  # CoreLoader is a SafeLoader
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: not valid YAML ({e})") from None


def parse_value(text: str, *, key: str = "value", option: str = "--set") -> Any:
    """One ``key=value`` value as YAML (core schema): ``2``, ``1e9``, ``off``, ``[32, 32]``.

    A value that is not valid YAML is an error that says how to pass it as a string.
    """
    try:
        return yaml.load(text, Loader=CoreLoader)
    except yaml.YAMLError as e:
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(
            f"{option} {key}={text}: the value is not valid YAML ({problem}); "
            f"to pass it as a string, quote it for YAML inside the shell's quotes: "
            f"""{key}='"{text}"'"""
        ) from None


def parse_overrides(items: Iterable[str], option: str = "--set") -> dict[str, Any]:
    """Parse ``key=value`` strings into a mapping; values by :func:`parse_value`.

    ``option`` names the command-line option in error messages.  A value that names a choice
    (``off``, ``on``, ``yes``, ``no``) stays that string; booleans are ``true``/``false``.
    """
    out: dict[str, Any] = {}
    for it in items:
        k, sep, v = str(it).partition("=")
        k = k.strip()
        if not sep or not k:
            raise ConfigError(f"{option} {it!r}: expected dotted.key=value")
        out[k] = parse_value(v, key=k, option=option)
    return out
