"""Byte-level encoding for pitl's MCAP logs: protobuf schemas, wide rows, poses.

A ``pitl.RunSignals`` message holds only doubles, so it has a fixed byte layout (tag
bytes + little-endian double per field): a whole block of rows is encoded at once
through a numpy structured array. Poses are ``foxglove.FrameTransform`` messages in the
run's local frame (x along the runway or initial heading, y left, z up, metres).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np
from google.protobuf import descriptor_pb2, timestamp_pb2

from scenarios.geodesy import E2 as _E2
from scenarios.geodesy import A as _A_FT
from scenarios.geodesy import LocalFrame, ecef_to_geodetic

SIGNALS_TOPIC = "/pitl/signals"
POSE_TOPIC = "/pitl/pose"
SIGNALS_SCHEMA = "pitl.RunSignals"
POSE_SCHEMA = "foxglove.FrameTransform"
LOCAL_FRAME, BODY_FRAME = "local", "aircraft"
POSE_RATE_HZ = 10.0
PARTIAL_SUFFIX = ".partial"
LIBRARY_PREFIX = "pitl/"
MAX_CHUNK_ROWS = 1000
"""Most rows in one chunk of a pitl log. The writer never puts more in one
(:meth:`sim.logs.recorder.McapRecorder.write` cuts a larger block into several chunks) and the
reader refuses a chunk that claims more (:mod:`sim.logs.mcap_reader`). At the engine's flush of
one simulated second (``sim.engine.plan.FLUSH_EVERY_S``) a run at the top rate, 1000 Hz
(``scenarios.RATE_RANGE_HZ``), fills a chunk exactly."""
FT = 0.3048
"""Metres per foot."""


# -- protobuf schemas -------------------------------------------------------------------
@lru_cache(maxsize=64)
def cached_schema(columns: tuple[tuple[str, str], ...]) -> bytes:
    return signals_schema(columns)


def signals_schema(columns: Sequence[tuple[str, str]]) -> bytes:
    """Serialized ``FileDescriptorSet`` of ``pitl.RunSignals``: one double per column.

    Parameters
    ----------
    columns : sequence of (name, unit)
        Field ``i + 1`` is named ``columns[i][0]``; units go in the file's comments.
    """
    f = descriptor_pb2.FileDescriptorProto(name="pitl/RunSignals.proto", package="pitl", syntax="proto3")
    msg = f.message_type.add(name="RunSignals")
    for i, (name, _) in enumerate(columns):
        msg.field.add(
            name=name,
            number=i + 1,
            type=descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
            label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL,
        )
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
        f = descriptor_pb2.FileDescriptorProto(
            name=name, package="foxglove", syntax="proto3", dependency=list(deps)
        )
        m = f.message_type.add(name=message)
        for number, (fname, ftype, tname) in enumerate(fields, 1):
            extra = {"type_name": tname} if tname else {}
            m.field.add(name=fname, number=number, type=ftype, label=D.LABEL_OPTIONAL, **extra)
        return f

    dbl = D.TYPE_DOUBLE
    vec = file("foxglove/Vector3.proto", "Vector3", [(c, dbl, None) for c in "xyz"])
    quat = file("foxglove/Quaternion.proto", "Quaternion", [(c, dbl, None) for c in "xyzw"])
    tf = file(
        "foxglove/FrameTransform.proto",
        "FrameTransform",
        [
            ("timestamp", D.TYPE_MESSAGE, ".google.protobuf.Timestamp"),
            ("parent_frame_id", D.TYPE_STRING, None),
            ("child_frame_id", D.TYPE_STRING, None),
            ("translation", D.TYPE_MESSAGE, ".foxglove.Vector3"),
            ("rotation", D.TYPE_MESSAGE, ".foxglove.Quaternion"),
        ],
        deps=[ts.name, vec.name, quat.name],
    )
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
def row_template(n_fields: int) -> np.ndarray:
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


_MESSAGE_RECORD_HEAD = [
    ("op", "u1"),
    ("len", "<u8"),
    ("ch", "<u2"),
    ("seq", "<u4"),
    ("lt", "<u8"),
    ("pt", "<u8"),
]


@lru_cache(maxsize=64)
def signal_record_layout(n_fields: int, channel: int) -> tuple[np.dtype, bytes, np.ndarray]:
    """The MCAP message record of one signals row.

    Returns
    -------
    dtype : numpy.dtype
        Record head (opcode, length, channel, sequence, log and publish time) + message.
    constant : bytes
        One record with every constant byte in place (opcode, length, channel, tags).
    slots : (n_fields,) intp array
        Offset of each field's double in the record.
    """
    template = row_template(n_fields)
    dtype = np.dtype([*_MESSAGE_RECORD_HEAD, ("msg", template.dtype)])
    const = np.zeros((), dtype)
    const["op"], const["len"] = 0x05, 22 + template.dtype.itemsize
    const["ch"], const["msg"] = channel, template
    msg, head = template.dtype, dtype.fields["msg"][1]
    slots = [
        head + msg.fields[g][1] + j * msg[g].base.itemsize + msg[g].base["tag"].itemsize
        for g in msg.names
        for j in range(msg[g].shape[0])
    ]
    return dtype, const.tobytes(), np.array(slots, dtype=np.intp)


def encode_rows(table: np.ndarray, template: np.ndarray) -> np.ndarray:
    """Encode a (rows, fields) float array as protobuf messages (one record per row)."""
    out = np.empty(table.shape[0], template.dtype)
    start = 0
    for name in template.dtype.names:
        count = template.dtype[name].shape[0]
        out[name]["tag"] = template[name]["tag"]
        out[name]["v"] = table[:, start : start + count]
        start += count
    return out


@lru_cache(maxsize=64)
def _tag_mask(n_fields: int) -> tuple[np.ndarray, np.ndarray]:
    """(mask with 0xFF on the tag bytes of one encoded message, the template's masked bytes)."""
    template = row_template(n_fields)
    ones = np.zeros((), template.dtype)
    for name in template.dtype.names:
        ones[name]["tag"] = 0xFF
    mask = np.frombuffer(ones.tobytes(), np.uint8).copy()
    return mask, np.frombuffer(template.tobytes(), np.uint8) & mask


def decode_rows(data: bytes, n_fields: int) -> np.ndarray | None:
    """Inverse of :func:`encode_rows` (a (rows, fields) array); None if the layout differs."""
    template = row_template(n_fields)
    size = template.dtype.itemsize
    if len(data) % size:
        return None
    mask, tags = _tag_mask(n_fields)
    raw = np.frombuffer(data, np.uint8).reshape(-1, size)
    if not ((raw & mask) == tags).all():  # every tag byte as in the template
        return None
    rows = np.frombuffer(data, template.dtype)
    out = np.empty((rows.size, n_fields))
    start = 0
    for name in template.dtype.names:
        count = template.dtype[name].shape[0]
        out[:, start : start + count] = rows[name]["v"]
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
    from sim.engine.tasks import DEFAULT_POSITION

    lat, lon, terrain, heading = DEFAULT_POSITION
    return LocalFrame(lat, lon, terrain, heading), float(heading)


def local_positions(frame: LocalFrame, lat: np.ndarray, lon: np.ndarray, alt_ft: np.ndarray) -> np.ndarray:
    """(n, 3) positions in metres: x along the frame heading, y to the left, z up.

    Few numpy calls on (2, n) and (3, n) arrays: the recorder calls this once per chunk
    on a dozen poses, where the cost is the number of calls, not their size.
    """
    rad = np.radians(np.array((lat, lon), dtype=float))
    s, c = np.sin(rad), np.cos(rad)
    n = _A_FT / np.sqrt(1.0 - _E2 * s[0] ** 2)
    nc = (n + alt_ft) * c[0]
    ecef = np.array((nc * c[1], nc * s[1], (n * (1.0 - _E2) + alt_ft) * s[0]))
    local = (frame.rotation @ (ecef - frame.origin[:, None])).T  # along, right, up (ft)
    return (local * _LEFT) * FT


_LEFT = np.array([1.0, -1.0, 1.0])
"""(along, right, up) -> (x, y, z) with y to the left."""


def _quaternion_terms() -> np.ndarray:
    """(8, 4): xyzw as sums of the products (cos|sin)(roll/2)·(cos|sin)(pitch/2)·(cos|sin)(yaw/2).

    ``qx = sr cp cy - cr sp sy``, ``qy = cr sp cy + sr cp sy``, ``qz = cr cp sy - sr sp cy``,
    ``qw = cr cp cy + sr sp sy`` (index 0 = cos, 1 = sin; roll, pitch, yaw in that order).
    """
    terms = np.zeros((2, 2, 2, 4))
    for component, first, second, sign in (
        (0, (1, 0, 0), (0, 1, 1), -1.0),
        (1, (0, 1, 0), (1, 0, 1), 1.0),
        (2, (0, 0, 1), (1, 1, 0), -1.0),
        (3, (0, 0, 0), (1, 1, 1), 1.0),
    ):
        terms[(*first, component)] = 1.0
        terms[(*second, component)] = sign
    return terms.reshape(8, 4)


_QUATERNION_TERMS = _quaternion_terms()


def attitude_quaternions(theta: np.ndarray, phi: np.ndarray, psi: np.ndarray, heading: float) -> np.ndarray:
    """(n, 4) xyzw quaternions of the body (x forward, y left, z up) in the local frame.

    Roll ``phi``, pitch ``-theta`` and yaw ``-(psi - heading)`` (wrapped to ±180°), halved;
    the products of their cosines and sines summed by :func:`_quaternion_terms`.
    """
    yaw = (np.asarray(psi, dtype=float) - heading + 180.0) % 360.0 - 180.0
    half = np.array((phi, -np.asarray(theta, dtype=float), -yaw), dtype=float) * (np.pi / 360.0)
    cs = np.array((np.cos(half), np.sin(half)))  # (cos|sin, roll|pitch|yaw, n)
    products = cs[:, None, None, 0] * cs[None, :, None, 1] * cs[None, None, :, 2]  # (2, 2, 2, n)
    return products.reshape(8, -1).T @ _QUATERNION_TERMS


_POSE_TAIL = struct.Struct("<2s" + "B d" * 3 + "2s" + "B d" * 4)
FRAMES = (
    b"\x12"
    + bytes([len(LOCAL_FRAME)])
    + LOCAL_FRAME.encode()
    + b"\x1a"
    + bytes([len(BODY_FRAME)])
    + BODY_FRAME.encode()
)
RECORD_HEAD = struct.Struct("<BQHIQQ")


CHUNK_HEAD = struct.Struct("<BQQQQII4sQ")  # MCAP chunk record up to its records (4-byte "zstd" name)
INDEX_HEAD = struct.Struct("<BQHI")  # MCAP message-index record up to its entries


def encode_pose(log_ns: int, xyz: Sequence[float], quat: Sequence[float]) -> bytes:
    """One ``foxglove.FrameTransform`` message (canonical protobuf, zero stamp parts omitted)."""
    sec, nanos = divmod(int(log_ns), 1_000_000_000)
    stamp = (b"\x08" + _varint(sec) if sec else b"") + (b"\x10" + _varint(nanos) if nanos else b"")
    x, y, z = xyz
    qx, qy, qz, qw = quat
    return (
        b"\x0a"
        + bytes([len(stamp)])
        + stamp
        + FRAMES
        + _POSE_TAIL.pack(
            b"\x22\x1b", 0x09, x, 0x11, y, 0x19, z, b"\x2a\x24", 0x09, qx, 0x11, qy, 0x19, qz, 0x21, qw
        )
    )
