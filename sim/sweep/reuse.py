"""Set-up reuse in a local sweep worker: one trimmed aircraft per set-up, one fork per run.

A worker keeps, per :class:`~sim.engine.setup.SetupKey` (model, step, initial condition),
a *set-up process*: forked from the worker, it loads and trims the aircraft once
(:func:`sim.engine.setup.fresh_trimmed_aircraft`), flies one step of a throw-away run so
that every module a run needs is imported, freezes its objects out of the garbage
collector's reach (``gc.freeze``, so that children share its pages) and then waits for
runs. For each run it forks a child that takes the trimmed aircraft
(:func:`sim.engine.setup.hold`), applies the run's own parts (turbulence and its seed,
pilot, plan), flies and logs it exactly as :func:`sim.sweep.worker.execute` does in a fresh
process, sends its row back and ends with ``os._exit``. Forked from the same memory, every
child starts from the trimmed state bit for bit.

* A child that dies (a pilot that ends its process, a signal) is reported as its run's
  ``worker_died`` row with its exit code; the set-up process and the worker go on.
* A set-up that fails (a model that does not load, a trim that fails) or a set-up process
  that dies is not retried: the runs of that key are flown fresh in the worker, as
  without reuse, so they fail or die exactly as they would have.
* Each process dies with its parent (``PR_SET_PDEATHSIG``): kill -9 of the sweep ends its
  workers, their set-up processes and the runs they fork. SIGINT is ignored by all of them,
  as by the worker: the sweep's process handles it.
* At most :data:`MAX_SETUPS` set-up processes per worker. When another is needed, the least
  recently used one ends if it has not flown for :data:`IDLE_RUNS` runs; otherwise the run
  is set up fresh (many set-ups interleaved cost no more than without reuse).

Linux only (``os.fork`` from a process with a known set of threads, ``/proc/self/fd``);
elsewhere :func:`available` is False and every run is set up fresh.
"""

from __future__ import annotations

import gc
import os
import pickle
import select
import shutil
import signal
import struct
import sys
import tempfile
import time
import warnings
from collections import OrderedDict
from collections.abc import Iterable
from typing import Any

from sim.sweep.worker import Row, SweepTask, died_row, execute

MAX_SETUPS = 4
"""Set-up processes a worker keeps (one per distinct set-up)."""
IDLE_RUNS = 16
"""Runs of a worker without a set-up process's key after which it may end for another."""
_PR_SET_PDEATHSIG = 1
_HEADER = struct.Struct("<Q")


def available() -> bool:
    """Whether runs can be forked from a held set-up here (Linux)."""
    return sys.platform.startswith("linux") and hasattr(os, "fork")


def exit_with_parent(parent_pid: int) -> None:
    """Have the kernel end this process (SIGKILL) when ``parent_pid``, its parent, ends.

    Linux only (``PR_SET_PDEATHSIG``; elsewhere nothing is asked). If the parent is already
    gone, this process ends at once.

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
    if os.getppid() != parent_pid:
        os._exit(1)


def _send(fd: int, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        view = view[os.write(fd, view) :]


def _read_exactly(fd: int, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        chunk = os.read(fd, min(n - got, 1 << 20))
        if not chunk:
            return None
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _recv(fd: int) -> Any:
    """The next object on ``fd``; None at its end (or a torn message)."""
    header = _read_exactly(fd, _HEADER.size)
    if header is None:
        return None
    data = _read_exactly(fd, _HEADER.unpack(header)[0])
    return None if data is None else pickle.loads(data)


def _fork() -> int:
    with warnings.catch_warnings():  # Python >= 3.12 warns of forking with threads: see available()
        warnings.simplefilter("ignore", DeprecationWarning)
        return os.fork()


def _serve(task: SweepTask, requests: int, replies: int) -> None:
    """The set-up process: trim once, then fork a child per run asked for on ``requests``."""
    from pilots.delays import DelaySpec
    from sim.engine.blas_threads import one_blas_thread
    from sim.engine.run import run
    from sim.engine.setup import fresh_trimmed_aircraft, hold, run_task, setup_key
    from sim.engine.spec import RunSpec

    spec = RunSpec(task["config"])
    folder = tempfile.mkdtemp(prefix="pitl-setup-")
    try:
        the_task = run_task(spec)
        key = setup_key(spec, the_task)
        if not spec.is_custom_pilot and not spec.is_human_pilot:  # imports, caches: once, not per child
            one_step = RunSpec(dict(spec.config, duration_s=spec.dt))
            for warm in (one_step, one_step.with_delay(DelaySpec("pade", spec.delay.tau or 0.3, 2))):
                run(warm, folder)  # a sweep's baseline comes first; its Padé runs import scipy.linalg
        import sim.logs.recorder  # noqa: F401  (the children log)

        aircraft = fresh_trimmed_aircraft(spec, folder, the_task)
    except Exception as exc:
        _send(replies, ("failed", f"{type(exc).__name__}: {exc}".splitlines()[0]))
        return
    _send(replies, ("ready", None))
    one_blas_thread().__enter__()  # for good: a run would restore BLAS's threads, which then spin
    gc.freeze()  # the collector would touch (and so copy) every page in every child
    me = os.getpid()
    held, writes_files = [aircraft], aircraft.writes_files  # the one reference, that a child can drop
    del aircraft

    def spawn() -> tuple[int, int]:
        """A child, forked ahead of its run: it waits for its task on a pipe of its own."""
        task_r, task_w = os.pipe()
        pid = _fork()
        if pid == 0:  # the run
            code = 1
            try:
                os.close(task_w)
                os.close(requests)
                exit_with_parent(me)
                asked = _recv(task_r)
                if asked is not None:
                    hold(key, held[0])
                    if writes_files:  # the run's alone: freed when it ends, which closes its files
                        held.clear()  # (else kept: freeing every JSBSim object would copy their pages)
                    _reply(replies, ("row", execute(asked)), folder)
                code = 0
            finally:
                os._exit(code)
        os.close(task_r)
        return pid, task_w

    ahead = spawn()
    while True:
        asked = _recv(requests)
        if asked is None:  # the worker closed its end, or died
            break
        pid, task_w = ahead
        try:
            _send(task_w, asked)
        except OSError:  # it died waiting (a signal): another takes the run
            os.waitpid(pid, 0)
            pid, task_w = spawn()
            _send(task_w, asked)
        os.close(task_w)
        ahead = spawn()  # while this run flies, not after it
        _, status = os.waitpid(pid, 0)
        if status != 0:  # after its row, if it sent one: the worker takes the first for its run
            _send(replies, ("died", asked["run_id"], os.waitstatus_to_exitcode(status)))
    os.close(ahead[1])
    os.waitpid(ahead[0], 0)
    shutil.rmtree(folder, ignore_errors=True)


def _reply(fd: int, reply: tuple[str, Any], folder: str) -> None:
    """Send a run's reply in one write (atomic on a pipe), a large one through a file."""
    data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
    if _HEADER.size + len(data) > select.PIPE_BUF:
        path = os.path.join(folder, f"row-{os.getpid()}.pickle")
        with open(path, "wb") as f:
            f.write(data)
        data = pickle.dumps(("file", reply[1]["run_id"], path), protocol=pickle.HIGHEST_PROTOCOL)
    os.write(fd, _HEADER.pack(len(data)) + data)


class _Setup:
    """A set-up process, seen from the worker."""

    def __init__(self, task: SweepTask, inherited: Iterable[int]) -> None:
        requests_r, self.requests = os.pipe()
        self.replies, replies_w = os.pipe()
        worker = os.getpid()
        self.pid = _fork()
        if self.pid == 0:
            code = 1
            try:
                for fd in (self.requests, self.replies, *inherited):
                    os.close(fd)
                exit_with_parent(worker)
                _serve(task, requests_r, replies_w)
                code = 0
            finally:
                os._exit(code)
        os.close(requests_r)
        os.close(replies_w)
        reply = _recv(self.replies)
        self.ready = reply is not None and reply[0] == "ready"
        self.why = "its set-up process died" if reply is None else str(reply[1])

    @property
    def fds(self) -> tuple[int, int]:
        return self.requests, self.replies

    def fly(self, task: SweepTask) -> tuple[str, Any] | None:
        """("row", row) or ("died", exit code) of one forked run; None if the set-up process died."""
        try:
            _send(self.requests, task)
        except OSError:
            return None
        while True:
            reply = _recv(self.replies)
            if reply is None:
                return None
            if reply[0] == "row" and reply[1]["run_id"] == task["run_id"]:
                return reply
            if reply[0] == "file" and reply[1] == task["run_id"]:
                with open(reply[2], "rb") as f:
                    found = pickle.loads(f.read())
                os.unlink(reply[2])
                return found
            if reply[0] == "died" and reply[1] == task["run_id"]:
                return "died", reply[2]
            # else: an earlier run's child that died after sending its row

    def close(self) -> None:
        for fd in self.fds:
            try:
                os.close(fd)
            except OSError:
                pass
        try:
            os.waitpid(self.pid, 0)  # it ends at the end of its requests
        except ChildProcessError:
            pass


class SetupReuse:
    """Flies sweep tasks in children forked from set-up processes, one per set-up key.

    Parameters
    ----------
    inherited : iterable of int
        Descriptors of this process that its set-up processes must not keep open (the
        worker's pipe to the sweep), so that their ends are seen where they belong.
    max_setups : int
        Set-up processes kept at once.
    """

    def __init__(self, inherited: Iterable[int] = (), max_setups: int = MAX_SETUPS) -> None:
        self._inherited = tuple(inherited)
        self._max = max_setups
        self._setups: OrderedDict[Any, _Setup] = OrderedDict()
        self._fresh: set[Any] = set()  # keys whose set-up failed: flown fresh here
        self._runs = 0
        self._last_run: dict[Any, int] = {}  # key -> self._runs when it last flew
        self.forked = 0
        """Runs flown in a child forked from a held set-up."""
        self.set_up = 0
        """Set-up processes started (each paid one fresh set-up)."""

    def execute(self, task: SweepTask) -> Row:
        """Fly one task; its row as :func:`sim.sweep.worker.execute` gives it (never raises).

        A child that dies gives a ``worker_died`` row; ``elapsed_s`` includes the fork.

        Parameters
        ----------
        task : SweepTask
            The run.
        """
        t0 = time.perf_counter()
        try:
            from sim.engine.setup import setup_key
            from sim.engine.spec import RunSpec

            key = setup_key(RunSpec(task["config"]))
        except Exception:  # a bad config: the fresh path turns it into its row
            return execute(task)
        self._runs += 1
        setup = self._setup(key, task)
        if setup is None:
            return execute(task)
        reply = setup.fly(task)
        if reply is None:  # the set-up process itself died: its runs are flown fresh from now on
            self._drop(key)
            self._fresh.add(key)
            return execute(task)
        kind, value = reply
        self.forked += 1
        if kind == "died":
            return died_row(task, f"worker process died (exit code {value})")
        row: Row = value
        row["elapsed_s"] = time.perf_counter() - t0
        return row

    def _setup(self, key: Any, task: SweepTask) -> _Setup | None:
        if key in self._fresh:
            return None
        setup = self._setups.get(key)
        if setup is not None:
            self._setups.move_to_end(key)
            self._last_run[key] = self._runs
            return setup
        if len(self._setups) >= self._max:
            oldest = next(iter(self._setups))
            if self._runs - self._last_run[oldest] <= IDLE_RUNS:
                return None  # all in use lately: this one is set up fresh
            self._drop(oldest)
        others = [fd for s in self._setups.values() for fd in s.fds]
        setup = _Setup(task, (*self._inherited, *others))
        self.set_up += 1
        if not setup.ready:
            setup.close()
            self._fresh.add(key)
            return None
        self._setups[key] = setup
        self._last_run[key] = self._runs
        return setup

    def _drop(self, key: Any) -> None:
        self._setups.pop(key).close()

    def close(self) -> None:
        """End every set-up process."""
        while self._setups:
            self._drop(next(iter(self._setups)))


__all__ = ["MAX_SETUPS", "SetupReuse", "available", "exit_with_parent"]
