"""One writer per results folder: an exclusive ``flock`` on ``FOLDER/.lock``.

A Monte Carlo campaign folder or a training run directory has one writer at a time.
:class:`FolderLock` takes an exclusive, non-blocking ``fcntl.flock`` on ``FOLDER/.lock`` and
writes the holder (pid, host, start time, command) into it.  The kernel drops a flock when
its process ends, however it ends (SIGKILL, a crash, a power cut), so a lock can never be held
by a dead process: a second writer is refused only while the first one runs.  A clean release
removes the file; a ``.lock`` found on entry is the leftover of a process that died holding
it, reported (``stale``) and taken over.  On a filesystem without flock support (some network
mounts) the holder's pid is checked instead: alive on this host means refused.

Standard library only; POSIX (``fcntl``).  The lock is re-entrant within a process (the CLI
holds it across a campaign and its summary, which each take it too); the file descriptor is not
inherited by worker processes started with ``spawn``.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = ["FolderBusyError", "FolderLock", "LOCK_NAME"]

LOCK_NAME = ".lock"
#: locks this process holds: resolved folder -> [lock, depth]
_HELD: dict[Path, list[Any]] = {}


class FolderBusyError(RuntimeError):
    """The folder is locked by another running process (one line naming it)."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _describe(holder: dict[str, Any]) -> str:
    return (
        f"pid {holder.get('pid', '?')} on {holder.get('host', '?')} since "
        f"{holder.get('started', '?')}"
        + (f" ({holder['command']})" if holder.get("command") else "")
    )


class FolderLock:
    """Exclusive lock on a results folder, as a context manager.

    Parameters
    ----------
    folder : path
        The folder (created if missing).
    what : str
        How errors name the folder, e.g. ``"--out runs/mc"``.
    command : str
        Recorded in the lock file for whoever finds the folder busy.

    Raises :class:`FolderBusyError` on entry when another live process holds the lock.
    ``stale`` (after entry) describes the dead holder whose lock was taken over, or is None.
    """

    def __init__(self, folder: str | Path, what: str | None = None, command: str = "") -> None:
        self.folder = Path(folder)
        self.what = what or str(folder)
        self.command = command
        self.stale: str | None = None
        self._fd: int | None = None
        self._key: Path | None = None

    @property
    def path(self) -> Path:
        """The lock file, ``FOLDER/.lock``."""
        return self.folder / LOCK_NAME

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()

    def _read_holder(self, fd: int) -> dict[str, Any]:
        try:
            raw = os.pread(fd, 4096, 0)
            d = json.loads(raw.decode()) if raw.strip() else {}
            return d if isinstance(d, dict) else {}
        except (OSError, ValueError):
            return {}

    def acquire(self) -> None:
        """Take the lock (re-entrant in this process); see the class docstring."""
        self.folder.mkdir(parents=True, exist_ok=True)
        key = self.folder.resolve()
        if key in _HELD:
            _HELD[key][1] += 1
            self._key = key
            return
        for _ in range(10):  # the file may be removed by a releasing holder: try again
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                holder = self._read_holder(fd)
                self._flock(fd, holder)
                # locked; is it still the file at the path (not unlinked by a release)?
                try:
                    same = os.path.samestat(os.fstat(fd), os.stat(self.path))
                except FileNotFoundError:
                    same = False
                if not same:
                    os.close(fd)
                    continue
            except BaseException:
                os.close(fd)
                raise
            holder = self._read_holder(fd)  # re-read: now nobody can write it
            if holder and holder.get("pid") != os.getpid():
                here = holder.get("host") == socket.gethostname()
                pid = holder.get("pid")
                state = (
                    "released on another host"
                    if not here
                    else "still running, without the lock"
                    if isinstance(pid, int) and _pid_alive(pid)
                    else "no longer running"
                )
                self.stale = f"{_describe(holder)}, {state}"
                print(
                    f"{self.what}: taking over the stale lock of {self.stale} ({self.path})",
                    file=sys.stderr,
                )
            me = {
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                "command": self.command,
            }
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(me).encode(), 0)
            os.fsync(fd)
            self._fd, self._key = fd, key
            _HELD[key] = [self, 1]
            return
        raise FolderBusyError(f"{self.what}: cannot take the lock {self.path} (it keeps changing)")

    def _flock(self, fd: int, holder: dict[str, Any]) -> None:
        busy = FolderBusyError(
            f"{self.what}: in use by another writer, {_describe(holder)}; wait for it to "
            f"finish or use another folder (lock {self.path})"
        )
        if fcntl is None:  # pragma: no cover - no flock: the pid check alone
            self._pid_check(holder, busy)
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise busy from None
        except OSError as e:
            if e.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                raise
            self._pid_check(holder, busy)  # a filesystem without flock

    @staticmethod
    def _pid_check(holder: dict[str, Any], busy: FolderBusyError) -> None:
        pid = int(holder.get("pid", -1)) if str(holder.get("pid", "")).isdigit() else -1
        if pid > 0 and pid != os.getpid() and holder.get("host") == socket.gethostname():
            if _pid_alive(pid):
                raise busy

    def release(self) -> None:
        """Give the lock back (the outermost release removes the lock file)."""
        key = self._key
        if key is None or key not in _HELD:
            return
        _HELD[key][1] -= 1
        if _HELD[key][1] > 0:
            self._key = None
            return
        owner = _HELD.pop(key)[0]
        fd = owner._fd
        owner._fd = None
        self._key = None
        if fd is None:
            return
        try:
            os.unlink(owner.path)  # unlink first, while locked: a waiter retries on a new file
        except FileNotFoundError:
            pass
        finally:
            os.close(fd)  # closing drops the flock
