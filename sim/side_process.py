"""Work beside the main process: a forked child that imports now and runs jobs later.

A command that flies and then draws (``demo``, ``analyze``, ``paper``, ...) spends much of
its time importing matplotlib and Rerun and drawing, one after the other, while the
machine's other core waits. A :class:`SideProcess` is forked at the command's start: it
imports the modules it will need while the main process flies, then runs the jobs it is
given (a figure, a recording) while the main process goes on. Jobs run in the order given;
each one's value or exception comes back through :meth:`Job.result`.

The child is a fork: it shares nothing after the fork but the pipe, so a job's function
must be importable by name and its arguments and result picklable. It never prints; it
ignores SIGINT (Ctrl-C reaches the whole process group, and only the main process decides
what an interrupt means), ends on SIGTERM through ``SystemExit`` (so a file it was writing
with :func:`sim.atomic_file.atomic_write` is removed, not left partial), and ends with
its parent (:func:`sim.parent_watch.die_with_parent`). Where ``os.fork`` does not exist,
jobs run in this process when their result is asked for.
"""

from __future__ import annotations

import importlib
import os
import pickle
import signal
import sys
import time
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager, nullcontext
from multiprocessing import Pipe
from multiprocessing.connection import Connection
from types import TracebackType
from typing import Any

from sim.parent_watch import die_with_parent

STOP_WAIT_S = 30.0
"""How long :meth:`SideProcess.close` waits for the child to end before killing it."""


class SideProcessDied(RuntimeError):
    """The side process ended before it returned a job's result (killed, out of memory)."""


class Job:
    """One job given to a :class:`SideProcess`: its result is asked for with :meth:`result`.

    Parameters
    ----------
    owner : SideProcess
        The side process running the job.
    index : int
        The job's place in the order jobs were given.
    """

    def __init__(self, owner: SideProcess, index: int) -> None:
        self._owner = owner
        self._index = index

    def result(self) -> Any:
        """The job's return value, waiting for it; its exception, raised here.

        Returns
        -------
        object
            What the job's function returned.

        Raises
        ------
        SideProcessDied
            The side process ended before sending the result.
        """
        return self._owner._result(self._index)


def _child(conn: Connection, parent_pid: int, preload: Sequence[str]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    sys.unraisablehook = _unraisable
    die_with_parent(parent_pid)
    for name in preload:
        try:
            importlib.import_module(name)
        except Exception:  # the job that needs it raises it, in the parent
            pass
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        fn, args, kwargs = job
        try:
            reply = ("ok", fn(*args, **kwargs))
        except Exception as exc:  # every failure goes back to the parent, to be raised there
            reply = ("error", _picklable(exc))
        conn.send(reply)


def _exit_on_sigterm(signum: int, frame: object) -> None:
    raise SystemExit(1)


def _unraisable(unraisable: Any) -> None:
    """Where Python cannot raise (a weakref callback of the import system, a ``__del__``).

    SIGTERM's ``SystemExit`` landing there would be printed and then ignored, and the child
    would go on: it ends at once instead (nothing is being written there). Anything else stays
    silent: the child never prints.
    """
    if isinstance(unraisable.exc_value, SystemExit):
        os._exit(1)


def _picklable(exc: Exception) -> Exception:
    """``exc`` if it survives a round trip through pickle, else a RuntimeError naming it."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:  # an exception type pickle cannot rebuild
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


class SideProcess:
    """A child forked now, importing ``preload``, that runs jobs beside this process.

    Parameters
    ----------
    preload : sequence of str
        Modules the child imports at once, while this process goes on (``"sim.figures"``
        for matplotlib, ``"sim.review.recording"`` for Rerun). One that fails to import is
        left for the job that needs it to report.

    Notes
    -----
    Use it as a context manager: leaving the block normally waits for the jobs given; leaving
    it with an exception stops the child (SIGTERM, then SIGKILL after :data:`STOP_WAIT_S`).
    """

    def __init__(self, preload: Sequence[str] = ()) -> None:
        self._results: dict[int, tuple[str, Any]] = {}
        self._given = 0
        self._pid: int | None = None
        self._conn: Connection | None = None
        if not hasattr(os, "fork"):
            self._local: list[tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]]] = []
            return
        parent_pid = os.getpid()
        mine, theirs = Pipe()
        for stream in (sys.stdout, sys.stderr):  # nothing buffered here is written twice
            stream.flush()
        pid = os.fork()
        if pid == 0:  # the child: never returns into the caller's code
            code = 0
            try:
                mine.close()
                _child(theirs, parent_pid, preload)
            except BaseException:  # SystemExit on SIGTERM, a broken pipe
                code = 1
            finally:
                os._exit(code)
        theirs.close()
        self._pid, self._conn = pid, mine

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Job:
        """Give the child ``fn(*args, **kwargs)`` to run after the jobs given before it.

        Parameters
        ----------
        fn : callable
            A function importable by name (a module-level function).
        *args, **kwargs
            Its arguments (picklable).

        Returns
        -------
        Job
            Ask it for the result.
        """
        index = self._given
        self._given += 1
        if self._conn is None:
            self._local.append((fn, args, kwargs))
        else:
            try:
                self._conn.send((fn, args, kwargs))
            except (BrokenPipeError, ConnectionResetError):
                self._results[index] = ("died", None)
        return Job(self, index)

    def _result(self, index: int) -> Any:
        while index not in self._results:
            received = len(self._results)
            self._results[received] = self._receive(received)
        kind, value = self._results[index]
        if kind == "error":
            raise value
        if kind == "died":
            raise SideProcessDied(f"the side process ended before returning job {index + 1}")
        return value

    def _receive(self, index: int) -> tuple[str, Any]:
        if self._conn is None:
            fn, args, kwargs = self._local[index]
            try:
                return ("ok", fn(*args, **kwargs))
            except Exception as exc:  # the same outcome as in a child
                return ("error", exc)
        try:
            reply: tuple[str, Any] = self._conn.recv()
        except (EOFError, OSError):
            return ("died", None)
        return reply

    def close(self, abort: bool = False) -> None:
        """End the child: after its jobs (``abort`` False), or at once (SIGTERM, then SIGKILL).

        Parameters
        ----------
        abort : bool
            Stop the child without waiting for its jobs.
        """
        if self._pid is None or self._conn is None:
            return
        if not abort:  # a result nobody reads would hold the child in its send
            while len(self._results) < self._given:
                self._results[len(self._results)] = self._receive(len(self._results))
        pid, conn = self._pid, self._conn
        self._pid = self._conn = None
        if abort:
            conn.close()  # a child that is not in a job ends on the pipe's end, signal or not
            _signal(pid, signal.SIGTERM)
        else:
            try:
                conn.send(None)
            except OSError:
                pass
        deadline = time.monotonic() + STOP_WAIT_S
        while os.waitpid(pid, os.WNOHANG) == (0, 0):
            if time.monotonic() > deadline:
                _signal(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                break
            time.sleep(0.005)
        if not abort:
            conn.close()

    def __enter__(self) -> SideProcess:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close(abort=exc_type is not None)


def _signal(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


FIGURE_MODULES = ("sim.figures",)
"""What a figure process imports at once: matplotlib's figure and Agg canvas."""


def figure_process(enabled: bool = True) -> AbstractContextManager[SideProcess | None]:
    """A :class:`SideProcess` importing matplotlib (:data:`FIGURE_MODULES`), or None.

    Parameters
    ----------
    enabled : bool
        False (``--no-plots``): no process is forked, the context gives None.

    Returns
    -------
    context manager
        Gives the side process (or None) and ends it on leaving.
    """
    return SideProcess(FIGURE_MODULES) if enabled else nullcontext(None)
