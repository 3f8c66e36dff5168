"""Optional numba JIT: kernels are plain functions over float arrays.

With numba installed (the ``fast`` extra) they are compiled once and cached on disk; without
it they run as ordinary Python, with identical results up to floating-point reassociation.
Set ``FLEXROCKET_NO_JIT=1`` to force the Python path.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

__all__ = ["njit", "prange", "HAVE_NUMBA"]

HAVE_NUMBA = False
if os.environ.get("FLEXROCKET_NO_JIT", "") not in ("1", "true", "yes"):
    try:
        import numba as _numba

        HAVE_NUMBA = True
    except ImportError:  # pragma: no cover - exercised only without the extra
        pass

if HAVE_NUMBA:
    prange = _numba.prange

    def njit(*args: Any, **kwargs: Any) -> Callable:
        kwargs.setdefault("cache", True)
        kwargs.setdefault("fastmath", False)
        return _numba.njit(*args, **kwargs)
else:
    prange = range

    def njit(*args: Any, **kwargs: Any) -> Callable:
        if args and callable(args[0]):
            return args[0]
        return lambda f: f
