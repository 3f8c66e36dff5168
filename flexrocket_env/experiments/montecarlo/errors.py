"""The Monte Carlo campaigns' error and the check for the ``mc`` extra."""

from __future__ import annotations

import importlib

__all__ = ["MonteCarloError", "require"]


class MonteCarloError(RuntimeError):
    """A campaign cannot run: missing extra, unreachable scheduler, inconsistent results."""


def require(*modules: str) -> None:
    """Raise :class:`MonteCarloError` naming the ``mc`` extra if a module is missing."""
    missing = []
    for m in modules:
        try:
            importlib.import_module(m)
        except ImportError:
            missing.append(m)
    if missing:
        raise MonteCarloError(
            f"Monte Carlo campaigns need the 'mc' extra (missing: {', '.join(missing)}); "
            "install it with: pip install 'flexrocket[mc]'  (dask[distributed], pyarrow)"
        )
