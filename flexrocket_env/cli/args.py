"""The validation layer of the ``flexrocket`` subcommands: one place for every input check.

Every subcommand builds its parser with :class:`Parser` and types its options with the
converters below, so a bad value is refused while the command line is parsed, before any
work starts, with one line that names the flag and the allowed range, and exit status 2::

    flexrocket simulate: error: --t-end: must be a finite number > 0 s, got 'inf'

The pieces:

- :class:`Parser`: an ``argparse.ArgumentParser`` whose errors are one line (no usage block)
  raised as :class:`UsageError`, and which adds ``--debug`` to every subcommand;
- typed converters for ``type=``: :func:`real` (a finite float in a stated interval),
  :func:`integer` (a whole number in a stated interval), :func:`existing_file`,
  :func:`existing_dir`; choices stay argparse's ``choices=``;
- checks that need more than one flag or a loaded vehicle, raising :class:`UsageError`:
  :func:`check_budget` (an estimated size against a stated bound, lifted by
  ``--allow-large``), :func:`check_output_file` and :func:`check_output_dir` (nothing is
  overwritten without ``--force``, the target is a regular file or a folder, its folder can be
  written);
- :func:`command`: the guard around each subcommand's ``main``: a :class:`UsageError`, a
  :class:`~flexrocket_env.dynamics.params.ConfigError` or an
  :class:`~flexrocket_env.atomic.OutputError` is one line and exit status 2; any other
  exception is one line ``flexrocket CMD: error: TYPE: message`` and exit status 1 (the
  traceback only with ``--debug`` or ``FLEXROCKET_DEBUG=1``); Ctrl-C is exit status 130.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import stat
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from flexrocket_env.atomic import OutputError, check_target
from flexrocket_env.dynamics.params import ConfigError

__all__ = [
    "DEBUG_ENV",
    "HelpFormatter",
    "Parser",
    "UsageError",
    "check_budget",
    "check_output_dir",
    "check_output_file",
    "command",
    "existing_dir",
    "existing_file",
    "integer",
    "one_line",
    "real",
]

#: the environment variable that, set to ``1``, makes an unexpected error print its traceback
DEBUG_ENV = "FLEXROCKET_DEBUG"


class UsageError(ValueError):
    """A bad command-line input: reported as one line, exit status 2."""


def one_line(message: object) -> str:
    """``message`` on one line (a multi-line exception text joined with ``"; "``)."""
    lines = [s.strip() for s in str(message).splitlines() if s.strip()]
    return "; ".join(lines) if lines else type(message).__name__


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` shows every option's default (argparse's ``ArgumentDefaultsHelpFormatter``),
    except where the help text already states it or there is none (None, a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        d = action.default
        if "default" in text or d is None or d is False or d == [] or d is argparse.SUPPRESS:
            return action.help
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` with one-line errors, a ``--debug`` flag and the defaults
    in ``--help`` (:class:`HelpFormatter`).

    ``error`` raises :class:`UsageError` (the :func:`command` guard prints it and returns 2)
    instead of printing the usage block and exiting, so ``main(argv)`` returns 2 in-process.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self.add_argument(
            "--debug",
            action="store_true",
            help=f"print the traceback of an unexpected error (or set {DEBUG_ENV}=1)",
        )

    def error(self, message: str) -> Any:  # type: ignore[override]
        message = message.removeprefix("argument ")
        raise UsageError(f"{message} (see {self.prog} --help)")


def _fmt(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_fmt(lo)}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {_fmt(hi)}"
    return ""


def _inside(v: float, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (v < lo or (lo_open and v == lo)):
        return False
    return not (hi is not None and (v > hi or (hi_open and v == hi)))


def real(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> Callable[[str], float]:
    """A ``type=`` converter: a finite float in the interval (``lo_open``: ``lo`` excluded).

    ``inf`` and ``nan`` are always refused.
    """
    rng = " ".join(s for s in (_interval(lo, hi, lo_open, hi_open), unit) if s)
    want = f"a finite number {rng}".rstrip()

    def convert(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not math.isfinite(v) or not _inside(v, lo, hi, lo_open, hi_open):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}")
        return v

    convert.__name__ = "real"
    return convert


def integer(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """A ``type=`` converter: a whole number (decimal digits) in ``[lo, hi]``."""
    want = f"a whole number {_interval(lo, hi, False, False)}".rstrip()

    def convert(text: str) -> int:
        try:
            v = int(text.strip(), 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}") from None
        if not _inside(v, lo, hi, False, False):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text!r}")
        return v

    convert.__name__ = "integer"
    return convert


def existing_file(text: str) -> Path:
    """A ``type=`` converter: the path of an existing regular file."""
    p = Path(text)
    if not p.is_file():
        why = "is not a regular file" if p.exists() else "no such file"
        raise argparse.ArgumentTypeError(f"must be an existing file, got {text!r} ({why})")
    return p


def existing_dir(text: str) -> Path:
    """A ``type=`` converter: the path of an existing folder."""
    p = Path(text)
    if not p.is_dir():
        why = "is not a folder" if p.exists() else "no such folder"
        raise argparse.ArgumentTypeError(f"must be an existing folder, got {text!r} ({why})")
    return p


def check_budget(flags: str, estimate: float, bound: float, what: str, allow: bool) -> None:
    """Refuse a run whose estimated size ``estimate`` exceeds ``bound`` (unless ``allow``).

    ``flags`` names the options that set the size, ``what`` the quantity with its unit
    (``"GiB of memory"``, ``"RK4 steps"``).
    """
    if estimate > bound and not allow:
        raise UsageError(
            f"{flags}: would need about {estimate:.3g} {what}, above the bound of "
            f"{bound:.3g}; choose smaller values or pass --allow-large"
        )


def _check_folder(flag: str, folder: Path) -> None:
    """The nearest existing ancestor of ``folder`` must be a folder this process can write."""
    p = folder.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    if not p.is_dir():
        raise UsageError(f"{flag} {folder}: {p} is not a folder")
    if not os.access(p, os.W_OK | os.X_OK):
        raise UsageError(f"{flag} {folder}: the folder {p} is not writable (read-only?)")


def check_output_file(flag: str, path: str | Path, force: bool) -> Path:
    """An output file: a regular file or absent, not replaced without ``force``, writable."""
    path = Path(path)
    try:
        check_target(path)
    except OutputError as e:
        raise UsageError(f"{flag} {e}") from None
    if path.exists() and not force:
        raise UsageError(f"{flag} {path}: exists; pass --force to replace it")
    _check_folder(flag, path.parent)
    return path


def check_output_dir(flag: str, path: str | Path, force: bool) -> Path:
    """An output folder: absent, empty, or (with ``force``) non-empty; never a file."""
    path = Path(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            mode = os.stat(path).st_mode if path.exists() else 0
            kind = "a file" if stat.S_ISREG(mode) else "not a folder"
            raise UsageError(f"{flag} {path}: is {kind}; it must be a folder or absent")
        if not force and any(path.iterdir()):
            raise UsageError(
                f"{flag} {path}: the folder is not empty; pass --force to replace its files"
            )
    _check_folder(flag, path)
    return path


def _debug(argv: Sequence[str]) -> bool:
    return "--debug" in argv or os.environ.get(DEBUG_ENV, "").strip() not in ("", "0")


def command(name: str) -> Callable[[Callable[[list[str]], int]], Callable[..., int]]:
    """Decorate a subcommand's ``run(argv) -> int`` into its ``main(argv=None) -> int``.

    Exit statuses: what ``run`` returns; 2 for a :class:`UsageError`, ``ConfigError`` or
    ``OutputError`` (one line); 1 for any other exception (one line, the traceback with
    ``--debug`` or ``FLEXROCKET_DEBUG=1``); 130 on Ctrl-C.
    """

    def deco(run: Callable[[list[str]], int]) -> Callable[..., int]:
        @functools.wraps(run)
        def main(argv: Sequence[str] | None = None) -> int:
            args = list(sys.argv[1:] if argv is None else argv)
            prefix = f"flexrocket {name}: error:"
            try:
                return int(run(args) or 0)
            except (UsageError, ConfigError, OutputError) as e:
                print(f"{prefix} {one_line(e)}", file=sys.stderr)
                return 2
            except KeyboardInterrupt:
                print(f"\nflexrocket {name}: interrupted", file=sys.stderr)
                return 130
            except Exception as e:  # the guard: one line, never a traceback unless asked
                if _debug(args):
                    traceback.print_exc()
                else:
                    print(
                        f"{prefix} {type(e).__name__}: {one_line(e)} (rerun with --debug or "
                        f"{DEBUG_ENV}=1 for the traceback)",
                        file=sys.stderr,
                    )
                return 1

        return main

    return deco
