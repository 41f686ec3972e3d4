"""Helpers shared by the CLI subcommands."""

from __future__ import annotations

import contextlib
import json
import os
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

from pilots.errors import ConfigError, PitlError, PitlWarning

T = TypeVar("T")


class UsageError(ConfigError):
    """Bad input from the user found by the command line itself: one line, exit code 2."""


def usage_checked(func: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Call ``func``; a :class:`~pilots.errors.PitlError` (bad user input) becomes a UsageError.

    Only pitl's own errors are the user's to fix. Any other exception (a plain
    ``ValueError``, ``TypeError``, ...) is a bug and propagates unchanged, so that
    :func:`sim.cli.main` reports it with its traceback (exit code 3).
    """
    try:
        return func(*args, **kwargs)
    except UsageError:
        raise
    except PitlError as exc:
        raise UsageError(str(exc)) from None


@contextlib.contextmanager
def one_line_warnings(prog: str, category: type[Warning] = PitlWarning) -> Iterator[None]:
    """Within the block, show each warning of ``category`` as one line ``PROG: warning: ...``.

    The warnings filters still apply (a warning repeated from one place is shown once); other
    warnings are shown as before. The library warns (``warnings.warn``); only the CLI prints.

    Parameters
    ----------
    prog : str
        The command, first on the line (``"pitl sweep"``).
    category : type, optional
        The warnings shown this way (and their subclasses): pitl's own
        (:class:`~pilots.errors.PitlWarning`) unless told otherwise.
    """
    with warnings.catch_warnings():
        shown_before = warnings.showwarning

        def show(message, kind, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
            if issubclass(kind, category):
                print(f"{prog}: warning: {message}", file=sys.stderr)
            else:
                shown_before(message, kind, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def print_json(data: Any) -> None:
    """Write ``data`` as indented JSON to stdout."""
    json.dump(data, sys.stdout, indent=2)
    sys.stdout.write("\n")


def format_table(headers: list[str], rows: list[list[Any]]) -> str:
    """Plain aligned text table."""
    cells = [[str(h) for h in headers]] + [[_fmt(v) for v in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def writable_dir(path: str, flag: str = "--out") -> Path:
    """Create folder ``path`` if needed and check it is a writable folder (UsageError otherwise)."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{flag} {path!r} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(
            f"{flag} {path!r}: the folder cannot be created ({exc.strerror or type(exc).__name__})"
        ) from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{flag} {path!r}: the folder is not writable")
    return folder


def writable_file(path: str, flag: str) -> Path:
    """Check that file ``path`` can be written (its folder created if needed), else UsageError."""
    file = Path(path)
    if file.is_dir():
        raise UsageError(f"{flag} {path!r} is a folder, not a file")
    writable_dir(str(file.parent), f"{flag} {path!r}: folder")
    if file.exists() and not os.access(file, os.W_OK):
        raise UsageError(f"{flag} {path!r}: the file is not writable")
    return file


def tty_progress(done: int, total: int, label: str) -> None:
    """One self-overwriting progress line on stderr (use only when stderr is a terminal)."""
    print(f"\r[{done}/{total}] {label:<12}", end="" if done < total else "\n", file=sys.stderr, flush=True)
