"""Atomic file output: results appear complete or not at all.

Every result file of the project (CSVs, configs, reports, figures) is written through
:func:`write_atomic`: the data go to a temporary file in the target's directory, which is
then renamed over the target (``os.replace`` is atomic on POSIX), so an interrupted run never
leaves a half-written file that looks complete.  Standard library only, so every layer
(including the numpy/scipy-only dynamics) can use it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["default_file_mode", "write_atomic"]


def default_file_mode() -> int:
    """Permission bits a plain ``open(path, "w")`` gives a new file under the current umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_atomic(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` (bytes, or text as UTF-8) to ``path`` atomically; return the path.

    Parent directories are created.  The file gets the permissions a plain ``open(path, "w")``
    would give under the current umask (``mkstemp`` alone would make it 0600).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
