"""Batch sweeps over Padé order × delay τ (× grid keys) with exact-delay baselines.

Every run's log ends up in ``DIR/runs/<run_id>.mcap`` and its row in ``DIR/summary.csv``
as it finishes. Baselines are scheduled first; a Padé run is scheduled once its baseline's
row is in, with the baseline's θ, δe and time arrays in its task, so that its worker
computes the deviation without reading any file (a baseline that failed becomes a note in
the Padé run's reason). Runs travel in batches sized to about a second of flying. A pool
whose workers cannot write ``DIR/runs`` returns each log as bytes, written here.
``resume=True`` skips every id already in ``summary.csv``.

While a sweep runs, its folder is locked (``fcntl.flock`` on ``DIR/.sweep.lock``; the
kernel releases it when the process dies, even by SIGKILL). ``DIR/sweep.json`` records
the settings and run ids, so ``--resume`` can refuse a folder of another sweep.
"""

from __future__ import annotations

import fcntl
import json
import os
import statistics
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pilots.errors import ConfigError, SweepError
from scenarios.user_files import load_json
from sim.sweep.grid import SweepPoint
from sim.sweep.pool import Pool
from sim.sweep.summary import SummaryWriter, columns, read_rows

LOCK_NAME = ".sweep.lock"
MANIFEST_NAME = "sweep.json"
MAX_MANIFEST_BYTES = 50_000_000
"""Largest ``sweep.json`` read: the settings and 100000 run ids are about 2 MB."""
_HELD: dict[Path, int] = {}  # folder -> lock file descriptor held by this process

DEFAULT_TOLERANCES = (0.1, 0.01, 0.001)
FAILED = ("crashed", "diverged", "error", "worker_died", "interrupted")


@dataclass
class Progress:
    """Counts passed to the progress callback after every finished run.

    Attributes
    ----------
    done : int
        Runs finished (rows written) by this call of :func:`run_sweep`.
    total : int
        Runs this call flies: the points not already in ``summary.csv``.
    failures : int
        Finished runs whose status is one of :data:`FAILED`.
    elapsed_s : float
        Wall-clock seconds since the first run was scheduled.
    """

    done: int
    total: int
    failures: int
    elapsed_s: float

    @property
    def eta_s(self) -> float | None:
        """Remaining time at the mean rate so far (None before the first run)."""
        if self.done == 0:
            return None
        return self.elapsed_s / self.done * (self.total - self.done)


def _row(point: SweepPoint, result: dict) -> dict:
    row = {
        "run_id": point.run_id,
        "delay": "exact" if point.is_baseline else f"pade:{point.order}",
        "order": "" if point.order is None else point.order,
        "tau": point.tau,
        "baseline_id": point.baseline_id or "",
        **point.grid,
    }
    if point.channel is not None:
        row["channel"] = point.channel
    row.update({k: v for k, v in result.items() if k != "run_id"})
    if isinstance(row.get("elapsed_s"), float):
        row["elapsed_s"] = f"{row['elapsed_s']:.4f}"
    return row


@contextmanager
def locked_folder(out: Path) -> Iterator[None]:
    """Hold the sweep folder's lock for the block (re-entrant within one process).

    Parameters
    ----------
    out : Path
        Sweep folder (created if missing); the lock is ``out/.sweep.lock``, holding the
        pid of the process that has it.

    Raises
    ------
    SweepError
        Another process (a running sweep) holds it.
    """
    key = Path(out).resolve()
    if key in _HELD:
        yield
        return
    key.mkdir(parents=True, exist_ok=True)
    fd = os.open(key / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise SweepError(
            f"--out {out}: another pitl sweep (pid {holder}) is running in this "
            "folder; wait for it to end or use another --out"
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _HELD[key] = fd
    try:
        yield
    finally:
        del _HELD[key]
        os.close(fd)  # releases the lock


def manifest(points: Sequence[SweepPoint], settings: Mapping[str, Any] | None = None) -> dict:
    """What ``sweep.json`` records: the settings as given and every run id.

    Parameters
    ----------
    points : sequence of SweepPoint
        Every point of the sweep.
    settings : mapping, optional
        JSON-able description of the sweep (None: ``{}``).

    Returns
    -------
    dict
        ``settings`` (a dict) and ``run_ids`` (sorted).
    """
    return {"settings": dict(settings or {}), "run_ids": sorted(p.run_id for p in points)}


def write_manifest(out: Path, wanted: dict) -> None:
    """Write ``wanted`` as the folder's manifest (``sweep.json``) unless it has one already.

    Written to a temporary file and renamed, so a kill leaves either no manifest or a whole one.

    Parameters
    ----------
    out : Path
        The sweep folder.
    wanted : dict
        What :func:`manifest` returned.
    """
    path = out / MANIFEST_NAME
    if not path.exists():
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(wanted, indent=1, sort_keys=True) + "\n")
        os.replace(tmp, path)


def _read_manifest(path: Path) -> tuple[dict[str, Any], list[str]]:
    """The settings and run ids ``sweep.json`` holds, read bounded (:func:`~scenarios.user_files.load_json`).

    Raises
    ------
    SweepError
        Not a regular file, unreadable, not UTF-8 JSON, nested too deeply, or not a
        ``{"settings": {...}, "run_ids": [ids]}`` record.
    """
    try:
        found = load_json(path, MAX_MANIFEST_BYTES)
    except ConfigError as exc:
        raise SweepError(f"--resume: {exc}; not a sweep record, use another --out") from None
    settings = found.get("settings") if isinstance(found, dict) else None
    run_ids = found.get("run_ids") if isinstance(found, dict) else None
    if not (
        isinstance(settings, dict) and isinstance(run_ids, list) and all(isinstance(i, str) for i in run_ids)
    ):
        raise SweepError(
            f"--resume: {path} is not a sweep record (a table of settings and a list of run ids); use another --out"
        )
    return settings, run_ids


def _cut(text: str, limit: int = 80) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _check_manifest(out: Path, wanted: dict, resume: bool) -> None:
    """Refuse a folder holding a sweep (without ``resume``) or another sweep's folder."""
    path = out / MANIFEST_NAME
    if not path.exists():
        return
    if not resume:
        raise SweepError(
            f"--out {out}: holds a sweep already ({path.name}); add --resume or use another --out"
        )
    old_settings, old_ids = _read_manifest(path)
    new_settings = wanted["settings"]
    for key in sorted(set(old_settings) | set(new_settings)):
        if key in old_settings and key in new_settings and old_settings[key] != new_settings[key]:
            raise SweepError(
                f"--resume: {out} belongs to another sweep ({key} was "
                f"{_cut(json.dumps(old_settings[key]))}, now {_cut(json.dumps(new_settings[key]))})"
                "; use another --out"
            )
    if old_ids != wanted["run_ids"]:
        raise SweepError(
            f"--resume: {out} belongs to another sweep ({len(old_ids)} runs there, "
            f"{len(wanted['run_ids'])} asked, {len(set(old_ids) ^ set(wanted['run_ids']))}"
            " differ); use another --out"
        )


def run_sweep(
    points: Sequence[SweepPoint],
    out: Path,
    pool: Pool,
    *,
    resume: bool = False,
    progress: Callable[[Progress], None] | None = None,
    progress_every_s: float = 0.5,
    settings: Mapping[str, Any] | None = None,
    finished_rows: list[dict[str, str]] | None = None,
) -> list[dict]:
    """Run every point not yet in ``out/summary.csv`` on ``pool``; return all its rows.

    The rows are read back from ``summary.csv`` at the end (values as text, in the order
    written): the client keeps no row in memory while the sweep runs.

    Parameters
    ----------
    points : sequence of SweepPoint
        From :func:`~sim.sweep.grid.build_points`.
    out : Path
        Sweep folder (``runs/`` and ``summary.csv`` inside).
    pool : Pool
        A :class:`~sim.sweep.pool.LocalPool` or :class:`~sim.sweep.pool.DaskPool`.
    resume : bool
        Keep existing rows and run only the missing ids. Without it a folder that
        holds a sweep (``summary.csv`` or ``sweep.json``) raises ``SweepError``.
    progress : callable, optional
        Called with a :class:`Progress` after each run and every ``progress_every_s``.
    progress_every_s : float
        Seconds between progress calls while runs are in flight.
    settings : mapping, optional
        JSON-able description of the sweep (scenario, orders, taus, grid, ...) recorded
        in ``sweep.json`` and compared on resume.
    finished_rows : list of dict, optional
        What :func:`check_folder` returned for ``out`` while the caller has held its lock
        since (:func:`locked_folder`): ``summary.csv`` is then not read and checked again.

    Raises
    ------
    SweepError
        The folder is locked by a running sweep; it holds a sweep and ``resume`` is
        False; or ``resume`` finds another sweep's folder (other settings, run ids or
        grid keys) or a damaged ``summary.csv``.
    KeyboardInterrupt
        Ctrl-C / SIGTERM, or a run that came back ``interrupted`` (never written as a row).
    """
    with locked_folder(out):
        if finished_rows is None:
            finished_rows = check_folder(out, points, resume=resume, settings=settings)
        return _run_locked(points, Path(out), pool, finished_rows, progress, progress_every_s, settings)


def check_folder(
    out: Path,
    points: Sequence[SweepPoint],
    *,
    resume: bool = False,
    settings: Mapping[str, Any] | None = None,
) -> list[dict[str, str]]:
    """Check that ``out`` may take this sweep; return the rows already finished there.

    Cuts a torn last row off ``summary.csv`` (see :func:`~sim.sweep.summary.read_rows`).

    Parameters
    ----------
    out : Path
        Sweep folder.
    points : sequence of SweepPoint
        Every point of the sweep.
    resume : bool, optional
        Accept a folder holding this same sweep (same settings, run ids and grid keys);
        without it a folder holding any sweep is refused.
    settings : mapping, optional
        JSON-able description of the sweep, compared with ``sweep.json``'s on resume.

    Returns
    -------
    list of dict
        The rows already in ``summary.csv`` (values as text); ``[]`` if it is absent.

    Raises
    ------
    SweepError
        As :func:`run_sweep` (except the lock).
    """
    out = Path(out)
    path = out / "summary.csv"
    wanted = manifest(points, settings)
    if not resume and path.exists() and path.stat().st_size:
        raise SweepError(f"--out {out}: {path.name} exists; add --resume or use another --out")
    _check_manifest(out, wanted, resume)
    old_header, old_rows = read_rows(path)
    if old_header is not None and old_header != _header(points):
        raise SweepError(f"--resume: {path} was written by a sweep with other grid keys; use another --out")
    known = {p.run_id for p in points}
    strangers = [r["run_id"] for r in old_rows if r["run_id"] not in known]
    if strangers:
        raise SweepError(
            f"--resume: {path} holds {len(strangers)} runs of another sweep "
            f"(e.g. {strangers[0]}); use another --out"
        )
    return old_rows


def _header(points: Sequence[SweepPoint]) -> list[str]:
    """``summary.csv``'s columns for ``points``: a ``channel`` column when ``--channel`` was given."""
    first = points[0] if points else None
    return columns(list(first.grid) if first else [], channel=first is not None and first.channel is not None)


TARGET_BATCH_S = 1.0
"""A batch of runs should take about this long (scheduling then costs little per run)."""
MAX_BATCH = 256


class _Batcher:
    """Batch sizes from the runs' median time lately: about ``target_s`` per batch, one run
    per batch until a run has finished, and never so many that a slot is left idle.

    The median, since a worker's first run also pays for its imports."""

    def __init__(self, capacity: int, target_s: float = TARGET_BATCH_S, window: int = 64) -> None:
        self.capacity, self.target_s = capacity, target_s
        self._recent: deque[float] = deque(maxlen=window)

    def observe(self, elapsed_s: object) -> None:
        if isinstance(elapsed_s, float) and elapsed_s >= 0:
            self._recent.append(elapsed_s)

    def size(self, ready: int) -> int:
        if not self._recent:
            return 1
        typical = max(statistics.median(self._recent), 1e-6)
        fair = -(-ready // self.capacity)  # ceil: spread what is ready over every slot
        return max(1, min(MAX_BATCH, int(self.target_s / typical), fair))


def store_log(runs_dir: Path, run_id: str, data: bytes) -> Path:
    """Write a log that came back as bytes to ``runs_dir/<run_id>.mcap`` (whole or not at all).

    Parameters
    ----------
    runs_dir : Path
        Folder of the logs (must exist).
    run_id : str
        The run's id, the file's stem.
    data : bytes
        The MCAP log; written to ``<run_id>.mcap.partial`` first, then renamed.

    Returns
    -------
    Path
        The log written.
    """
    path = runs_dir / f"{run_id}.mcap"
    tmp = path.with_suffix(".mcap.partial")
    tmp.write_bytes(data)
    os.replace(tmp, path)
    return path


def _stored_baseline(runs_dir: Path, row: Mapping[str, str], point: SweepPoint) -> tuple[dict | None, str]:
    """Signals of a baseline finished before a resume, read back from its log, or why not."""
    from sim.logs.run_log import load_run
    from sim.sweep.worker import baseline_signals, deviation_columns

    path = runs_dir / f"{row['run_id']}.mcap"
    if not path.exists():
        return None, f"baseline {row['run_id']} {row['status']} ({row['reason']}), no log"
    try:
        columns = deviation_columns(point.spec.config, point.channel)
        return baseline_signals(load_run(path).signals, columns), ""
    except Exception as exc:  # a damaged log is a note on its Padé runs, not a stop
        return None, f"baseline log {path.name} unreadable ({type(exc).__name__})"


class _Baselines:
    """Baseline signals the client holds for the Padé runs still to fly, dropped after the last."""

    def __init__(self, todo: Sequence[SweepPoint]) -> None:
        self._left: dict[str, int] = {}
        for p in todo:
            if p.baseline_id:
                self._left[p.baseline_id] = self._left.get(p.baseline_id, 0) + 1
        self._signals: dict[str, dict | None] = {}
        self._notes: dict[str, str] = {}

    def wanted(self, run_id: str) -> bool:
        """Some Padé run of ``run_id`` is still to fly."""
        return bool(self._left.get(run_id))

    def keep(self, run_id: str, signals: dict | None, note: str) -> None:
        if self.wanted(run_id):
            self._signals[run_id], self._notes[run_id] = signals, note

    def take(self, baseline_id: str) -> tuple[dict | None, str]:
        """Signals and note for one more Padé run of ``baseline_id``."""
        signals, note = self._signals.get(baseline_id), self._notes.get(baseline_id, "")
        self._left[baseline_id] -= 1
        if not self._left[baseline_id]:
            self._signals.pop(baseline_id, None)
            self._notes.pop(baseline_id, None)
        return signals, note


def _baseline_result(row: Mapping[str, Any], signals: dict | None) -> tuple[dict | None, str]:
    if signals is not None:
        return signals, ""
    return None, f"baseline {row['run_id']} {row.get('status')} ({row.get('reason')})"


def _run_locked(
    points: Sequence[SweepPoint],
    out: Path,
    pool: Pool,
    old_rows: list[dict[str, str]],
    progress: Callable[[Progress], None] | None,
    progress_every_s: float,
    settings: Mapping[str, Any] | None,
) -> list[dict]:
    from sim.sweep.worker import deviation_columns, make_task

    write_manifest(out, manifest(points, settings))
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    path = out / "summary.csv"
    header = _header(points)
    deviation_of = (
        deviation_columns(points[0].spec.config, points[0].channel) if points else deviation_columns({}, None)
    )
    by_id = {p.run_id: p for p in points}
    finished = {r["run_id"]: r for r in old_rows}
    todo = [p for p in points if p.run_id not in finished]
    written = 0
    writer = SummaryWriter(path, header)
    baselines = _Baselines(todo)
    for p in points:
        if p.is_baseline and p.run_id in finished and baselines.wanted(p.run_id):
            baselines.keep(p.run_id, *_stored_baseline(runs_dir, finished[p.run_id], p))
    todo_ids = {p.run_id for p in todo}
    # baselines first: a Padé run is ready once its baseline's row is in
    ready = [p for p in todo if p.is_baseline or p.baseline_id not in todo_ids]
    waiting: dict[str, list[SweepPoint]] = {}
    for p in todo:
        if not p.is_baseline and p.baseline_id in todo_ids:
            waiting.setdefault(p.baseline_id or "", []).append(p)
    ready.sort(key=lambda p: not p.is_baseline)
    ready.reverse()  # a stack: pop() takes the next, released Padé runs go on top
    task_dir = str(runs_dir) if pool.writes_logs else None
    batcher = _Batcher(pool.capacity)
    t0 = time.perf_counter()
    failures = 0
    in_flight = 0
    last_report = 0.0

    def task(p: SweepPoint):
        signals, note = baselines.take(p.baseline_id) if p.baseline_id else (None, "")
        return make_task(
            p.spec.to_dict(),
            p.run_id,
            task_dir,
            is_baseline=p.is_baseline,
            baseline=signals,
            baseline_note=note,
            deviation_of=deviation_of,
        )

    def report() -> None:
        if progress:
            progress(Progress(written, len(todo), failures, time.perf_counter() - t0))

    try:
        while ready or waiting or in_flight:
            while ready and pool.busy < pool.capacity:
                batch = [task(ready.pop()) for _ in range(min(batcher.size(len(ready)), len(ready)))]
                pool.submit(batch)
                in_flight += len(batch)
            if not in_flight and not ready:
                raise RuntimeError(f"sweep: {sum(map(len, waiting.values()))} runs wait for no baseline")
            for result in pool.poll(timeout=progress_every_s):
                in_flight -= 1
                if result.get("status") == "interrupted":
                    raise KeyboardInterrupt  # not a result: --resume runs it again
                run_id = result["run_id"]
                point = by_id[run_id]
                data = result.pop("log_bytes", None)
                if data is not None:
                    result["log"] = str(store_log(runs_dir, run_id, data))
                signals = result.pop("baseline_signals", None)
                row = _row(point, result)
                writer.append(row)
                written += 1
                batcher.observe(result.get("elapsed_s"))
                failures += row["status"] in FAILED
                if point.is_baseline:
                    baselines.keep(run_id, *_baseline_result(row, signals))
                    ready.extend(reversed(waiting.pop(run_id, [])))
                report()
            if time.perf_counter() - last_report > progress_every_s:
                last_report = time.perf_counter()
                report()
    finally:
        writer.close()
    report()
    return read_rows(path)[1] if written else list(old_rows)
