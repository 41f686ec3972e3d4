"""Read pitl MCAP logs back: signals as numpy arrays, the spec, metadata and status.

A finished log ends with a ``pitl.end`` metadata record (status, reason). A log whose
writer was killed (``<name>.mcap.partial``, no footer) is read up to its last complete
chunk, with a :class:`TruncatedLogWarning`.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Footer, Header, Metadata, Schema

from pilots.errors import LogError, PitlWarning
from scenarios.user_files import MAX_JSON_BYTES, parse_json
from sim.logs.encoding import (
    LIBRARY_PREFIX,
    PARTIAL_SUFFIX,
    POSE_TOPIC,
    SIGNALS_TOPIC,
    decode_rows,
    signal_record_layout,
)
from sim.logs.mcap_reader import (
    POSE_RECORD_BYTES,
    RecordLimits,
    RefusedRecord,
    TruncatedRecord,
    iter_records,
    split_messages,
)

MCAP_MAGIC = b"\x89MCAP0\r\n"


class TruncatedLogWarning(PitlWarning):
    """A log without its end (killed writer): only its complete chunks were read."""


@dataclass
class RunLog:
    """One run read from its MCAP log.

    Attributes
    ----------
    path : Path
    signals : dict of str to ndarray
        Every logged signal (``time`` first), one value per JSBSim step.
    units : dict of str to str
    spec : dict
        The RunSpec configuration (``RunSpec.from_config(log.spec)`` rebuilds it).
    metadata : dict of str to str
        Key facts written at the start (version, scenario, aircraft, delay, ...).
    status, reason : str
        From the end record; ``"incomplete"`` for a truncated log.
    complete : bool
        False if the file was truncated (no end record or footer).
    metrics : dict
    pose_count : int
        Number of ``foxglove.FrameTransform`` messages.
    """

    path: Path
    signals: dict[str, np.ndarray] = field(repr=False)
    units: dict[str, str] = field(repr=False)
    spec: dict[str, Any] = field(repr=False)
    metadata: dict[str, str]
    status: str
    reason: str
    complete: bool
    metrics: dict[str, Any] = field(default_factory=dict, repr=False)
    pose_count: int = 0

    @property
    def name(self) -> str:
        """File name without ``.mcap`` / ``.mcap.partial``."""
        return log_stem(self.path)

    @property
    def t_end(self) -> float:
        """Simulated time of the last row read, s (0 for a log without rows)."""
        t = self.signals.get("time")
        return float(t[-1]) if t is not None and t.size else 0.0


def load_run(path: str | os.PathLike) -> RunLog:
    """Read a pitl MCAP log.

    Parameters
    ----------
    path : path-like
        A ``.mcap`` file written by :class:`sim.logs.recorder.McapRecorder` (or its
        ``.mcap.partial`` left by a killed writer).

    Returns
    -------
    RunLog

    Raises
    ------
    LogError
        Missing, empty or non-MCAP file, an MCAP written by another program, a log
        damaged so that its header, channels, records or JSON attachments cannot be decoded
        (JSON too large or nested too deep included), or one holding what no pitl log holds
        (a record or a chunk larger than pitl writes, :class:`sim.logs.mcap_reader.RefusedRecord`:
        the log is refused, not read up to it).

    Warns
    -----
    TruncatedLogWarning
        The file has no end: every complete chunk is recovered.
    """
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    with open(path, "rb") as f:
        magic = f.read(len(MCAP_MAGIC))
        if magic != MCAP_MAGIC:
            what = (
                "an empty file (writer killed before its first flush?)" if not magic else "not an MCAP file"
            )
            raise LogError(f"{path}: {what}")
        f.seek(0)
        try:
            state = _read_records(path, f)
        except RefusedRecord as exc:
            raise LogError(f"{path}: refused: {exc}") from None
    library, cut = state["library"], not state["footer"]
    error = state["error"]
    if cut and error is not None and not isinstance(error, TruncatedRecord):
        cut_or_damaged = f"damaged ({error})"  # a record that does not parse ended the read
    else:
        cut_or_damaged = "cut"
    if library is None:
        raise LogError(
            f"{path}: "
            + (f"an MCAP file {cut_or_damaged} before its header" if cut else "an MCAP file without a header")
        )
    if not library.startswith(LIBRARY_PREFIX):
        raise LogError(
            f"{path}: an MCAP file from another program ({library or 'no library name'}), not a pitl run log"
        )
    if (
        "pitl" not in state["metadata"]
        or "pitl.units" not in state["metadata"]
        or state["signals_channel"] is None
    ):
        raise LogError(
            f"{path}: "
            + (
                f"a pitl log {cut_or_damaged} before its channels (no data)"
                if cut
                else "a pitl MCAP file without the run's metadata"
            )
        )
    try:
        return _build(path, state)
    except LogError as exc:  # what the file holds does not decode: name the file
        raise LogError(f"{path}: log damaged ({exc})") from None


def _read_records(path: Path, f) -> dict[str, Any]:
    state: dict[str, Any] = {
        "library": None,
        "metadata": {},
        "attachments": {},
        "schemas": {},
        "signals_channel": None,
        "pose_channel": None,
        "payloads": [],
        "pose_count": 0,
        "footer": False,
        "error": None,
    }
    schemas, payloads = state["schemas"], state["payloads"]
    size = None  # record size of a signals message, once the column count is known
    limits = RecordLimits()  # what a chunk may declare, tightened once the columns are known
    f.seek(len(MCAP_MAGIC))
    try:
        for opcode, record in iter_records(f, limits):
            if opcode == Opcode.CHUNK:
                for channel, data, count in split_messages(record, state["signals_channel"], size):
                    if channel == state["signals_channel"]:
                        payloads.append((data, count))
                    elif channel == state["pose_channel"]:
                        state["pose_count"] += count
            elif isinstance(record, Header):
                state["library"] = record.library
                if not record.library.startswith(LIBRARY_PREFIX):
                    return state
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                if record.topic == SIGNALS_TOPIC:
                    state["signals_channel"] = record.id
                    state["signals_schema"] = schemas.get(record.schema_id)
                elif record.topic == POSE_TOPIC:
                    state["pose_channel"] = record.id
            elif isinstance(record, Metadata):
                state["metadata"][record.name] = dict(record.metadata)
                if record.name == "pitl.units":
                    size = signal_record_layout(len(record.metadata), 0)[0].itemsize
                    limits.row_bytes = size + POSE_RECORD_BYTES
            elif isinstance(record, Attachment):
                state["attachments"][record.name] = record.data
            elif isinstance(record, Footer):
                state["footer"] = True
    except RefusedRecord:  # not what a killed writer leaves: the log is refused
        raise
    except (TruncatedRecord, LogError) as exc:  # truncated or corrupt tail: keep what was complete
        state["error"] = exc
    return state


def _build(path: Path, state: dict[str, Any]) -> RunLog:
    """The RunLog of the records read; a LogError (without the path) if they do not decode."""
    meta = state["metadata"]
    units = meta["pitl.units"]
    columns = list(units)
    if not columns:
        raise LogError("no signal columns in its 'pitl.units' metadata")
    data = b"".join(block for block, _ in state["payloads"])
    table = decode_rows(data, len(columns))
    if table is None:
        table = _decode_with_protobuf(state, columns)
    signals = {name: table[:, i].copy() for i, name in enumerate(columns)}
    spec = _json_attachment(state, "spec.json")
    metrics = _json_attachment(state, "metrics.json")
    end = meta.get("pitl.end")
    complete = end is not None and state["footer"]
    t_last = float(table[-1, 0]) if table.shape[0] else 0.0
    if complete:
        if "status" not in end or "reason" not in end:
            raise LogError(f"its end record lacks the status or the reason (it holds {sorted(end)})")
        status, reason = end["status"], end["reason"]
    else:
        status = "incomplete"
        error = state["error"]
        if error is None or isinstance(error, TruncatedRecord):
            why = (
                f"log truncated (the file {'has no end record' if error is None else 'ends mid-record'}"
                "; writer killed?)"
            )
        else:
            why = f"log damaged ({error})"
        reason = f"{why}: recovered {table.shape[0]} steps up to t = {t_last:.3f} s"
        warnings.warn(f"{path}: {reason}", TruncatedLogWarning, stacklevel=3)
    return RunLog(
        path=path,
        signals=signals,
        units=units,
        spec=spec,
        metadata=dict(meta["pitl"]),
        status=status,
        reason=reason,
        complete=complete,
        metrics=metrics,
        pose_count=state["pose_count"],
    )


def _json_attachment(state: dict[str, Any], name: str) -> dict[str, Any]:
    """A JSON-object attachment (``{}`` when the log has none); a LogError if it does not decode.

    Read as any JSON from outside (``scenarios.user_files.parse_json``): UTF-8, at most
    ``MAX_JSON_BYTES`` bytes, nested at most ``MAX_JSON_DEPTH`` deep (checked before parsing).
    """
    data = state["attachments"].get(name)
    if not data:
        return {}
    if len(data) > MAX_JSON_BYTES:
        raise LogError(f"its attachment {name!r} holds {len(data)} bytes (at most {MAX_JSON_BYTES} read)")
    value = parse_json(data, f"its attachment {name!r} is not JSON", error=LogError)
    if not isinstance(value, dict):
        raise LogError(f"its attachment {name!r} is not a JSON object (a {type(value).__name__})")
    return value


def _decode_with_protobuf(state: dict[str, Any], columns: list[str]) -> np.ndarray:
    """General decoding of the signal messages from the schema in the file (slow path)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from google.protobuf.message import DecodeError

    schema = state.get("signals_schema")
    if schema is None:
        raise LogError("signals channel without a schema")
    try:
        pool = descriptor_pool.DescriptorPool()
        for proto in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(proto)  # a TypeError for a descriptor set that does not build
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    except (DecodeError, TypeError, KeyError) as exc:
        raise LogError(f"its signals schema {schema.name!r} does not decode ({exc})") from None
    doubles = {f.name for f in cls.DESCRIPTOR.fields if f.type == f.TYPE_DOUBLE and not f.is_repeated}
    if missing := [n for n in columns if n not in doubles]:
        raise LogError(f"its signals schema {schema.name!r} has no double field for the columns {missing}")
    messages = []
    for block, count in state["payloads"]:  # a block holds `count` payloads of one size
        step = len(block) // count
        messages += [block[i * step : (i + 1) * step] for i in range(count)]
    out = np.empty((len(messages), len(columns)))
    for i, payload in enumerate(messages):
        try:
            msg = cls.FromString(payload)
        except DecodeError as exc:
            raise LogError(f"signals message {i} does not decode ({exc})") from None
        out[i] = [getattr(msg, n) for n in columns]
    return out


def find_logs(paths: list[str | os.PathLike]) -> list[Path]:
    """Expand files and directories (searched recursively) into MCAP log paths.

    A directory contributes its ``*.mcap`` files and the ``*.mcap.partial`` files left
    by killed writers (unless the finished file exists too).

    Parameters
    ----------
    paths : list of str or path
        Log files and folders, as the user gave them.

    Raises
    ------
    LogError
        A path does not exist, or a directory holds no log.
    """
    found: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            logs = sorted(p.rglob("*.mcap"))
            partial = [
                q
                for q in sorted(p.rglob("*.mcap" + PARTIAL_SUFFIX))
                if not q.with_name(q.name.removesuffix(PARTIAL_SUFFIX)).exists()
            ]
            if not logs and not partial:
                raise LogError(f"{p}: no .mcap files in this directory")
            found += sorted(logs + partial)
        elif p.is_file():
            found.append(p)
        else:
            raise LogError(f"{p}: no such file or directory")
    unique: list[Path] = []
    for p in found:
        if p.resolve() not in {q.resolve() for q in unique}:
            unique.append(p)
    return unique


def read_logs(paths: list[str | os.PathLike]) -> tuple[list[RunLog], list[str], list[str]]:
    """Read every log; skip the unreadable ones instead of failing on them.

    Parameters
    ----------
    paths : list of path-like
        Logs (as from :func:`find_logs`).

    Returns
    -------
    logs : list of RunLog
        The readable logs, in order (truncated ones included, recovered).
    skipped : list of str
        Why each unreadable log was skipped (its :class:`LogError` message).
    truncated : list of str
        The :class:`TruncatedLogWarning` message of each log recovered from truncation.
    """
    logs: list[RunLog] = []
    skipped: list[str] = []
    truncated: list[str] = []
    for path in paths:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", TruncatedLogWarning)
            try:
                logs.append(load_run(path))
            except LogError as exc:
                skipped.append(str(exc))
        truncated += [str(w.message) for w in caught if issubclass(w.category, TruncatedLogWarning)]
    return logs, skipped, truncated


IDENTIFICATION_SUFFIX = ".identify.json"
"""Suffix of the identification result stored beside a log (``pitl identify``)."""


def identification_path(log_path: str | os.PathLike[str]) -> Path:
    """``<log stem>.identify.json`` beside a log: where ``pitl identify`` stores its result.

    Parameters
    ----------
    log_path : path-like
        The ``.mcap`` (or ``.mcap.partial``) log.
    """
    p = Path(log_path)
    return p.with_name(log_stem(p) + IDENTIFICATION_SUFFIX)


def log_stem(log_path: str | os.PathLike[str]) -> str:
    """A log's file name without ``.mcap`` / ``.mcap.partial``.

    Parameters
    ----------
    log_path : path-like
        The log.
    """
    name = Path(log_path).name
    for suffix in (PARTIAL_SUFFIX, ".mcap"):
        name = name.removesuffix(suffix)
    return name
