"""Optional numba JIT: kernels are plain functions over float arrays.

With numba installed (the ``fast`` extra) they are compiled once and cached on disk; without
it they run as ordinary Python, with identical results up to floating-point reassociation.
Set ``FLEXROCKET_NO_JIT=1`` to force the Python path.

numba's on-disk cache is keyed by the source file of each compiled function only, so a
function that inlines a kernel from another module would keep running the old kernel after
that module changes.  The cache therefore lives in a directory named by a hash of every
module of the package: any edit to the package starts a fresh cache.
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


def _source_hash() -> str:
    import hashlib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


if HAVE_NUMBA:
    prange = _numba.prange
    if not os.environ.get("NUMBA_CACHE_DIR"):
        from pathlib import Path as _Path

        _numba.config.CACHE_DIR = str(
            _Path(__file__).resolve().parents[1] / "__pycache__" / f"numba-{_source_hash()}"
        )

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
