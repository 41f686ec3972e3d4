"""SIGINT/SIGTERM at any moment of a run: end it as ``interrupted`` with a finished log.

Python raises KeyboardInterrupt on SIGINT already; :func:`interrupts_as_keyboard_interrupt`
makes SIGTERM (``kill``, a job scheduler, a container stop) do the same. ``sim.engine.run.run``
turns a KeyboardInterrupt that arrives while its log is open into status ``interrupted``;
the steps that must not be cut in half (opening the log, writing a block of rows,
finishing the log) run under :func:`interrupts_held`, which keeps a signal that arrives
meanwhile and hands it on at the end of the block (or lets the caller take it).

A command whose outcome is its runs uses ``keep_outcome``: from the moment a run's log is
finished (:func:`run_decided`) to the start of the next run (:func:`run_started`) a
signal is kept instead of raised. The interpreter runs a Python signal handler only at
its next check, which can be after the function that finished the log has returned, so
this is decided by the handler itself rather than by the code around the run.

Everything here acts only in the main thread (the only one Python delivers signals to)
and only on handlers that are Python functions: an ignored (``SIG_IGN``) or default
(``SIG_DFL``) disposition is left as it is.
"""

from __future__ import annotations

import _signal  # the C functions behind ``signal``: no enum conversions (~10x faster per call)
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar

EXIT_INTERRUPTED = 128 + signal.SIGINT
"""Exit code of a command ended by SIGINT or SIGTERM (the shell's convention for SIGINT)."""

INTERRUPTS = (signal.SIGINT, signal.SIGTERM)
"""The signals that interrupt a run."""


class _Outcome:
    """Process-wide (like the handlers): has the last run's log decided the outcome?"""

    keep = False  # under interrupts_as_keyboard_interrupt(keep_outcome=True)
    decided = False  # a run's log was finished and no run has started since
    pending: ClassVar[list[int]] = []  # signals kept meanwhile
    holds: ClassVar[list[Any]] = []  # the open interrupts_held blocks that _raise_interrupt records into


_outcome = _Outcome()


def _raise_interrupt(signum: int, frame) -> None:
    if _outcome.holds:
        _outcome.holds[-1]._hold(signum, frame)
        return
    if _outcome.keep and _outcome.decided:
        _outcome.pending.append(signum)
        return
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


def run_started() -> None:
    """A run starts: a signal kept since the last run's log was finished raises now.

    Called by ``sim.engine.run.run`` first thing. Runs in other threads (which receive no
    signals) change nothing.
    """
    if not _in_main_thread():
        return
    _outcome.decided = False
    if _outcome.pending:
        _outcome.pending.clear()
        raise KeyboardInterrupt("signal between two runs")


def run_decided() -> None:
    """A run's log is finished: under ``keep_outcome`` a signal from now on is kept, not
    raised, until the next run starts (:func:`run_started`). Called by ``sim.engine.run.run``
    (main thread only, as :func:`run_started`)."""
    if _in_main_thread():
        _outcome.decided = True


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _install(handlers: dict) -> None:
    """Set several handlers with the signals blocked, so none lands half-way through."""
    _signal.pthread_sigmask(signal.SIG_BLOCK, INTERRUPTS)
    try:
        for sig, handler in handlers.items():
            _signal.signal(sig, int(handler) if isinstance(handler, int) else handler)  # SIG_DFL/SIG_IGN
    finally:
        _signal.pthread_sigmask(signal.SIG_UNBLOCK, INTERRUPTS)


@contextmanager
def interrupts_as_keyboard_interrupt(keep_outcome: bool = False) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise :class:`KeyboardInterrupt`.

    The previous handlers are restored on exit. Outside the main thread (where
    Python cannot install handlers) the block runs unchanged.

    Parameters
    ----------
    keep_outcome : bool
        For a command whose outcome is its runs (``pitl run``): once a run's log is
        finished, a signal no longer raises; it is kept and raised when the next run
        starts, or dropped if none does. So an interrupted command always has an
        ``interrupted`` log, and a finished one keeps its outcome.

    Examples
    --------
    >>> from sim.engine.interrupts import interrupts_as_keyboard_interrupt
    >>> with interrupts_as_keyboard_interrupt():
    ...     pass  # result = run(spec, recorder=McapRecorder("run.mcap"))
    """
    if not _in_main_thread():
        yield
        return
    previous = {sig: signal.getsignal(sig) for sig in INTERRUPTS}
    keep = _outcome.keep
    _outcome.keep, _outcome.decided, _outcome.pending = keep_outcome, False, []
    _install(dict.fromkeys(previous, _raise_interrupt))
    try:
        yield
    finally:
        _install({sig: signal.SIG_DFL if handler is None else handler for sig, handler in previous.items()})
        _outcome.keep = keep


def interrupts_raise(keep_outcome: bool = False) -> None:
    """From now on SIGINT and SIGTERM raise :class:`KeyboardInterrupt`, as in
    :func:`interrupts_as_keyboard_interrupt` but for the rest of the process (a program's
    entry point). Main thread only."""
    if _in_main_thread():
        _outcome.keep, _outcome.decided, _outcome.pending = keep_outcome, False, []
        _install(dict.fromkeys(INTERRUPTS, _raise_interrupt))


class HeldInterrupts:
    """The signals that arrived during an :func:`interrupts_held` block."""

    def __init__(self) -> None:
        self.signal_numbers: list[int] = []

    def _hold(self, signum: int, frame) -> None:
        self.signal_numbers.append(signum)

    def take(self) -> bool:
        """True if a signal arrived (so far); it is then the caller's, not handed on."""
        arrived = bool(self.signal_numbers)
        self.signal_numbers.clear()
        return arrived


@contextmanager
def interrupts_held() -> Iterator[HeldInterrupts]:
    """Keep SIGINT/SIGTERM that arrive within the block; hand them on at its end.

    A signal whose handler is a Python function (Python's own SIGINT handler, or the
    one of :func:`interrupts_as_keyboard_interrupt`) is recorded instead of handled.
    When the block ends normally, the recorded signals that the caller did not
    :meth:`~HeldInterrupts.take` go to the previous handler (which raises
    KeyboardInterrupt); when it ends with an exception, that exception goes on.
    Blocks nest: an inner block hands its signals to the outer one.

    Examples
    --------
    >>> from sim.engine.interrupts import interrupts_held
    >>> with interrupts_held() as held:
    ...     pass  # finish the log; nothing here is cut short by Ctrl-C
    ...     interrupted = held.take()
    >>> interrupted
    False
    """
    held = HeldInterrupts()
    if not _in_main_thread():
        yield held
        return
    getsignal = _signal.getsignal
    if getsignal(signal.SIGINT) is _raise_interrupt and getsignal(signal.SIGTERM) is _raise_interrupt:
        # our own handler: it records into the innermost block, no handler swap (~1 µs)
        _outcome.holds.append(held)
        try:
            yield held
        finally:
            _outcome.holds.remove(held)
        for signum in held.signal_numbers:
            _raise_interrupt(signum, None)
        return
    previous = {sig: handler for sig in INTERRUPTS if callable(handler := getsignal(sig))}
    _install(dict.fromkeys(previous, held._hold))
    try:
        yield held
    finally:
        _install(previous)
    for signum in held.signal_numbers:  # only reached when the block ended normally
        if signum in previous:
            previous[signum](signum, None)


def ignore_interrupts() -> None:
    """Ignore SIGINT and SIGTERM from now on: the outcome is decided, what is left is reporting.

    Inside :func:`interrupts_as_keyboard_interrupt` the handlers come back at the end of
    its block. Outside the main thread this does nothing.
    """
    if _in_main_thread():
        _install(dict.fromkeys(INTERRUPTS, signal.SIG_IGN))


__all__ = [
    "INTERRUPTS",
    "HeldInterrupts",
    "ignore_interrupts",
    "interrupts_as_keyboard_interrupt",
    "interrupts_held",
    "interrupts_raise",
    "run_decided",
    "run_started",
]
