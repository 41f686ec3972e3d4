"""The MCAP log of a paced run: the ordinary log plus the pacing, per step and in summary.

:class:`PacedMcapRecorder` is a :class:`sim.logs.recorder.McapRecorder` that also writes

* topic :data:`REALTIME_TOPIC`: one ``pitl.RunSignals`` message per step with the columns
  :data:`REALTIME_COLUMNS` (simulated time, the step's lateness in ms), in the same chunk
  as the step's signals (so a killed run keeps it up to the same block);
* metadata ``pitl.input`` (the device and its mapping, for a person's run) at the start and
  ``pitl.realtime`` (:meth:`sim.realtime.pacing.Pacer.stats`) at the end.

The signals, poses, spec and metrics are the ordinary recorder's: ``pitl review``,
``compare`` and ``identify`` read the log as any other.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING

import numpy as np

from sim.logs.encoding import cached_schema, encode_rows, row_template, signal_record_layout
from sim.logs.recorder import McapRecorder
from sim.realtime.pacing import Pacer

if TYPE_CHECKING:
    from sim.engine.spec import RunSpec

REALTIME_TOPIC = "/pitl/realtime"
REALTIME_COLUMNS: tuple[tuple[str, str], ...] = (("time", "s"), ("lateness", "ms"))
"""Columns of a :data:`REALTIME_TOPIC` message."""


def read_lateness(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """(simulated time s, lateness ms) of every step from a paced run's log.

    Parameters
    ----------
    path : path-like
        A log written by :class:`PacedMcapRecorder`.
    """
    from mcap.reader import make_reader

    from sim.logs.encoding import decode_rows

    times, late = [], []
    with open(path, "rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=[REALTIME_TOPIC]):
            row = decode_rows(message.data, len(REALTIME_COLUMNS))
            assert row is not None
            times.append(row[0, 0])
            late.append(row[0, 1])
    return np.array(times), np.array(late)


class PacedMcapRecorder(McapRecorder):
    """An :class:`~sim.logs.recorder.McapRecorder` that also logs the pacing (module docstring).

    Parameters
    ----------
    path : path-like
        The log file (``.mcap``).
    pacer : Pacer
        The run's pacer (its lateness per step and its summary).
    **options
        Passed to :class:`~sim.logs.recorder.McapRecorder`.
    """

    def __init__(self, path: str | os.PathLike, pacer: Pacer, **options) -> None:
        super().__init__(path, **options)
        self.pacer = pacer

    def begin(self, spec: RunSpec, columns: list[tuple[str, str]], engine: str = "") -> None:
        """Open the log (:meth:`McapRecorder.begin`), then the pacing channel and ``pitl.input``.

        Parameters
        ----------
        spec : RunSpec
            The run.
        columns : list of (str, str)
            The logged columns' (name, unit).
        engine : str
            The executor that flies the run.
        """
        super().begin(spec, columns, engine)
        f = self._file
        assert f is not None
        try:
            sid = f.schema("pitl.RunSignals", "protobuf", cached_schema(REALTIME_COLUMNS))
            self._late_channel = f.channel(REALTIME_TOPIC, sid, {"units": json.dumps(dict(REALTIME_COLUMNS))})
            cfg = spec.config["pilot"].get("input")
            if cfg is not None:
                f.metadata("pitl.input", {k: str(v) for k, v in cfg.items()})
            self._stream.flush()
            self._kept = (self._stream.tell(), None)
        except OSError as exc:
            raise self._failed(exc) from None

    def write(self, rows: np.ndarray) -> None:
        """Write the rows (:meth:`McapRecorder.write`) and the lateness of their steps.

        Parameters
        ----------
        rows : numpy.ndarray
            A (rows, columns) block in ``columns`` order.
        """
        start = self.rows
        super().write(rows)
        n = self.rows - start
        if not n:
            return
        late = self.pacer.lateness()[start : start + n]
        if late.size < n:  # the last row's step has not been paced (the run ends there)
            late = np.concatenate([late, np.full(n - late.size, np.nan)])
        table = np.column_stack([np.asarray(rows, dtype=float)[:n, 0], late * 1e3])
        dtype, const, _ = signal_record_layout(len(REALTIME_COLUMNS), self._late_channel)
        buf = bytearray(const * n)
        rec = np.frombuffer(buf, dtype)
        rec["msg"] = encode_rows(table, row_template(len(REALTIME_COLUMNS)))
        ns = np.round(table[:, 0] * 1e9).astype(np.int64)
        rec["seq"], rec["lt"], rec["pt"] = np.arange(start, start + n), ns, ns
        index = np.stack([ns, np.arange(n) * dtype.itemsize], axis=1).astype(np.uint64)
        assert self._file is not None
        try:
            self._file.chunk(bytes(buf), {self._late_channel: index})
        except OSError as exc:
            raise self._failed(exc) from None
        self._kept = (self._stream.tell(), float(table[-1, 0]))

    def end(self, status: str, reason: str, t_end: float, metrics: dict) -> None:
        """Write ``pitl.realtime`` (the pacing summary), then end the log (:meth:`McapRecorder.end`).

        Parameters
        ----------
        status, reason : str
            The run's outcome.
        t_end : float
            Simulated time of the last row, s.
        metrics : dict
            The run's metrics.
        """
        if self._file is not None:
            try:
                self._file.metadata("pitl.realtime", {k: repr(v) for k, v in self.pacer.stats().items()})
            except OSError as exc:
                raise self._failed(exc) from None
        super().end(status, reason, t_end, metrics)


__all__ = ["REALTIME_COLUMNS", "REALTIME_TOPIC", "PacedMcapRecorder", "read_lateness"]
