"""Options shared by the subcommands that take a vehicle and a model option set."""

from __future__ import annotations

import argparse
from typing import Any

from flexrocket_env.config import DEFAULT_VEHICLE, parse_overrides

__all__ = ["HelpFormatter", "add_model_args", "split_overrides"]


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` shows every option's default (argparse's ``ArgumentDefaultsHelpFormatter``),
    except where the help text already states it or there is none (None, a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        d = action.default
        if "default" in text or d is None or d is False or d == [] or d is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


def add_model_args(ap: argparse.ArgumentParser) -> None:
    """Add ``--vehicle``, ``--model`` and the repeatable ``--set dotted.key=value``."""
    ap.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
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
