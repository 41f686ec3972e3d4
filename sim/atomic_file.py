"""Files written whole or not at all: a hidden partial file beside the target, renamed when complete.

A full disk, a read-only folder or an interrupt while writing leaves the old file (if any) and
no partial one. A failure is an ``OSError`` whose ``filename`` is the target's path, which the
command line reports in one line (exit 2).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", **open_kwargs: Any) -> Iterator[IO[Any]]:
    """Open ``path`` for writing so that it appears only once complete.

    Parameters
    ----------
    path : path-like
        The file to write (its folder must exist).
    mode : str, optional
        ``"w"`` (text, the default) or ``"wb"``.
    **open_kwargs
        Passed to :func:`open` (``newline``, ``encoding``, ...).

    Yields
    ------
    file object
        Open on a hidden partial file in ``path``'s folder; renamed over ``path`` when the
        block ends without an exception, removed otherwise.

    Raises
    ------
    OSError
        The file could not be written; its ``filename`` is ``path``.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write: mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    if mode == "w":
        open_kwargs.setdefault("encoding", "utf-8")
    try:
        with open(tmp, mode, **open_kwargs) as fh:
            yield fh
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
