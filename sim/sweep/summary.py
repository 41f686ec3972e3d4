"""``summary.csv`` of a sweep: append-only, one complete line per run, torn tail dropped."""

from __future__ import annotations

import csv
import io
import json
import os
import time
import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pilots.errors import PitlWarning, SweepError

BASE_COLUMNS = ["run_id", "delay", "order", "tau"]
TAIL_COLUMNS = [
    "status",
    "reason",
    "max_abs_dtheta_deg",
    "rms_dtheta_deg",
    "max_abs_delevator",
    "baseline_id",
    "elapsed_s",
    "log",
    "metrics",
]


CHANNEL_COLUMN = "channel"
"""The swept channel's name: a column of the sweeps given ``--channel`` (after ``tau``)."""


def columns(grid_keys: Sequence[str], *, channel: bool = False) -> list[str]:
    """Header: run id and delay, the grid keys, then status, deviation, log and metrics.

    Parameters
    ----------
    grid_keys : sequence of str
        The sweep's ``--grid`` keys, in order (placed between :data:`BASE_COLUMNS` and
        :data:`TAIL_COLUMNS`).
    channel : bool, optional
        Add :data:`CHANNEL_COLUMN` after :data:`BASE_COLUMNS` (a sweep given ``--channel``;
        without it the header is the one sweeps had before channels).
    """
    return BASE_COLUMNS + ([CHANNEL_COLUMN] if channel else []) + list(grid_keys) + TAIL_COLUMNS


class DuplicateRowWarning(PitlWarning):
    """``summary.csv`` holds more than one row of a run: only the first is read."""


def read_rows(path: Path) -> tuple[list[str] | None, list[dict[str, str]]]:
    """Header and complete rows of ``path``; a torn or malformed last row is cut off.

    A last line without its newline (a writer killed mid-line), or a last row whose
    field count differs from the header's or that has no run id or status, is torn: the
    file is truncated before it, so that later appends stay well formed and its run is
    run again. A run id in more than one row (a row copied by hand) is read from its
    first row only, with a :class:`DuplicateRowWarning` naming the file and the ids.

    Parameters
    ----------
    path : Path
        The ``summary.csv`` (absent: no header and no rows).

    Returns
    -------
    header : list of str or None
        The header row; None if the file is absent or holds no complete header.
    rows : list of dict of str to str
        Column -> value (as text) of every complete row, in file order.

    Raises
    ------
    SweepError
        A malformed row before the last one (the file was damaged some other way), or a
        path that is not a regular file.
    """
    if not path.exists():
        return None, []
    if not path.is_file():  # a FIFO would block the read for good
        raise SweepError(f"{path}: not a regular file; remove it or use another --out")
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    text = data[:end].decode("utf-8", errors="replace")
    lines = text.splitlines(keepends=True)
    if end == len(data):
        fast = _read_whole(lines)
        if fast is not None:
            return fast[0], _unique(path, fast[1])
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line.encode("utf-8", errors="replace")))
    records = _records(lines)
    if records and records[0][1] is None:  # torn header: nothing was written after it
        records, end = [], 0
    elif len(records) > 1 and not _well_formed(records[-1][1], records[0][1]):
        end = offsets[records[-1][0]]
        records.pop()
    if end < len(data):
        with open(path, "r+b") as f:
            f.truncate(end)
            f.flush()
            os.fsync(f.fileno())
    if not records:
        return None, []
    header = list(records[0][1])
    rows = []
    for number, (_, values) in enumerate(records[1:], start=2):
        if not _well_formed(values, header):
            raise SweepError(
                f"{path}: row {number} is malformed ({len(values or [])} fields, "
                f"expected {len(header)}); repair or remove the file"
            )
        rows.append(dict(zip(header, values, strict=True)))
    return header, _unique(path, rows)


def _unique(path: Path, rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """The first row of each run id; the others dropped with a :class:`DuplicateRowWarning`."""
    first: dict[str, dict[str, str]] = {}
    for row in rows:
        first.setdefault(row["run_id"], row)
    if len(first) < len(rows):
        counts = Counter(row["run_id"] for row in rows)
        twice = [run_id for run_id, n in counts.items() if n > 1]
        warnings.warn(
            f"{path}: {len(rows) - len(first)} duplicate row(s) dropped, of {len(twice)} run id(s) "
            f"written more than once (e.g. {twice[0]}); the first row of each run is kept",
            DuplicateRowWarning,
            stacklevel=1,  # one place: read twice in a sweep, it is shown once
        )
    return list(first.values())


def _read_whole(lines: list[str]) -> tuple[list[str] | None, list[dict[str, str]]] | None:
    """Header and rows of a file whose every row is well formed, else None (look closer)."""
    try:
        records = list(csv.reader(iter(lines), strict=True))
    except csv.Error:
        return None
    if not records:
        return None, []
    header = records[0]
    width = len(header)
    try:
        first, status = header.index("run_id"), header.index("status")
    except ValueError:
        return None
    if any(len(v) != width or not v[first] or not v[status] for v in records[1:]):
        return None
    return header, [dict(zip(header, v, strict=True)) for v in records[1:]]


def _records(lines: list[str]) -> list[tuple[int, list[str] | None]]:
    """(index of the first line, fields or None if unparsable) of every CSV record."""
    out: list[tuple[int, list[str] | None]] = []
    reader = csv.reader(iter(lines), strict=True)
    start = 0
    while True:
        try:
            values = next(reader)
        except StopIteration:
            return out
        except csv.Error:
            out.append((start, None))
            return out
        out.append((start, values))
        start = reader.line_num


def _well_formed(values: list[str] | None, header: Sequence[str]) -> bool:
    if values is None or len(values) != len(header):
        return False
    row = dict(zip(header, values, strict=True))
    return bool(row.get("run_id")) and bool(row.get("status"))


SYNC_EVERY_S = 0.25
"""Most seconds between fsyncs of ``summary.csv`` (each fsync costs milliseconds here)."""


class SummaryWriter:
    """Appends rows with one ``write`` of a complete line each; fsync at most every ``sync_every_s``.

    A row is in the file (the kernel's page cache) as soon as :meth:`append` returns, so a
    killed process (SIGKILL included) never loses or tears one; only a crash of the whole
    machine can lose the rows of the last ``sync_every_s`` (their runs fly again on
    ``--resume``; a torn tail is cut off by :func:`read_rows`).

    Parameters
    ----------
    path : Path
        The CSV file, opened for appending (created if missing; an empty file gets the
        header first).
    header : sequence of str
        Columns, in order (e.g. :func:`columns`); not checked against an existing header.
    sync_every_s : float, optional
        Seconds between the fsyncs that writes trigger: a write fsyncs the file when at
        least this long has passed since the last fsync (:meth:`sync` and :meth:`close`
        fsync at once).
    """

    def __init__(self, path: Path, header: Sequence[str], sync_every_s: float = SYNC_EVERY_S) -> None:
        self.path = path
        self.header = list(header)
        self.sync_every_s = sync_every_s
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        self._synced = 0.0
        if os.fstat(self._fd).st_size == 0:
            self._write_line(self.header)
            self.sync()

    def _write_line(self, values: Sequence[Any]) -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        os.write(self._fd, buf.getvalue().encode("utf-8"))
        if time.monotonic() - self._synced >= self.sync_every_s:
            self.sync()

    def sync(self) -> None:
        """fsync the file now."""
        os.fsync(self._fd)
        self._synced = time.monotonic()

    def append(self, row: Mapping[str, Any]) -> None:
        """Write one row (missing columns empty, ``metrics`` as JSON).

        Parameters
        ----------
        row : Mapping
            Column -> value; keys not in the header are ignored, None is written empty.
        """
        values = []
        for col in self.header:
            value = row.get(col)
            if col == "metrics":
                value = json.dumps(value or {}, sort_keys=True)
            values.append("" if value is None else value)
        self._write_line(values)

    def close(self) -> None:
        """fsync and close."""
        self.sync()
        os.close(self._fd)
