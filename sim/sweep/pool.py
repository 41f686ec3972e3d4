"""Executors for sweeps: local worker processes that survive a dead worker, and Dask.

Both expose ``capacity``, ``submit(key, task)``, ``poll(timeout) -> [(key, row)]`` and
``close()``. A task whose worker dies comes back as a row with status ``worker_died``.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import os
import queue
import signal
import threading
import time
from collections.abc import Callable, Mapping
from multiprocessing.connection import Connection, wait
from multiprocessing.context import ForkContext, ForkServerContext, SpawnContext
from typing import TYPE_CHECKING, Any, Protocol

from pilots.errors import SweepError
from sim.parent_watch import die_with_parent
from sim.sweep.reuse import SetupReuse, available
from sim.sweep.worker import Row, SweepTask, died_row, execute, execute_batch

if TYPE_CHECKING:
    from distributed import Future


class Pool(Protocol):
    """What :func:`sim.sweep.runner.run_sweep` needs from a pool of workers."""

    capacity: int
    """Batches the pool takes at once (the runner keeps at most this many in flight)."""
    writes_logs: bool
    """True if workers write ``runs_dir`` themselves (same machine); False: logs come back as bytes."""

    @property
    def busy(self) -> int:
        """Batches in flight."""
        ...

    def submit(self, tasks: list[SweepTask]) -> None:
        """Start a batch of tasks; their rows come back from :meth:`poll`."""

    def poll(self, timeout: float | None) -> list[Row]:
        """Rows of finished runs (waiting at most ``timeout`` s for the first)."""

    def close(self) -> None:
        """Stop the workers."""


LOCAL_HOST = "127.0.0.1"
"""Where ``--dask-local``'s scheduler, workers and HTTP servers listen."""
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss")
"""Address schemes ``--scheduler`` accepts (``SCHEME://HOST:PORT``)."""
BATCHES_PER_WORKER = 2
"""Batches a local worker holds at once: the one it flies and the next."""


def _worker_main(conn: Connection, parent_pid: int | None = None, reuse_setups: bool = False) -> None:
    # Ctrl-C reaches the whole process group: only the parent handles it (and stops us)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if parent_pid is not None:
        die_with_parent(parent_pid)
    reuse = SetupReuse() if reuse_setups and available() else None
    try:
        _serve_batches(conn, execute if reuse is None else reuse.execute)
    finally:
        if reuse is not None:
            reuse.close()


def _serve_batches(conn: Connection, fly: Callable[[SweepTask], Row]) -> None:
    batches: queue.SimpleQueue[list[SweepTask] | None] = queue.SimpleQueue()

    def read() -> None:
        """Take batches off the pipe as they come, so the client never blocks sending one
        while this worker is sending rows (a batch of long runs carries their baselines'
        signals: more than a pipe holds)."""
        while True:
            try:
                tasks = conn.recv()
            except (EOFError, OSError):
                tasks = None
            batches.put(tasks)
            if tasks is None:
                return

    threading.Thread(target=read, name="pitl-batches", daemon=True).start()
    while True:
        tasks = batches.get()
        if tasks is None:
            return
        for task in tasks:  # each row as its run ends, then None: the batch is done
            conn.send(fly(task))
        conn.send(None)


Context = SpawnContext | ForkServerContext | ForkContext


def _context(start_method: str) -> Context:
    ctx = mp.get_context(start_method)
    assert isinstance(ctx, SpawnContext | ForkServerContext | ForkContext)
    return ctx


class _Worker:
    def __init__(self, ctx: Context, reuse_setups: bool) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, os.getpid(), reuse_setups), daemon=True)
        self.process.start()
        child.close()
        self.tasks: list[SweepTask] = []  # runs of its batches not reported yet, in order
        self.queued = 0  # batches sent and not finished


class LocalPool:
    """``workers`` long-lived processes; a dead one is replaced, its run reported failed.

    A worker reports each run of its batch as it ends, and holds the next batch already
    (:data:`BATCHES_PER_WORKER`), so it never waits for the client between batches. When
    it dies, the run it was flying is recorded as ``worker_died`` and the rest of its
    batches go to its replacement.

    With ``reuse_setups``, each worker reuses set-ups (:mod:`sim.sweep.reuse`): per distinct
    aircraft, step and initial condition it loads and trims once and forks a child per run,
    whose results are bit-identical to a fresh set-up's; a child that dies is its run's
    ``worker_died`` row. Off by default: on the 2-core VM it was measured on, a forked short
    run cost more CPU than a fresh set-up saves (its copy-on-write page faults,
    ``bench/bench_sweep_scale.py``).

    Parameters
    ----------
    workers : int
        Worker processes.
    start_method : str
        multiprocessing start method (``spawn`` is safe with threads in the parent).
    reuse_setups : bool
        Fork each run from a held set-up (Linux only; elsewhere every run is set up fresh
        in the worker).
    """

    writes_logs = True

    def __init__(self, workers: int, start_method: str = "spawn", reuse_setups: bool = False) -> None:
        self._ctx = _context(start_method)
        self._reuse_setups = reuse_setups
        self.capacity = workers * BATCHES_PER_WORKER
        self._workers = [_Worker(self._ctx, reuse_setups) for _ in range(workers)]
        self.restarts = 0
        self.batches = 0

    @property
    def busy(self) -> int:
        """Batches sent to workers and not finished."""
        return sum(w.queued for w in self._workers)

    def submit(self, tasks: list[SweepTask]) -> None:
        """Send a batch to the least busy worker (the caller keeps at most ``capacity`` in flight)."""
        worker = min(self._workers, key=lambda w: w.queued)
        self.batches += 1
        self._send(worker, list(tasks))

    @staticmethod
    def _send(worker: _Worker, tasks: list[SweepTask]) -> None:
        worker.tasks += tasks
        worker.queued += 1
        try:
            worker.conn.send(tasks)
        except OSError:  # it died before the client noticed (BrokenPipeError): the batch stays
            pass  # queued; poll() sees the death and hands its runs to the replacement

    def poll(self, timeout: float | None) -> list[Row]:
        """Rows of finished runs (waiting at most ``timeout`` s for the first)."""
        busy = [w for w in self._workers if w.queued]
        if not busy:
            return []
        ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout))
        done: list[Row] = []
        for w in busy:
            if w.conn in ready or w.process.sentinel in ready:
                done += self._drain(w)
        return done

    def _drain(self, w: _Worker) -> list[Row]:
        rows: list[Row] = []
        alive = True
        while w.queued:
            try:
                if not w.conn.poll():
                    break
                row = w.conn.recv()
            except (EOFError, OSError):
                alive = False
                break
            if row is None:
                w.queued -= 1
            else:
                w.tasks.pop(0)
                rows.append(row)
        if w.queued and (not alive or not w.process.is_alive()):
            w.process.join(1.0)
            if w.tasks:  # the run it was flying; the rest of its batches go to its replacement
                rows.append(died_row(w.tasks[0], f"worker process died (exit code {w.process.exitcode})"))
            rest = w.tasks[1:]
            new = self._replace(w)
            if rest:
                self._send(new, rest)
        return rows

    def _replace(self, worker: _Worker) -> _Worker:
        worker.conn.close()
        new = self._workers[self._workers.index(worker)] = _Worker(self._ctx, self._reuse_setups)
        self.restarts += 1
        return new

    def close(self) -> None:
        """Stop every worker (busy ones, and a pool that never got work, are terminated)."""
        unused = self.batches == 0  # e.g. bad input found while the workers were starting
        for w in self._workers:
            try:
                if not w.queued and not unused:
                    w.conn.send(None)
                else:
                    w.process.terminate()
            except (OSError, BrokenPipeError):
                pass
        for w in self._workers:
            w.process.join(2.0)
            if w.process.is_alive():
                w.process.kill()
                w.process.join(1.0)
            w.conn.close()


def check_scheduler_address(address: str) -> str:
    """``address`` if it has the form ``SCHEME://HOST:PORT`` with a known scheme.

    A bare ``HOST:PORT`` means ``tcp://HOST:PORT``.

    Raises
    ------
    SweepError
        An unknown scheme, no port, or a port outside 1..65535.
    """
    scheme, sep, location = str(address).partition("://")
    if not sep:
        scheme, location = "tcp", str(address)
    if scheme not in SCHEDULER_SCHEMES:
        raise SweepError(
            f"--scheduler: unknown scheme {scheme!r} in {address!r} "
            f"(expected one of {', '.join(SCHEDULER_SCHEMES)}, as tcp://HOST:PORT)"
        )
    host, colon, port = location.rpartition(":")
    if not colon or not host or location.endswith("]"):
        raise SweepError(f"--scheduler: {address!r} has no port (expected {scheme}://HOST:PORT)")
    if not port.isdigit() or not 1 <= int(port) <= 65535:
        raise SweepError(f"--scheduler: port must be an integer in 1..65535, got {port!r} in {address!r}")
    return f"{scheme}://{location}"


async def _identity(address: str, timeout: float) -> dict[str, Any]:
    from distributed.comm.addressing import parse_address, parse_host_port
    from distributed.comm.core import connect

    scheme, location = parse_address(address)
    if scheme in ("tcp", "tls"):
        # a plain TCP connect first: a refused port is an OSError at once, where distributed's
        # connect retries it until its timeout, which races the time limit below
        host, port = parse_host_port(location)
        _, writer = await asyncio.wait_for(asyncio.open_connection(host, port), timeout)
        writer.close()
    comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
    try:
        await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
        return await asyncio.wait_for(comm.read(), timeout)
    finally:
        comm.abort()


def probe_scheduler(address: str, timeout: float = 3.0) -> None:
    """Check within ``timeout`` s that a Dask scheduler answers at ``address``.

    ``distributed.Client`` waits forever for the handshake of a port that accepts but
    never answers, and fails with ``MemoryError`` on one that answers something else;
    this asks the scheduler for its identity with a hard time limit first.

    Raises
    ------
    SweepError
        Nothing listens there, it does not answer in time, or it is not a Dask scheduler.
    """
    try:
        reply = asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))
    except TimeoutError:
        raise SweepError(
            f"--scheduler: {address!r} did not answer as a Dask scheduler within {timeout:g} s"
        ) from None
    except OSError as exc:
        raise SweepError(
            f"--scheduler: cannot reach Dask scheduler {address!r}: "
            f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None
    except Exception as exc:  # a foreign protocol fails in many ways
        raise SweepError(
            f"--scheduler: {address!r} answers but is not a Dask scheduler ({type(exc).__name__})"
        ) from None
    if not (isinstance(reply, Mapping) and reply.get("type") == "Scheduler"):
        raise SweepError(f"--scheduler: {address!r} answers but is not a Dask scheduler")


def _version_problems(versions: Mapping[str, Any], wanted: str) -> list[str]:
    """Workers whose pitl is missing or of another version, as ``address: why``."""
    problems = []
    for address, found in sorted(versions.items()):
        if isinstance(found, BaseException):
            why = "pitl is not installed" if isinstance(found, ImportError) else f"{type(found).__name__}"
            problems.append(f"{address}: {why}")
        elif found != wanted:
            problems.append(f"{address}: pitl {found}")
    return problems


class DaskPool:
    """Submit batches to a ``dask.distributed`` scheduler (an address, or a new LocalCluster).

    Logs come back through Dask as bytes (``writes_logs`` is False): the workers need no
    disk in common with the client. On connect every worker is asked for its pitl version
    (``importlib.metadata.version("pitl")``); a worker without pitl or with another
    version is refused by name. A batch whose worker is lost is split and its runs are
    submitted again one by one, so only the run that kills a worker is recorded
    ``worker_died``.

    Parameters
    ----------
    scheduler : str, optional
        Address such as ``tcp://host:8786``.
    local_workers : int, optional
        Start a LocalCluster with this many single-threaded worker processes.
    connect_timeout : float
        Seconds to wait for the scheduler, and for its first worker, before raising.
    orphan_timeout_s : float
        Seconds the cluster may have no worker at all while runs are pending before
        :meth:`poll` raises ``SweepError``.

    Raises
    ------
    SweepError
        A malformed address, no Dask scheduler answering there in time, no worker, or a
        worker without pitl or with another pitl version.
    """

    writes_logs = False

    def __init__(
        self,
        scheduler: str | None = None,
        local_workers: int | None = None,
        connect_timeout: float = 3.0,
        orphan_timeout_s: float = 60.0,
    ) -> None:
        import dask
        from distributed import Client, LocalCluster

        # one retry: an innocent task sharing a worker with one that kills it is rerun; and a
        # worker holds only the tasks it runs (saturation 1.0), so a death blames those alone.
        # Both are scheduler settings: they apply to a LocalCluster, and an external
        # scheduler needs them in its own config (docs/sweeps.md)
        dask.config.set(
            {"distributed.scheduler.allowed-failures": 1, "distributed.scheduler.worker-saturation": 1.0}
        )
        self._cluster = None
        self._address = scheduler or "LocalCluster"
        self._flag = "--dask-local" if local_workers else "--scheduler"
        if local_workers:
            self._cluster = LocalCluster(
                n_workers=local_workers,
                threads_per_worker=1,
                processes=True,
                host=LOCAL_HOST,  # scheduler, nannies and workers: this machine only
                dashboard_address=None,
                # no dashboard; the scheduler's HTTP server (health, metrics) still starts:
                # on LOCAL_HOST and a free port, not on 8787 of every interface
                scheduler_kwargs={"dashboard": False, "dashboard_address": f"{LOCAL_HOST}:0"},
                silence_logs=logging.ERROR,
            )
            self._client = Client(self._cluster)
        else:
            scheduler = self._address = check_scheduler_address(scheduler or "")
            probe_scheduler(scheduler, connect_timeout)
            try:
                self._client = Client(scheduler, timeout=connect_timeout)
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"--scheduler: cannot reach Dask scheduler {scheduler!r}: {exc}") from None
        try:
            self._check_workers(connect_timeout)
        except BaseException:
            self.close()
            raise
        threads = sum(self._client.nthreads().values())
        # two batches per worker thread: the next one is there when one ends
        self.capacity = max(2, 2 * threads)
        self._futures: dict[Future[list[Row]], list[SweepTask]] = {}
        self._orphan_timeout_s = orphan_timeout_s
        self._orphaned_since: float | None = None
        self._batches = 0

    def _check_workers(self, timeout: float) -> None:
        import importlib.metadata

        from sim import __version__

        try:
            self._client.wait_for_workers(1, timeout=max(timeout, 1.0))
        except TimeoutError:
            raise SweepError(
                f"{self._flag}: {self._address!r} has no Dask workers (none joined within "
                f"{max(timeout, 1.0):g} s); start some with: dask worker {self._address}"
            ) from None
        versions = self._client.run(importlib.metadata.version, "pitl", on_error="return")
        problems = _version_problems(versions, __version__)
        if problems:
            raise SweepError(
                f"{self._flag}: {len(problems)} of {len(versions)} Dask workers cannot run this "
                f"sweep (pitl {__version__} needed): {'; '.join(problems[:3])}"
                + (" ..." if len(problems) > 3 else "")
            )

    @property
    def busy(self) -> int:
        """Batches submitted and not finished."""
        return len(self._futures)

    def submit(self, tasks: list[SweepTask]) -> None:
        """Submit a batch to the Dask cluster."""
        self._batches += 1
        fut = self._client.submit(
            execute_batch, list(tasks), pure=False, retries=0, key=f"pitl-sweep-batch-{self._batches}"
        )
        self._futures[fut] = list(tasks)

    def poll(self, timeout: float | None) -> list[Row]:
        """Rows of finished batches (waiting at most ``timeout`` s for the first).

        Raises
        ------
        SweepError
            Runs are pending and the cluster has had no worker for ``orphan_timeout_s``.
        """
        from distributed import wait as dwait

        if not self._futures:
            return []
        try:
            dwait(list(self._futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            self._check_orphaned()
            return []
        done: list[Row] = []
        for fut in [f for f in self._futures if f.done()]:
            tasks = self._futures.pop(fut)
            try:
                done += fut.result()
            except Exception as exc:  # KilledWorker and friends
                if len(tasks) > 1:  # which run killed it? each alone tells
                    for task in tasks:
                        self.submit([task])
                    continue
                why = (
                    f"{type(exc).__name__}: the Dask worker died running it"
                    if type(exc).__name__ == "KilledWorker"
                    else f"{type(exc).__name__}: {exc}".splitlines()[0]
                )
                done.append(died_row(tasks[0], why))
        return done

    def _check_orphaned(self) -> None:
        if self._client.nthreads():
            self._orphaned_since = None
            return
        now = time.monotonic()
        if self._orphaned_since is None:
            self._orphaned_since = now
        elif now - self._orphaned_since > self._orphan_timeout_s:
            pending = sum(len(t) for t in self._futures.values())
            raise SweepError(
                f"{self._flag}: {self._address!r} has had no Dask worker for "
                f"{self._orphan_timeout_s:g} s with {pending} runs pending; start workers "
                "and add --resume to fly the missing runs"
            )

    def close(self) -> None:
        """Disconnect (and stop a LocalCluster)."""
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
