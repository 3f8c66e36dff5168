"""Atomic file output: results appear complete or not at all.

Every result file of the project (CSVs, configs, reports, figures) is written through
:func:`write_atomic`: the data go to a temporary file in the target's directory, which is
then renamed over the target (``os.replace`` is atomic on POSIX), so an interrupted run never
leaves a half-written file that looks complete.  Standard library only, so every layer
(including the numpy/scipy-only dynamics) can use it.

Only regular files are replaced: a target that exists and is a directory, a device (such as
``/dev/null``), a FIFO or a socket is refused with :class:`OutputError` (a rename would put a
regular file in the device's place when run as root), and so is a target whose folder cannot be
created or written (read-only file system, no permission, a parent that is a file).
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

__all__ = ["OutputError", "check_target", "default_file_mode", "write_atomic"]


class OutputError(ValueError):
    """An output path that must not or cannot be written (one line: the path and why)."""


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def check_target(path: str | Path) -> None:
    """Raise :class:`OutputError` unless ``path`` is absent or a regular file (links followed)."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    except NotADirectoryError:
        raise OutputError(f"{path}: a parent of the path is a file, not a folder") from None
    except OSError as e:
        raise OutputError(f"{path}: cannot be inspected ({e.strerror})") from None
    if not stat.S_ISREG(mode):
        raise OutputError(
            f"{path}: exists and is {_kind(mode)}; results are written to regular files only"
        )


def default_file_mode() -> int:
    """Permission bits a plain ``open(path, "w")`` gives a new file under the current umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_atomic(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` (bytes, or text as UTF-8) to ``path`` atomically; return the path.

    Parent directories are created.  The file gets the permissions a plain ``open(path, "w")``
    would give under the current umask (``mkstemp`` alone would make it 0600).

    Raises
    ------
    OutputError
        If ``path`` exists and is not a regular file, or its folder cannot be created or
        written (the message names the path and the reason, e.g. read-only file system).
    """
    path = Path(path)
    check_target(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        why = e.strerror or e
        raise OutputError(f"{path}: cannot create its folder {path.parent} ({why})") from None
    raw = data.encode() if isinstance(data, str) else data
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as e:
        raise OutputError(f"{path}: cannot write in {path.parent} ({e.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: writing failed ({e.strerror or e})") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
