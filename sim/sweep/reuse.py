"""Set-up reuse in a local sweep worker: one trimmed aircraft per set-up, one fork per run.

A worker keeps, per :class:`~sim.engine.setup.SetupKey` (model, step, initial condition),
an aircraft it has loaded and trimmed once (:func:`sim.engine.setup.fresh_trimmed_aircraft`)
and never steps. For each run it forks a child that takes that aircraft
(:func:`sim.engine.setup.hold`), applies the run's own parts (turbulence and its seed,
pilot, plan), flies and logs it exactly as :func:`sim.sweep.worker.execute` does in a fresh
process, sends its row back through a pipe and ends with ``os._exit``. Forked from the same
memory, every child starts from the trimmed state bit for bit. Before its first set-up the
worker flies two one-step runs (the run's own and a Padé one), so that every module a run
imports is imported once, here, not in each child; after each set-up its objects are
frozen out of the garbage collector's reach (``gc.freeze``: children share their pages).

* A child that dies (a pilot that ends its process, a signal) is its run's ``worker_died``
  row with its exit code; the worker goes on.
* A set-up that fails (a model that does not load, a trim that fails) is not retried: the
  runs of that key are flown fresh, as without reuse, so they fail as they would have.
* A child dies with the worker (``PR_SET_PDEATHSIG``), the worker with the sweep: kill -9
  of the sweep leaves nothing. SIGINT is ignored by both: the sweep's process handles it.
* At most :data:`MAX_SETUPS` aircraft per worker; the least recently used one is dropped
  when another is needed (which then costs one fresh set-up).

Linux only (``os.fork`` from a worker whose other threads hold no lock while they wait,
``/proc/self/fd``); elsewhere :func:`available` is False and every run is set up fresh.
:class:`~sim.sweep.pool.LocalPool` uses it only when asked (``reuse_setups=True``): on the
2-core VM it was measured on, a forked short run's copy-on-write page faults cost more CPU
than the fresh set-up they replace (docs/sweeps.md, ``bench/bench_sweep_scale.py``).
"""

from __future__ import annotations

import gc
import os
import pickle
import shutil
import struct
import sys
import tempfile
import time
import warnings
from collections import OrderedDict
from typing import Any

from sim.parent_watch import exit_with_parent
from sim.sweep.worker import Row, SweepTask, died_row, execute

MAX_SETUPS = 4
"""Trimmed aircraft a worker keeps (one per distinct set-up)."""
_HEADER = struct.Struct("<Q")


def available() -> bool:
    """Whether runs can be forked from a held set-up here (Linux)."""
    return sys.platform.startswith("linux") and hasattr(os, "fork")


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


def _warm_up(spec: Any, folder: str) -> None:
    """Fly one step of ``spec`` and of its Padé-2 twin here: imports and caches, once, not per child."""
    from pilots.delays import DelaySpec
    from sim.engine.run import run
    from sim.engine.spec import RunSpec
    from sim.logs.recorder import McapRecorder

    one_step = RunSpec(dict(spec.config, duration_s=spec.dt))
    for warm in (one_step, one_step.with_delay(DelaySpec("pade", spec.delay.tau or 0.3, 2))):
        run(warm, folder, McapRecorder(os.path.join(folder, "warm-up.mcap")))  # a baseline's Padé
        # runs come next and import scipy.linalg; the children log


class SetupReuse:
    """Flies sweep tasks in children forked from trimmed aircraft kept in this process.

    Parameters
    ----------
    max_setups : int
        Trimmed aircraft kept at once (least recently used dropped first).
    """

    def __init__(self, max_setups: int = MAX_SETUPS) -> None:
        self._max = max_setups
        self._setups: OrderedDict[Any, Any] = OrderedDict()  # key -> trimmed JSBSimAircraft
        self._fresh: set[Any] = set()  # keys whose set-up failed: flown fresh
        self._folder = tempfile.mkdtemp(prefix="pitl-setup-")  # the held aircraft's JSBSim files
        self._warm = False
        self._ended: list[int] = []  # children that sent their row and are ending
        self.forked = 0
        """Runs flown in a child forked from a held set-up."""
        self.set_up = 0
        """Set-ups done to be held (each one fresh set-up)."""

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

            spec = RunSpec(task["config"])
            key = setup_key(spec)
        except Exception:  # a bad config: the fresh path turns it into its row
            return execute(task)
        if not self._setup(key, spec):
            return execute(task)
        reply = self._fly(key, task)
        self.forked += 1
        if reply[0] == "died":
            return died_row(task, f"worker process died (exit code {reply[1]})")
        row: Row = reply[1]
        row["elapsed_s"] = time.perf_counter() - t0
        return row

    def _setup(self, key: Any, spec: Any) -> bool:
        """Whether the trimmed aircraft of ``key`` is held (set up now if it was not)."""
        if key in self._fresh:
            return False
        if key in self._setups:
            self._setups.move_to_end(key)
            return True
        from sim.engine.blas_threads import one_blas_thread
        from sim.engine.setup import fresh_trimmed_aircraft

        try:
            if not self._warm:
                if not spec.is_custom_pilot and not spec.is_human_pilot:  # a user's may end the process
                    _warm_up(spec, self._folder)
                one_blas_thread().__enter__()  # for good: set in a child, BLAS's threads restart, spinning
                self._warm = True
            aircraft = fresh_trimmed_aircraft(
                spec, os.path.join(self._folder, str(len(self._fresh) + self.set_up))
            )
        except Exception:
            self._fresh.add(key)
            return False
        self.set_up += 1
        while len(self._setups) >= self._max:
            self._setups.popitem(last=False)
        self._setups[key] = aircraft
        gc.collect()
        gc.freeze()  # the collector would touch (and so copy) every page in every child
        return True

    def _fly(self, key: Any, task: SweepTask) -> tuple[str, Any]:
        from sim.engine.setup import hold

        self._reap(block=False)
        rows_r, rows_w = os.pipe()
        worker = os.getpid()
        pid = _fork()
        if pid == 0:  # the run
            code = 1
            try:
                os.close(rows_r)
                exit_with_parent(worker)
                hold(key, self._setups[key])
                if self._setups[key].writes_files:  # the run's alone: freed when it ends, which
                    self._setups.clear()  # closes its files (else kept: freeing every JSBSim
                _send(rows_w, execute(task))  # object would copy its pages)
                code = 0
            finally:
                os._exit(code)
        os.close(rows_w)
        row = _recv(rows_r)
        os.close(rows_r)
        if row is not None:  # whole: the child ends while the worker goes on
            self._ended.append(pid)
            return "row", row
        _, status = os.waitpid(pid, 0)
        return "died", os.waitstatus_to_exitcode(status)

    def _reap(self, block: bool) -> None:
        for pid in list(self._ended):
            try:
                done, _ = os.waitpid(pid, 0 if block else os.WNOHANG)
            except ChildProcessError:
                done = pid
            if done:
                self._ended.remove(pid)

    def close(self) -> None:
        """Wait for the children still ending; drop the held aircraft and their folder."""
        self._reap(block=True)
        self._setups.clear()
        shutil.rmtree(self._folder, ignore_errors=True)


__all__ = ["MAX_SETUPS", "SetupReuse", "available"]
