"""Processes pitl starts end when pitl does.

Every process pitl starts to work beside it (sweep workers, their forked runs, a command's side
processes, a Rerun viewer it launched) asks Linux for a signal when its parent dies
(``PR_SET_PDEATHSIG``), so that a pitl killed with SIGKILL leaves nothing running. Elsewhere a
watch thread polling ``os.getppid()`` stands in where a thread is safe.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Callable

PARENT_POLL_S = 0.5
"""How often (s) the watch thread looks at ``os.getppid()``."""
_PR_SET_PDEATHSIG = 1


def _prctl() -> Callable[..., int] | None:
    """libc's ``prctl`` on Linux; None elsewhere or where it cannot be found."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None


def signal_on_parent_death(signum: int) -> Callable[[], None] | None:
    """A function that asks Linux to send ``signum`` to the calling process when its parent dies.

    Looked up now, so that it can run in a child between fork and exec (a ``preexec_fn``).

    Parameters
    ----------
    signum : int
        The signal (``signal.SIGKILL``, ``signal.SIGTERM``).

    Returns
    -------
    callable or None
        None where the request cannot be made (not Linux).
    """
    prctl = _prctl()
    if prctl is None:
        return None

    def request() -> None:
        prctl(_PR_SET_PDEATHSIG, signum, 0, 0, 0)

    return request


def exit_with_parent(parent_pid: int) -> None:
    """Have the kernel end this process (SIGKILL) when ``parent_pid``, its parent, ends.

    Linux only (elsewhere nothing is asked); no thread is started, so it is safe in a child
    forked from a process with threads. If the parent is already gone, this process ends at once.

    Parameters
    ----------
    parent_pid : int
        The parent's process id, read by the parent before it started this process.
    """
    request = signal_on_parent_death(signal.SIGKILL)
    if request is not None:
        request()
    if os.getppid() != parent_pid:
        os._exit(1)


def die_with_parent(parent_pid: int) -> None:
    """End this process as soon as the process ``parent_pid`` that started it is gone.

    :func:`exit_with_parent`, and a daemon thread polling ``os.getppid()`` for other systems
    and for the moment before the kernel's request took effect.

    Parameters
    ----------
    parent_pid : int
        The parent's process id, read by the parent before it started this process.
    """
    exit_with_parent(parent_pid)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="pitl-parent-watch", daemon=True).start()
