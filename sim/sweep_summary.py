"""``summary.csv`` of a sweep: append-only, one complete line per run, torn tail ignored."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

BASE_COLUMNS = ["run_id", "delay", "order", "tau"]
TAIL_COLUMNS = ["status", "reason", "max_abs_dtheta_deg", "rms_dtheta_deg", "max_abs_delevator",
                "baseline_id", "elapsed_s", "log", "metrics"]


def columns(grid_keys: Sequence[str]) -> list[str]:
    """Header: run id and delay, the grid keys, then status, deviation, log and metrics."""
    return BASE_COLUMNS + list(grid_keys) + TAIL_COLUMNS


def read_rows(path: Path) -> tuple[list[str] | None, list[dict[str, str]]]:
    """Header and complete rows of ``path``; a torn last line (no newline) is cut off.

    The file is truncated to its last complete line so later appends stay well formed.
    """
    if not path.exists():
        return None, []
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data):
        with open(path, "r+b") as f:
            f.truncate(end)
            f.flush()
            os.fsync(f.fileno())
        data = data[:end]
    if not data:
        return None, []
    reader = csv.DictReader(io.StringIO(data.decode("utf-8"), newline=""))
    rows = list(reader)
    return list(reader.fieldnames or []), rows


class SummaryWriter:
    """Appends rows with one ``write`` of a complete line each, then flush and fsync."""

    def __init__(self, path: Path, header: Sequence[str]) -> None:
        self.path = path
        self.header = list(header)
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        if os.fstat(self._fd).st_size == 0:
            self._write_line(self.header)

    def _write_line(self, values: Sequence[Any]) -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        os.write(self._fd, buf.getvalue().encode("utf-8"))
        os.fsync(self._fd)

    def append(self, row: Mapping[str, Any]) -> None:
        """Write one row (missing columns empty, ``metrics`` as JSON)."""
        values = []
        for col in self.header:
            value = row.get(col)
            if col == "metrics":
                value = json.dumps(value or {}, sort_keys=True)
            values.append("" if value is None else value)
        self._write_line(values)

    def close(self) -> None:
        os.close(self._fd)
