"""Options shared by the subcommands that take a vehicle and a model option set."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

from flexrocket_env.config import DEFAULT_VEHICLE, builtin_config_dir, parse_overrides

__all__ = ["add_env_config_args", "add_model_args", "config_ref", "split_overrides"]


def config_ref(kind: str) -> Callable[[str], str]:
    """A ``type=`` converter: a built-in config of ``configs/KIND`` by name, or the path of an
    existing YAML file (a name ending in ``.yaml``/``.yml`` or containing ``/`` is a path, as
    :func:`flexrocket_env.config.read_config` reads it)."""

    def convert(text: str) -> str:
        if text.endswith((".yaml", ".yml")) or "/" in text:
            if Path(text).is_file():
                return text
            raise argparse.ArgumentTypeError(f"must be an existing YAML file, got {text!r}")
        files = builtin_config_dir(kind).iterdir()
        names = sorted(p.name[:-5] for p in files if p.name.endswith(".yaml"))
        if text in names:
            return text
        raise argparse.ArgumentTypeError(
            f"must be a built-in name ({', '.join(names)}) or a YAML file path, got {text!r}"
        )

    convert.__name__ = "config_ref"
    return convert


def add_env_config_args(ap: argparse.ArgumentParser) -> None:
    """``--vehicle`` (the env's vehicle) and the baseline configs ``--pid-config`` and
    ``--lqr-config`` (built-in names or YAML paths, checked when parsed)."""
    ap.add_argument(
        "--vehicle",
        type=config_ref("vehicles"),
        default=None,
        help="env vehicle (default: the env's)",
    )
    for name in ("pid", "lqr"):
        ap.add_argument(
            f"--{name}-config",
            type=config_ref("baselines"),
            default=name,
            help="built-in name or YAML path",
        )


def add_model_args(ap: argparse.ArgumentParser) -> None:
    """Add ``--vehicle``, ``--model`` and the repeatable ``--set dotted.key=value``."""
    ap.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        type=config_ref("vehicles"),
        help=f"built-in vehicle name or YAML path (default {DEFAULT_VEHICLE})",
    )
    ap.add_argument(
        "--model",
        default="paper",
        choices=("paper", "physical"),
        help="model option set (docs/paper-notes.md)",
    )
    ap.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="dotted.key=value",
        help="override a vehicle field, e.g. body.n_modes=4 (repeatable); "
        "model.<option>=... overrides a model option",
    )


def split_overrides(items: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``--set`` items -> (vehicle overrides, model-option overrides without ``model.``)."""
    ov = parse_overrides(items)
    model = {k[len("model.") :]: v for k, v in ov.items() if k.startswith("model.")}
    veh = {k: v for k, v in ov.items() if not k.startswith("model.")}
    return veh, model
