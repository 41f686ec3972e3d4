"""A child process that ends as soon as the process that started it is gone.

Used by every process pitl starts to work beside it (sweep workers, a command's side
processes), so that a parent killed with SIGKILL leaves nothing running.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

PARENT_POLL_S = 0.5
"""How often (s) the watch thread looks at ``os.getppid()``."""
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """End this process as soon as the process ``parent_pid`` that started it is gone.

    On Linux the kernel sends SIGKILL when the parent dies (``PR_SET_PDEATHSIG``); a
    daemon thread polling ``os.getppid()`` covers other systems and the moment before
    the request took effect.

    Parameters
    ----------
    parent_pid : int
        The parent's process id, read by the parent before it started this process.
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=watch, name="pitl-parent-watch", daemon=True).start()
