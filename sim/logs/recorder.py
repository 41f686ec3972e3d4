"""MCAP recorder: every step of a run as one wide protobuf message, crash-safe.

File layout (``<name>.mcap``):

* header library ``pitl/<version>``; metadata ``pitl`` (key facts: version, scenario,
  aircraft, pilot kind, delay kind/order/τ, dt, seed, ...) and ``pitl.units``; the
  RunSpec JSON as the attachment ``spec.json``;
* topic ``/pitl/signals``: one ``pitl.RunSignals`` protobuf message per JSBSim step,
  one ``double`` field per signal (field name = signal name, field number = column
  index + 1), log time = simulated time in ns;
* topic ``/pitl/pose``: ``foxglove.FrameTransform`` of the aircraft (frame ``aircraft``)
  in the run's local frame (``local``: x along the runway/initial heading, y left, z up,
  metres) at :data:`POSE_RATE_HZ`;
* at the end: metadata ``pitl.end`` (status, reason, t_end, rows) and the attachment
  ``metrics.json``.

Encoding is cheap because a message of doubles has a fixed byte layout (tag bytes +
little-endian doubles): a block of rows is one call of the compiled ``sim.logs._mcap_chunk``
(or, without a compiler, a numpy structured array); the poses are computed in numpy for both.
Chunks are zstd-compressed and flushed at every :meth:`McapRecorder.write` (about once
a simulated second), so a killed writer loses at most the last second. The file is
written as ``<name>.mcap.partial`` and renamed when finished.

If writing fails (``OSError``, e.g. a full disk), the ``.partial`` file is cut back to its
last complete block, so that everything flushed before the failure reads back, and the
OSError is raised again naming that file and how far the log goes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mcap.opcode import Opcode

from pilots.errors import ConfigError
from sim.logs.encoding import (
    FRAMES,
    LIBRARY_PREFIX,
    MAX_CHUNK_ROWS,
    PARTIAL_SUFFIX,
    POSE_RATE_HZ,
    POSE_SCHEMA,
    POSE_TOPIC,
    RECORD_HEAD,
    SIGNALS_SCHEMA,
    SIGNALS_TOPIC,
    attitude_quaternions,
    cached_schema,
    encode_pose,
    frame_transform_schema,
    local_frame,
    local_positions,
    signal_record_layout,
)
from sim.logs.mcap_writer import McapFile

if TYPE_CHECKING:
    from sim.engine.run import RunResult
    from sim.engine.spec import RunSpec

try:  # the optional compiled record encoder (built by setup.py when a compiler is available)
    from sim.logs._mcap_chunk import encode_block
except ImportError:  # pragma: no cover - depends on the build
    encode_block = None


# -- the recorder ---------------------------------------------------------------------------
def run_facts(spec: RunSpec, engine: str = "") -> dict[str, str]:
    """Key facts of a RunSpec (and the executor that flies it) as MCAP metadata (all strings).

    Parameters
    ----------
    spec : RunSpec
        The run.
    engine : str
        The executor that flies it (``compiled`` or ``python``; empty: not known yet).
    """
    from sim import __version__
    from sim.engine.remnant import remnant_config, resolved_remnant_rms

    cfg, delay = spec.config, spec.delay
    remnant = remnant_config(spec)
    facts = {
        "pitl_version": __version__,
        "run_id": spec.run_id,
        "scenario": spec.name,
        "task": str(cfg["task"]["type"]),
        "aircraft": str(cfg["aircraft"]),
        "trim": str(cfg.get("trim")),
        "pilot_kind": str(cfg["pilot"]["kind"]),
        "delay": delay.label,
        "delay_kind": delay.kind,
        "delay_order": "" if delay.order is None else str(delay.order),
        "delay_tau": repr(float(delay.tau)),
        "delay_method": delay.method,
        "dt": repr(spec.dt),
        "rate_hz": repr(float(cfg["rate_hz"])),
        "pilot_dt": repr(spec.pilot_dt),
        "duration_s": repr(float(cfg["duration_s"])),
        "seed": str(cfg.get("seed", 0)),
        "engine": engine,
    }
    if remnant is not None:  # the RMS the run used (resolved from a ratio by a run without remnant)
        facts["remnant_rms"] = repr(resolved_remnant_rms(spec))
        facts["remnant_Tn"] = repr(float(remnant["Tn"]))
    return facts


def log_name(spec: RunSpec) -> str:
    """Default file stem of a run's log: ``<scenario>_<aircraft>_<delay>`` (e.g. ``pade4``).

    Parameters
    ----------
    spec : RunSpec
        The run.
    """
    return f"{spec.name}_{spec.config['aircraft']}_{spec.delay.label.replace(':', '')}"


class McapRecorder:
    """Write a run to ``path`` (via ``path.partial``); implements ``sim.engine.run.RunRecorder``.

    Parameters
    ----------
    path : path-like
        Final file name (``.mcap``).
    pose_rate_hz : float
        Rate of the ``foxglove.FrameTransform`` messages (capped at the step rate).
    encoder : {"auto", "numpy"}
        ``"auto"`` encodes records with the compiled ``sim.logs._mcap_chunk`` when it is built;
        ``"numpy"`` always uses the numpy encoder (same bytes; for tests and comparison).
    """

    def __init__(
        self, path: str | os.PathLike[str], pose_rate_hz: float = POSE_RATE_HZ, encoder: str = "auto"
    ) -> None:
        if encoder not in ("auto", "numpy"):
            raise ConfigError(f"encoder must be 'auto' or 'numpy', got {encoder!r}")
        self.path = Path(path)
        self._compiled = encoder == "auto" and encode_block is not None
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self.pose_rate_hz = pose_rate_hz
        self._file: McapFile | None = None
        self.rows = 0
        self._kept: tuple[int, float | None] = (0, None)  # (bytes, last time) as of the last complete flush

    def begin(self, spec: RunSpec, columns: list[tuple[str, str]], engine: str = "") -> None:
        """Open the ``.partial`` file; write header, metadata, the spec and the channels.

        Parameters
        ----------
        spec : RunSpec
            The run, attached as ``spec.json`` and summarised in the metadata.
        columns : list of (str, str)
            The (name, unit) of every logged column, in row order.
        engine : str
            The executor that flies the run (``"compiled"`` or ``"python"``), recorded in
            the metadata.
        """
        from sim import __version__

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.partial_path, "wb")
        try:
            self._begin(spec, columns, __version__, engine)
        except OSError as exc:
            raise self._failed(exc) from None

    def _begin(self, spec: RunSpec, columns: list[tuple[str, str]], version: str, engine: str) -> None:
        f = self._file = McapFile(self._stream, f"{LIBRARY_PREFIX}{version}")
        self.columns = [(str(n), str(u)) for n, u in columns]
        units = dict(self.columns)
        f.metadata("pitl", run_facts(spec, engine))
        f.metadata("pitl.units", units)
        f.attachment("spec.json", "application/json", spec.to_json().encode())
        sid = f.schema(SIGNALS_SCHEMA, "protobuf", cached_schema(tuple(self.columns)))
        self._signals = f.channel(SIGNALS_TOPIC, sid, {"units": json.dumps(units)})
        pid = f.schema(POSE_SCHEMA, "protobuf", frame_transform_schema())
        self._pose = f.channel(
            POSE_TOPIC, pid, {"frame": "local: x along the runway or initial heading, y left, z up, m"}
        )
        self._record_dtype, self._const_record, self._slots = signal_record_layout(
            len(self.columns), self._signals
        )
        self._blank_blocks: dict[int, bytes] = {}
        index = {name: i for i, (name, _) in enumerate(self.columns)}
        self._pose_columns = np.array(
            [index[k] for k in ("lat", "lon", "altitude", "theta", "phi", "psi")], dtype=np.intp
        )
        self._frame, self._heading = local_frame(spec.config)
        self._pose_stride = max(1, round(1.0 / (spec.dt * self.pose_rate_hz)))
        self._stream.flush()
        self._kept = (self._stream.tell(), None)

    def _failed(self, exc: OSError) -> OSError:
        """Close the file after a failed write, cut it back to its last complete flush and
        return the OSError to raise: same errno, the ``.partial`` file's name, what it keeps."""
        self._file = None
        size, t_last = self._kept
        try:
            self._stream.close()  # flushes what is buffered, or fails again: cut below
        except OSError:
            pass
        try:
            if size:
                os.truncate(self.partial_path, size)
            else:  # nothing complete was written: no file to read
                self.partial_path.unlink()
        except OSError:
            pass
        kept = (
            "nothing was logged"
            if not size
            else "the log is readable up to its start"
            if t_last is None
            else f"the log is readable up to t = {t_last:.3f} s"
        )
        why = exc.strerror or str(exc)
        error = OSError(exc.errno, f"{why} ({kept})", str(self.partial_path))
        error.__cause__ = exc
        return error

    def write(self, rows: list[tuple[float, ...]] | np.ndarray) -> None:
        """Encode a block of rows (and the poses among them) as one chunk and flush it to disk.

        A block of more than :data:`~sim.logs.encoding.MAX_CHUNK_ROWS` rows (a flush interval
        longer than the engine's one simulated second at a high rate) becomes several chunks.

        Parameters
        ----------
        rows : numpy.ndarray or list of tuple
            A (rows, columns) array (or a list of row tuples) in ``columns`` order.

        Notes
        -----
        The poses are computed in numpy (:meth:`_poses`); the records are packed by
        ``sim.logs._mcap_chunk`` when it is built (one compiled call per chunk), otherwise
        by numpy: the same bytes.
        """
        rows = np.ascontiguousarray(rows, dtype=float).reshape(len(rows), len(self.columns))
        for start in range(0, rows.shape[0], MAX_CHUNK_ROWS):  # a reader refuses a larger chunk
            self._write_chunk(rows[start : start + MAX_CHUNK_ROWS])

    def _write_chunk(self, rows: np.ndarray) -> None:
        """One chunk of at most :data:`~sim.logs.encoding.MAX_CHUNK_ROWS` rows, flushed."""
        picked, pose_values = self._poses(rows)
        if self._compiled:
            data, signals, poses = encode_block(
                rows,
                self.rows,
                self._const_record,
                self._slots,
                self._pose_stride,
                self._pose,
                FRAMES,
                pose_values,
            )
        else:
            data, signals, poses = self._encode_numpy(rows, picked, pose_values)
        index = {self._signals: signals}
        if len(poses):
            index[self._pose] = poses
        assert self._file is not None, "write() before begin()"
        try:
            self._file.chunk(data, index)
        except OSError as exc:
            raise self._failed(exc) from None
        self.rows += rows.shape[0]
        self._kept = (self._stream.tell(), float(rows[-1, 0]))

    def _poses(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows that get a pose record, their (m, 7) x, y, z, qx, qy, qz, qw): numpy, once per chunk."""
        picked = np.arange(-self.rows % self._pose_stride, rows.shape[0], self._pose_stride)
        lat, lon, alt, theta, phi, psi = rows[picked[:, None], self._pose_columns].T
        xyz = local_positions(self._frame, lat, lon, alt)
        quat = attitude_quaternions(theta, phi, psi, self._heading)
        return picked, np.concatenate((xyz, quat), axis=1)

    def _encode_numpy(
        self, rows: np.ndarray, picked: np.ndarray, pose_values: np.ndarray
    ) -> tuple[bytes, np.ndarray, np.ndarray]:
        """:func:`sim.logs._mcap_chunk.encode_block` in numpy: the records and both index tables."""
        n = rows.shape[0]
        blank = self._blank_blocks.get(n)
        if blank is None:  # n records with their constant bytes (opcode, length, channel, tags)
            blank = self._blank_blocks.setdefault(n, self._const_record * n)
        buf = bytearray(blank)
        rec = np.frombuffer(buf, self._record_dtype)
        start = 0
        for name in rec.dtype["msg"].names or ():  # the doubles go straight into their (unaligned) slots
            count = rec.dtype["msg"][name].shape[0]
            rec["msg"][name]["v"] = rows[:, start : start + count]
            start += count
        ns = np.round(rows[:, 0] * 1e9).astype(np.int64)
        rec["seq"], rec["lt"], rec["pt"] = np.arange(self.rows, self.rows + n), ns, ns
        size = self._record_dtype.itemsize
        signals = np.stack([ns, np.arange(n) * size], axis=1).astype(np.uint64)
        parts, offsets, pos = [bytes(buf)], [], n * size
        for i, lt, v in zip(picked.tolist(), ns[picked].tolist(), pose_values.tolist(), strict=True):
            msg = encode_pose(lt, v[:3], v[3:])
            parts.append(
                RECORD_HEAD.pack(
                    Opcode.MESSAGE, 22 + len(msg), self._pose, (self.rows + i) // self._pose_stride, lt, lt
                )
                + msg
            )
            offsets.append(pos)
            pos += 31 + len(msg)
        poses = np.stack([ns[picked], np.asarray(offsets, dtype=np.int64)], axis=1).astype(np.uint64)
        return b"".join(parts), signals, poses.reshape(-1, 2)

    def end(self, status: str, reason: str, t_end: float, metrics: Mapping[str, Any]) -> None:
        """Write the end record and metrics, finish the file and rename it to ``path``.

        Parameters
        ----------
        status : str
            The run's status (``completed``, ``crashed``, ...).
        reason : str
            Why it ended.
        t_end : float
            Simulated time of the last row, s.
        metrics : mapping
            The run's metrics (:class:`sim.engine.metrics.RunMetrics`), attached as
            ``metrics.json``.
        """
        if self._file is None:
            return
        f = self._file
        try:
            f.metadata(
                "pitl.end",
                {"status": status, "reason": reason, "t_end": repr(float(t_end)), "rows": str(self.rows)},
            )
            f.attachment(
                "metrics.json",
                "application/json",
                json.dumps(metrics, sort_keys=True, default=_json_default).encode(),
            )
            f.finish()
            self._stream.close()
        except OSError as exc:
            raise self._failed(exc) from None
        except BaseException:
            self._file = None
            self._stream.close()
            raise
        self._file = None
        os.replace(self.partial_path, self.path)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def run_logged(
    spec: RunSpec,
    log_dir: str | os.PathLike[str],
    name: str | None = None,
    output_dir: str | os.PathLike[str] | None = None,
    *,
    pose_rate_hz: float = POSE_RATE_HZ,
    encoder: str = "auto",
) -> RunResult:
    """Fly ``spec`` with an :class:`McapRecorder` writing ``log_dir/<name>.mcap``.

    Parameters
    ----------
    spec : RunSpec
        The run.
    log_dir : path
        Folder of the log.
    name : str, optional
        The log's file name without ``.mcap`` (default: from the spec, see :func:`log_name`).
    output_dir : path, optional
        JSBSim's output folder (a temporary one if None).
    pose_rate_hz : float
        Rate of the pose messages (:class:`McapRecorder`).
    encoder : {"auto", "numpy"}
        The record encoder (:class:`McapRecorder`).

    Returns
    -------
    RunResult
        With ``log_path`` set to the finished log.
    """
    from sim.engine.run import InterruptedAfterRun, run

    path = Path(log_dir) / f"{name or log_name(spec)}.mcap"
    try:
        result = run(spec, output_dir, McapRecorder(path, pose_rate_hz, encoder))
    except InterruptedAfterRun as late:
        late.result.log_path = path
        raise
    result.log_path = path
    return result


__all__ = ["McapRecorder", "log_name", "run_facts", "run_logged"]
