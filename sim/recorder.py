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

Encoding is cheap because a message of doubles has a fixed byte layout: a block of rows
is encoded at once through a numpy structured array (tag bytes + little-endian doubles).
Chunks are zstd-compressed and flushed at every :meth:`McapRecorder.write` (about once
a simulated second), so a killed writer loses at most the last second. The file is
written as ``<name>.mcap.partial`` and renamed when finished.
"""

from __future__ import annotations

import json
import math
import os
import struct
import zlib
from functools import lru_cache
from itertools import chain
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from google.protobuf import descriptor_pb2, timestamp_pb2
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Attachment, AttachmentIndex, Channel, ChunkIndex, DataEnd,
                          Footer, Header, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)
from mcap.writer import MCAP0_MAGIC

from scenarios.geodesy import A as _A_FT, E2 as _E2, LocalFrame, ecef_to_geodetic

SIGNALS_TOPIC = "/pitl/signals"
POSE_TOPIC = "/pitl/pose"
SIGNALS_SCHEMA = "pitl.RunSignals"
POSE_SCHEMA = "foxglove.FrameTransform"
LOCAL_FRAME, BODY_FRAME = "local", "aircraft"
POSE_RATE_HZ = 10.0
PARTIAL_SUFFIX = ".partial"
LIBRARY_PREFIX = "pitl/"
FT = 0.3048
"""Metres per foot."""


# -- protobuf schemas -------------------------------------------------------------------
@lru_cache(maxsize=64)
def _schema_cached(columns: tuple[tuple[str, str], ...]) -> bytes:
    return signals_schema(columns)


def signals_schema(columns: Sequence[tuple[str, str]]) -> bytes:
    """Serialized ``FileDescriptorSet`` of ``pitl.RunSignals``: one double per column.

    Parameters
    ----------
    columns : sequence of (name, unit)
        Field ``i + 1`` is named ``columns[i][0]``; units go in the file's comments.
    """
    f = descriptor_pb2.FileDescriptorProto(name="pitl/RunSignals.proto", package="pitl",
                                           syntax="proto3")
    msg = f.message_type.add(name="RunSignals")
    for i, (name, _) in enumerate(columns):
        msg.field.add(name=name, number=i + 1, type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
                      label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
    for i, (name, unit) in enumerate(columns):  # units as field comments (source info)
        loc = f.source_code_info.location.add(path=[4, 0, 2, i])
        loc.leading_comments = f" {name} [{unit or '-'}]"
    return descriptor_pb2.FileDescriptorSet(file=[f]).SerializeToString()


@lru_cache(maxsize=1)
def frame_transform_schema() -> bytes:
    """Serialized ``FileDescriptorSet`` of ``foxglove.FrameTransform`` (and its imports)."""
    D = descriptor_pb2.FieldDescriptorProto
    ts = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(ts)

    def file(name: str, message: str, fields: list[tuple], deps: Sequence[str] = ()):
        f = descriptor_pb2.FileDescriptorProto(name=name, package="foxglove", syntax="proto3",
                                               dependency=list(deps))
        m = f.message_type.add(name=message)
        for number, (fname, ftype, tname) in enumerate(fields, 1):
            extra = {"type_name": tname} if tname else {}
            m.field.add(name=fname, number=number, type=ftype, label=D.LABEL_OPTIONAL, **extra)
        return f

    dbl = D.TYPE_DOUBLE
    vec = file("foxglove/Vector3.proto", "Vector3", [(c, dbl, None) for c in "xyz"])
    quat = file("foxglove/Quaternion.proto", "Quaternion", [(c, dbl, None) for c in "xyzw"])
    tf = file("foxglove/FrameTransform.proto", "FrameTransform", [
        ("timestamp", D.TYPE_MESSAGE, ".google.protobuf.Timestamp"),
        ("parent_frame_id", D.TYPE_STRING, None), ("child_frame_id", D.TYPE_STRING, None),
        ("translation", D.TYPE_MESSAGE, ".foxglove.Vector3"),
        ("rotation", D.TYPE_MESSAGE, ".foxglove.Quaternion"),
    ], deps=[ts.name, vec.name, quat.name])
    return descriptor_pb2.FileDescriptorSet(file=[ts, vec, quat, tf]).SerializeToString()


@lru_cache(maxsize=4096)
def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        if value:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


def row_dtype(n_fields: int) -> np.dtype:
    """Packed structured dtype of one encoded message: per field, tag bytes then a double.

    Fields are grouped by tag length (1 byte for numbers < 16, 2 below 2048, ...).
    """
    groups, start = [], 1
    while start <= n_fields:
        length = len(_varint(start << 3 | 1))
        stop = min(n_fields, (1 << (7 * length - 3)) - 1)
        sub = np.dtype([("tag", "u1", (length,)), ("v", "<f8")])
        groups.append((f"g{len(groups)}", sub, (stop - start + 1,)))
        start = stop + 1
    return np.dtype(groups)


@lru_cache(maxsize=64)
def _row_template(n_fields: int) -> np.ndarray:
    """One encoded message with every value 0 (tags filled in)."""
    dtype = row_dtype(n_fields)
    template = np.zeros((), dtype)
    number = 1
    for name in dtype.names:
        g = template[name]
        for j in range(g.shape[0]):
            g["tag"][j] = np.frombuffer(_varint(number << 3 | 1), "u1")
            number += 1
    return template


def encode_rows(table: np.ndarray, template: np.ndarray) -> np.ndarray:
    """Encode a (rows, fields) float array as protobuf messages (one record per row)."""
    out = np.empty(table.shape[0], template.dtype)
    start = 0
    for name in template.dtype.names:
        count = template.dtype[name].shape[0]
        out[name]["tag"] = template[name]["tag"]
        out[name]["v"] = table[:, start:start + count]
        start += count
    return out


def decode_rows(data: bytes, n_fields: int) -> np.ndarray | None:
    """Inverse of :func:`encode_rows` (a (rows, fields) array); None if the layout differs."""
    template = _row_template(n_fields)
    size = template.dtype.itemsize
    if len(data) % size:
        return None
    rows = np.frombuffer(data, template.dtype)
    out = np.empty((rows.size, n_fields))
    start = 0
    for name in template.dtype.names:
        count = template.dtype[name].shape[0]
        if not np.array_equal(rows[name]["tag"], np.broadcast_to(template[name]["tag"],
                                                                  rows[name]["tag"].shape)):
            return None
        out[:, start:start + count] = rows[name]["v"]
        start += count
    return out


# -- pose in the local frame --------------------------------------------------------------
def local_frame(config: Mapping[str, Any]) -> tuple[LocalFrame, float]:
    """The run's local frame and its heading (deg).

    Glide path: at the aim point on the runway, x along the runway. Otherwise: on the
    ground under the start position, x along the initial heading.
    """
    task = config["task"]
    if task.get("type") == "glide_path":
        rw = task["runway"]
        threshold = LocalFrame(rw["lat_deg"], rw["lon_deg"], rw["elevation_ft"], rw["heading_deg"])
        lat, lon, h = ecef_to_geodetic(threshold.to_ecef([task["aim_point_ft"], 0.0, 0.0]))
        return LocalFrame(lat, lon, h, rw["heading_deg"]), float(rw["heading_deg"])
    from .tasks import DEFAULT_POSITION
    lat, lon, terrain, heading = DEFAULT_POSITION
    return LocalFrame(lat, lon, terrain, heading), float(heading)


def local_positions(frame: LocalFrame, lat: np.ndarray, lon: np.ndarray,
                    alt_ft: np.ndarray) -> np.ndarray:
    """(n, 3) positions in metres: x along the frame heading, y to the left, z up."""
    la, lo = np.radians(lat), np.radians(lon)
    n = _A_FT / np.sqrt(1 - _E2 * np.sin(la) ** 2)
    ecef = np.stack([(n + alt_ft) * np.cos(la) * np.cos(lo), (n + alt_ft) * np.cos(la) * np.sin(lo),
                     (n * (1 - _E2) + alt_ft) * np.sin(la)], axis=1)
    local = (ecef - frame.origin) @ frame.rotation.T  # along, right, up (ft)
    return np.stack([local[:, 0], -local[:, 1], local[:, 2]], axis=1) * FT


def attitude_quaternions(theta: np.ndarray, phi: np.ndarray, psi: np.ndarray,
                         heading: float) -> np.ndarray:
    """(n, 4) xyzw quaternions of the body (x forward, y left, z up) in the local frame."""
    yaw = -np.radians((psi - heading + 180.0) % 360.0 - 180.0) / 2
    pitch, roll = -np.radians(theta) / 2, np.radians(phi) / 2
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=1)


def _quaternion(theta: float, phi: float, psi: float, heading: float) -> tuple[float, ...]:
    """Scalar :func:`attitude_quaternions` (x, y, z, w)."""
    yaw = -math.radians((psi - heading + 180.0) % 360.0 - 180.0) / 2
    pitch, roll = -math.radians(theta) / 2, math.radians(phi) / 2
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


_POSE_TAIL = struct.Struct("<2s" + "B d" * 3 + "2s" + "B d" * 4)
_FRAMES = (b"\x12" + bytes([len(LOCAL_FRAME)]) + LOCAL_FRAME.encode()
           + b"\x1a" + bytes([len(BODY_FRAME)]) + BODY_FRAME.encode())
_RECORD_HEAD = struct.Struct("<BQHIQQ")


@lru_cache(maxsize=64)
def _packer(record_format: str, n: int) -> struct.Struct:
    return struct.Struct("<" + record_format * n)


_CHUNK_HEAD = struct.Struct("<BQQQQII4sQ")
_INDEX_HEAD = struct.Struct("<BQHI")


def encode_pose(log_ns: int, xyz: Sequence[float], quat: Sequence[float]) -> bytes:
    """One ``foxglove.FrameTransform`` message (canonical protobuf, zero stamp parts omitted)."""
    sec, nanos = divmod(int(log_ns), 1_000_000_000)
    stamp = (b"\x08" + _varint(sec) if sec else b"") + (b"\x10" + _varint(nanos) if nanos else b"")
    x, y, z = xyz
    qx, qy, qz, qw = quat
    return (b"\x0a" + bytes([len(stamp)]) + stamp + _FRAMES
            + _POSE_TAIL.pack(b"\x22\x1b", 0x09, x, 0x11, y, 0x19, z,
                              b"\x2a\x24", 0x09, qx, 0x11, qy, 0x19, qz, 0x21, qw))


# -- the recorder ---------------------------------------------------------------------------
def run_facts(spec) -> dict[str, str]:
    """Key facts of a RunSpec as MCAP metadata (all strings)."""
    from . import __version__

    cfg, delay = spec.config, spec.delay
    return {
        "pitl_version": __version__, "run_id": spec.run_id, "scenario": spec.name,
        "task": str(cfg["task"]["type"]), "aircraft": str(cfg["aircraft"]),
        "trim": str(cfg.get("trim")), "pilot_kind": str(cfg["pilot"]["kind"]),
        "delay": delay.label, "delay_kind": delay.kind,
        "delay_order": "" if delay.order is None else str(delay.order),
        "delay_tau": repr(float(delay.tau)), "delay_method": delay.method,
        "dt": repr(spec.dt), "rate_hz": repr(float(cfg["rate_hz"])),
        "pilot_dt": repr(spec.pilot_dt), "duration_s": repr(float(cfg["duration_s"])),
        "seed": str(cfg.get("seed", 0)),
    }


def log_name(spec) -> str:
    """Default file stem of a run's log: ``<scenario>_<aircraft>_<delay>`` (e.g. ``pade4``)."""
    return f"{spec.name}_{spec.config['aircraft']}_{spec.delay.label.replace(':', '')}"


_MSG_HEAD = [("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"), ("lt", "<u8"), ("pt", "<u8")]


class McapFile:
    """Minimal chunked MCAP writer; records other than messages come from ``mcap.records``.

    Messages arrive a chunk at a time as ready-made record bytes with, per channel,
    their log times and offsets in the chunk, so the per-message cost is numpy's.
    Schemas and channels are written in the data section (outside chunks) as soon as
    they are registered; every chunk is followed by its message indexes and flushed.
    """

    def __init__(self, stream, library: str, zstd_level: int = -1) -> None:
        self.stream = stream
        self.stats = Statistics(message_count=0, schema_count=0, channel_count=0,
                                attachment_count=0, metadata_count=0, chunk_count=0,
                                message_start_time=0, message_end_time=0,
                                channel_message_counts={})
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunk_indexes: list[ChunkIndex] = []
        self.attachment_indexes: list[AttachmentIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self._zstd = zstandard.ZstdCompressor(level=zstd_level)
        stream.write(MCAP0_MAGIC)
        self._record(Header(profile="", library=library))

    def _record(self, record) -> tuple[int, int]:
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        offset = self.stream.tell()
        self.stream.write(data)
        return offset, len(data)

    def schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self.schemas) + 1, name=name, encoding=encoding, data=data)
        self.schemas.append(schema)
        self._record(schema)
        self.stats.schema_count += 1
        return schema.id

    def channel(self, topic: str, schema_id: int, metadata: dict[str, str]) -> int:
        channel = Channel(id=len(self.channels) + 1, topic=topic, message_encoding="protobuf",
                          metadata=metadata, schema_id=schema_id)
        self.channels.append(channel)
        self._record(channel)
        self.stats.channel_count += 1
        self.stats.channel_message_counts[channel.id] = 0
        return channel.id

    def metadata(self, name: str, data: dict[str, str]) -> None:
        offset, length = self._record(Metadata(name=name, metadata=data))
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self.stats.metadata_count += 1

    def attachment(self, name: str, media_type: str, data: bytes) -> None:
        offset, length = self._record(Attachment(create_time=0, log_time=0, name=name,
                                                 media_type=media_type, data=data))
        self.attachment_indexes.append(AttachmentIndex(
            offset=offset, length=length, log_time=0, create_time=0, data_size=len(data),
            name=name, media_type=media_type))
        self.stats.attachment_count += 1

    def chunk(self, data: bytes, index: dict[int, tuple[np.ndarray, np.ndarray]]) -> None:
        """Write one chunk of message records, its message indexes, and flush.

        ``index`` maps channel id to (log times, offsets of the records in ``data``).
        """
        start = min(int(t[0]) for t, _ in index.values())
        end = max(int(t[-1]) for t, _ in index.values())
        compressed = self._zstd.compress(data)
        offset = self.stream.tell()
        head = _CHUNK_HEAD.pack(Opcode.CHUNK, 8 + 8 + 8 + 4 + 4 + 4 + 8 + len(compressed), start, end,
                                len(data), zlib.crc32(data), 4, b"zstd", len(compressed))
        length = len(head) + len(compressed)
        offsets, parts, pos = {}, [head, compressed], offset + length
        for ch, (t, off) in index.items():
            table = np.empty((len(t), 2), "<u8")
            table[:, 0], table[:, 1] = t, off
            part = _INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + table.nbytes, ch, table.nbytes)
            parts += [part, table.tobytes()]
            offsets[ch] = pos
            pos += len(part) + table.nbytes
            self.stats.channel_message_counts[ch] += len(t)
            self.stats.message_count += len(t)
        self.stream.write(b"".join(parts))
        self.chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=offset,
            chunk_length=length, message_index_offsets=offsets,
            message_index_length=pos - offset - length, compression="zstd",
            compressed_size=len(compressed), uncompressed_size=len(data)))
        st = self.stats
        st.message_start_time = start if st.chunk_count == 0 else min(start, st.message_start_time)
        st.message_end_time = max(end, st.message_end_time)
        st.chunk_count += 1
        self.stream.flush()

    def finish(self) -> None:
        """Data end, summary (schemas, channels, statistics, indexes), footer, magic."""
        self._record(DataEnd(data_section_crc=0))
        summary_start = self.stream.tell()
        builder, offsets = RecordBuilder(), []
        groups = [(Opcode.SCHEMA, self.schemas), (Opcode.CHANNEL, self.channels),
                  (Opcode.STATISTICS, [self.stats]), (Opcode.CHUNK_INDEX, self.chunk_indexes),
                  (Opcode.ATTACHMENT_INDEX, self.attachment_indexes),
                  (Opcode.METADATA_INDEX, self.metadata_indexes)]
        for opcode, records in groups:
            if not records:
                continue
            begin = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=builder.count - begin))
        summary_offset_start = summary_start + builder.count
        for record in offsets:
            record.write(builder)
        summary = builder.end()
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start),
                         zlib.crc32(summary))
        self.stream.write(summary)
        self._record(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                            summary_crc=crc))
        self.stream.write(MCAP0_MAGIC)
        self.stream.flush()


class McapRecorder:
    """Write a run to ``path`` (via ``path.partial``); implements ``sim.run.Recorder``.

    Parameters
    ----------
    path : path-like
        Final file name (``.mcap``).
    pose_rate_hz : float
        Rate of the ``foxglove.FrameTransform`` messages (capped at the step rate).
    """

    def __init__(self, path: str | os.PathLike, pose_rate_hz: float = POSE_RATE_HZ) -> None:
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self.pose_rate_hz = pose_rate_hz
        self._file: McapFile | None = None
        self.rows = 0

    def begin(self, spec, columns: list[tuple[str, str]]) -> None:
        """Open the file; write header, metadata, the spec attachment and the channels."""
        from . import __version__

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.partial_path, "wb")
        f = self._file = McapFile(self._stream, f"{LIBRARY_PREFIX}{__version__}")
        self.columns = [(str(n), str(u)) for n, u in columns]
        units = dict(self.columns)
        f.metadata("pitl", run_facts(spec))
        f.metadata("pitl.units", units)
        f.attachment("spec.json", "application/json", spec.to_json().encode())
        sid = f.schema(SIGNALS_SCHEMA, "protobuf", _schema_cached(tuple(self.columns)))
        self._signals = f.channel(SIGNALS_TOPIC, sid, {"units": json.dumps(units)})
        pid = f.schema(POSE_SCHEMA, "protobuf", frame_transform_schema())
        self._pose = f.channel(POSE_TOPIC, pid, {"frame": "local: x along the runway or "
                                                          "initial heading, y left, z up, m"})
        self._template = _row_template(len(self.columns))
        self._record_dtype = np.dtype(_MSG_HEAD + [("msg", self._template.dtype)])
        const = np.zeros((), self._record_dtype)
        const["op"], const["len"] = Opcode.MESSAGE, 22 + self._template.dtype.itemsize
        const["ch"], const["msg"] = self._signals, self._template
        const_u8 = np.frombuffer(const.tobytes(), np.uint8)
        self._const_pos = np.flatnonzero(const_u8)
        self._const_val = const_u8[self._const_pos]
        self._record_format = "31x" + "".join(f"{len(_varint((i + 1) << 3 | 1))}xd"
                                              for i in range(len(self.columns)))
        index = {name: i for i, (name, _) in enumerate(self.columns)}
        self._pose_columns = [index[k] for k in ("lat", "lon", "altitude", "theta", "phi", "psi")]
        self._frame, self._heading = local_frame(spec.config)
        self._rot = self._frame.rotation.tolist()
        self._origin = self._frame.origin.tolist()
        self._pose_stride = max(1, int(round(1.0 / (spec.dt * self.pose_rate_hz))))
        self._stream.flush()

    def write(self, rows: "list[tuple[float, ...]] | np.ndarray") -> None:
        """Encode a block of rows (and their poses) as one chunk and flush it to disk.

        One ``struct.pack`` places every value of the block at its offset in the message
        records (constant bytes as padding), then numpy fills in the constant bytes
        (opcodes, lengths, channel, tags), sequence numbers and log times.
        """
        n = len(rows)
        if not n:
            return
        if isinstance(rows, np.ndarray):
            # vectorised: the doubles go straight into their (unaligned) slots
            buf = bytearray(n * self._record_dtype.itemsize)
            np.frombuffer(buf, np.uint8).reshape(n, -1)[:, self._const_pos] = self._const_val
            rec = np.frombuffer(buf, self._record_dtype)
            start = 0
            for name in rec.dtype["msg"].names:
                count = rec.dtype["msg"][name].shape[0]
                rec["msg"][name]["v"] = rows[:, start:start + count]
                start += count
        else:
            buf = bytearray(self._packer(n).pack(*chain.from_iterable(rows)))
            np.frombuffer(buf, np.uint8).reshape(n, -1)[:, self._const_pos] = self._const_val
            rec = np.frombuffer(buf, self._record_dtype)
        ns = np.round(rec["msg"]["g0"]["v"][:, 0] * 1e9).astype(np.int64)
        seq = np.arange(self.rows, self.rows + n)
        rec["seq"], rec["lt"], rec["pt"] = seq, ns, ns
        size = self._record_dtype.itemsize
        index = {self._signals: (ns, np.arange(n) * size)}
        parts = [bytes(buf)]
        first = -self.rows % self._pose_stride
        if first < n:
            pos, offsets, times, ch = n * size, [], ns[first::self._pose_stride].tolist(), self._pose
            lat, lon, alt, theta, phi, psi = self._pose_columns
            for i, lt in zip(range(first, n, self._pose_stride), times):
                r = rows[i]
                xyz = self._frame_local(r[lat], r[lon], r[alt])
                msg = encode_pose(lt, xyz, _quaternion(r[theta], r[phi], r[psi], self._heading))
                parts.append(_RECORD_HEAD.pack(Opcode.MESSAGE, 22 + len(msg), ch,
                                               (self.rows + i) // self._pose_stride, lt, lt) + msg)
                offsets.append(pos)
                pos += 31 + len(msg)
            index[ch] = (times, offsets)
        self.rows += n
        self._file.chunk(b"".join(parts), index)

    def _packer(self, n: int) -> struct.Struct:
        """``struct`` of ``n`` records: 31 header bytes and the tags as padding, doubles."""
        return _packer(self._record_format, n)

    def _frame_local(self, lat: float, lon: float, alt: float) -> tuple[float, float, float]:
        """Scalar :func:`local_positions` (m)."""
        la, lo = math.radians(lat), math.radians(lon)
        sl, cl = math.sin(la), math.cos(la)
        n = _A_FT / math.sqrt(1 - _E2 * sl * sl)
        ox, oy, oz = self._origin
        x = (n + alt) * cl * math.cos(lo) - ox
        y = (n + alt) * cl * math.sin(lo) - oy
        z = (n * (1 - _E2) + alt) * sl - oz
        (a0, a1, a2), (c0, c1, c2), (u0, u1, u2) = self._rot
        return ((a0 * x + a1 * y + a2 * z) * FT, -(c0 * x + c1 * y + c2 * z) * FT,
                (u0 * x + u1 * y + u2 * z) * FT)

    def end(self, status: str, reason: str, t_end: float, metrics: dict) -> None:
        """Write the end record and metrics, finish the file and rename it to ``path``."""
        if self._file is None:
            return
        f, self._file = self._file, None
        try:
            f.metadata("pitl.end", {"status": status, "reason": reason,
                                    "t_end": repr(float(t_end)), "rows": str(self.rows)})
            f.attachment("metrics.json", "application/json",
                         json.dumps(metrics, sort_keys=True, default=_json_default).encode())
            f.finish()
        finally:
            self._stream.close()
        os.replace(self.partial_path, self.path)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def run_logged(spec, log_dir: str | os.PathLike, name: str | None = None,
               output_dir: str | os.PathLike | None = None, **recorder_options: Any):
    """Fly ``spec`` with an :class:`McapRecorder` writing ``log_dir/<name>.mcap``.

    Returns the ``RunResult`` with ``log_path`` set.
    """
    from .run import run

    path = Path(log_dir) / f"{name or log_name(spec)}.mcap"
    result = run(spec, output_dir, McapRecorder(path, **recorder_options))
    result.log_path = path
    return result


__all__ = ["McapRecorder", "McapFile", "run_logged", "log_name", "run_facts", "signals_schema",
           "frame_transform_schema", "encode_rows", "decode_rows", "row_dtype", "local_frame",
           "local_positions", "attitude_quaternions", "encode_pose"]
