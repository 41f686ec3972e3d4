"""SIGINT/SIGTERM during a run: end it as ``interrupted`` with a finished log.

``sim.run.run`` turns a KeyboardInterrupt into status ``interrupted`` and always ends
its recorder (``finally``). Python raises KeyboardInterrupt on SIGINT already; this
module makes SIGTERM (``kill``, a job scheduler, a container stop) do the same.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator


def _raise_interrupt(signum: int, frame) -> None:
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


@contextmanager
def interrupts_as_keyboard_interrupt() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise :class:`KeyboardInterrupt`.

    The previous handlers are restored on exit. Outside the main thread (where
    Python cannot install handlers) the block runs unchanged.

    Examples
    --------
    >>> from sim.signals import interrupts_as_keyboard_interrupt
    >>> with interrupts_as_keyboard_interrupt():
    ...     pass  # result = run(spec, recorder=McapRecorder("run.mcap"))
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, _raise_interrupt)
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


__all__ = ["interrupts_as_keyboard_interrupt"]
