"""The log's byte encoding (sim.logs.encoding) against protobuf's own runtime and mcap's reader.

pitl writes ``pitl.RunSignals`` rows and ``foxglove.FrameTransform`` poses with its own byte
packing; here the schemas it writes are loaded into a protobuf descriptor pool, their message
classes built by protobuf, and every encoded byte compared with what protobuf serializes and
parses: the field names, numbers, types and unit comments, the 1-, 2- and 3-byte field tags
(field numbers 1-15, 16-2047, 2048 and up), the canonical stamp, the record head of an MCAP
message.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from scenarios.geodesy import LocalFrame, ecef_to_geodetic
from sim.engine.spec import RunSpec
from sim.engine.tasks import DEFAULT_POSITION
from sim.logs import encoding
from sim.logs.encoding import (
    attitude_quaternions,
    cached_schema,
    decode_rows,
    encode_pose,
    encode_rows,
    frame_transform_schema,
    local_frame,
    local_positions,
    row_dtype,
    row_template,
    signal_record_layout,
    signals_schema,
)


def message_class(schema: bytes, full_name: str):
    """protobuf's class for ``full_name`` out of a serialized FileDescriptorSet."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(full_name)), files


def columns(n: int) -> list[tuple[str, str]]:
    return [(f"c{i}", "deg" if i % 3 else "") for i in range(n)]


def test_the_signals_schema_is_one_double_per_column_with_its_unit():
    cols = columns(20)
    cls, files = message_class(signals_schema(cols), "pitl.RunSignals")
    (f,) = files.file
    assert (f.name, f.package, f.syntax) == ("pitl/RunSignals.proto", "pitl", "proto3")
    fields = cls.DESCRIPTOR.fields
    assert [(x.name, x.number) for x in fields] == [(name, i + 1) for i, (name, _) in enumerate(cols)]
    assert {x.type for x in fields} == {descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE}
    comments = {tuple(loc.path): loc.leading_comments for loc in f.source_code_info.location}
    assert comments == {(4, 0, 2, i): f" {name} [{unit or '-'}]" for i, (name, unit) in enumerate(cols)}
    assert cached_schema(tuple(cols)) == signals_schema(cols)


@pytest.mark.parametrize("n", [1, 15, 16, 40, 2047, 2048, 2050])
def test_rows_are_the_bytes_protobuf_writes_and_reads(n):
    # protobuf omits a field equal to 0 (proto3): the values here are never 0
    cls, _ = message_class(signals_schema(columns(n)), "pitl.RunSignals")
    rng = np.random.default_rng(n)
    table = rng.uniform(0.5, 2.0, (3, n)) * rng.choice([-1.0, 1.0], (3, n))
    table[0, 0] = np.inf  # any double is written as its 8 bytes
    encoded = encode_rows(table, row_template(n))
    assert encoded.dtype == row_dtype(n) and encoded.dtype.itemsize == row_template(n).dtype.itemsize
    names = [x.name for x in cls.DESCRIPTOR.fields]
    for row, values in zip(encoded, table, strict=True):
        reference = cls(**dict(zip(names, values.tolist(), strict=True)))
        assert row.tobytes() == reference.SerializeToString(deterministic=True)
        parsed = cls.FromString(row.tobytes())
        assert [getattr(parsed, name) for name in names] == values.tolist()
    decoded = decode_rows(encoded.tobytes(), n)
    assert decoded is not None and decoded.tolist() == table.tolist()


def test_tag_lengths_change_at_field_16_and_2048():
    # a field's tag is the varint of number << 3 | 1: 1 byte below 16, 2 below 2048, then 3
    sizes = {n: row_dtype(n).itemsize for n in (15, 16, 2047, 2048)}
    assert sizes == {15: 15 * 9, 16: 15 * 9 + 10, 2047: 15 * 9 + 2032 * 10, 2048: 15 * 9 + 2032 * 10 + 11}
    assert [row_template(17).tobytes()[i] for i in (0, 9 * 15, 9 * 15 + 1)] == [0x09, 0x81, 0x01]


def test_rows_of_another_layout_are_not_decoded():
    good = encode_rows(np.ones((2, 5)), row_template(5)).tobytes()
    assert decode_rows(good[:-1], 5) is None  # not a whole number of rows
    assert decode_rows(good, 4) is None  # 90 bytes are not rows of 4 fields (36 bytes)
    assert decode_rows(encode_rows(np.ones((3, 4)), row_template(4)).tobytes(), 6) is None  # 108 = 2 x 54
    bad = bytearray(good)
    bad[9] ^= 0x08  # the second field's tag now says field 2 -> 3
    assert decode_rows(bytes(bad), 5) is None
    bad = bytearray(good)
    bad[1] ^= 0xFF  # a value byte: still the layout
    assert decode_rows(bytes(bad), 5) is not None
    assert decode_rows(b"", 5).shape == (0, 5)


@pytest.mark.parametrize("n", [3, 16])
def test_a_signals_record_is_an_mcap_message_record(n):
    dtype, constant, slots = signal_record_layout(n, 7)
    record = np.frombuffer(constant, dtype).copy()
    values = np.arange(1.0, n + 1.0)
    raw = bytearray(record.tobytes())
    for slot, v in zip(slots, values, strict=True):
        raw[slot : slot + 8] = struct.pack("<d", v)
    # MCAP Message: opcode 0x05, u64 length of what follows, u16 channel, u32 sequence, two u64 times
    op, length, channel, sequence, log_time, publish_time = struct.unpack_from("<BQHIQQ", raw)
    body = bytes(raw[31:])
    assert (op, length, channel, sequence, log_time, publish_time) == (0x05, 22 + len(body), 7, 0, 0, 0)
    assert body == encode_rows(values[None, :], row_template(n)).tobytes()
    assert len(raw) == dtype.itemsize


def test_a_pose_is_the_canonical_protobuf_frame_transform():
    cls, files = message_class(frame_transform_schema(), "foxglove.FrameTransform")
    assert [f.name for f in files.file] == [
        "google/protobuf/timestamp.proto",
        "foxglove/Vector3.proto",
        "foxglove/Quaternion.proto",
        "foxglove/FrameTransform.proto",
    ]
    assert [f.name for f in cls.DESCRIPTOR.fields] == [
        "timestamp",
        "parent_frame_id",
        "child_frame_id",
        "translation",
        "rotation",
    ]
    xyz, quat = (12.5, -3.25, 100.0), (0.1, -0.2, 0.3, 0.9273618495495704)
    for log_ns in (0, 999_999_999, 1_000_000_000, 123_456_789_012, 5_000_000_000):
        msg = cls.FromString(encode_pose(log_ns, xyz, quat))
        assert (msg.timestamp.seconds, msg.timestamp.nanos) == divmod(log_ns, 1_000_000_000)
        assert (msg.parent_frame_id, msg.child_frame_id) == ("local", "aircraft")
        assert (msg.translation.x, msg.translation.y, msg.translation.z) == xyz
        assert (msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w) == quat
        built = cls(
            parent_frame_id="local",
            child_frame_id="aircraft",
            translation=dict(zip("xyz", xyz, strict=True)),
            rotation=dict(zip("xyzw", quat, strict=True)),
        )
        built.timestamp.FromNanoseconds(log_ns)  # an empty stamp is still written (0x0a 0x00)
        assert encode_pose(log_ns, xyz, quat) == built.SerializeToString(deterministic=True)


def test_the_glide_paths_frame_is_at_the_aim_point_along_the_runway():
    spec = RunSpec.from_scenario("glide_path_c172p")
    task = spec.config["task"]
    rw = task["runway"]
    frame, heading = local_frame(spec.config)
    assert heading == rw["heading_deg"]
    threshold = LocalFrame(rw["lat_deg"], rw["lon_deg"], rw["elevation_ft"], rw["heading_deg"])
    # the aim point is aim_point_ft along the runway from the threshold, on it
    along, right, up = threshold.to_local(frame.origin)
    assert (along, right, up) == pytest.approx((task["aim_point_ft"], 0.0, 0.0), abs=1e-6)
    # 1000 ft along the threshold's tangent plane: above the ellipsoid by ~d²/2R (R ~ 2.09e7 ft)
    h = ecef_to_geodetic(frame.origin)[2]
    assert h - rw["elevation_ft"] == pytest.approx(task["aim_point_ft"] ** 2 / (2 * 2.09e7), rel=0.01)
    # its x axis is the runway's: a point further along the runway is straight ahead
    ahead = threshold.to_ecef([task["aim_point_ft"] + 500.0, 0.0, 0.0])
    # (to a few hundredths of a foot: the two tangent planes are 1000 ft apart on the Earth)
    assert frame.to_local(ahead) == pytest.approx((500.0, 0.0, 0.0), abs=0.05)


def test_a_pitch_tasks_frame_is_under_the_start_position():
    frame, heading = local_frame(RunSpec.from_scenario("pitch_step").config)
    lat, lon, terrain, start_heading = DEFAULT_POSITION
    assert heading == start_heading
    got = ecef_to_geodetic(frame.origin)
    assert got == pytest.approx((lat, lon, terrain), abs=1e-9)


def test_level_flight_along_the_heading_is_the_identity_rotation():
    # yaw is psi - heading wrapped to ±180: heading 297, psi 297 (and 297 ± 360) is no rotation
    q = attitude_quaternions(np.zeros(3), np.zeros(3), np.array([297.0, -63.0, 657.0]), 297.0)
    np.testing.assert_array_equal(q, [[0.0, 0.0, 0.0, 1.0]] * 3)
    # 10 degrees right of the heading is a yaw of -10 about z up: (0, 0, -sin 5°, cos 5°)
    (q,) = attitude_quaternions(np.zeros(1), np.zeros(1), np.array([307.0]), 297.0)
    np.testing.assert_allclose(q, [0.0, 0.0, -np.sin(np.radians(5.0)), np.cos(np.radians(5.0))], atol=1e-15)


def test_single_precision_inputs_give_the_double_precision_pose():
    # a float32 column (a user's own log) is widened first: the same pose as its float64 values
    rng = np.random.default_rng(5)
    lat, lon = (
        (37.6 + 0.05 * rng.random(9)).astype(np.float32),
        (-122.37 + 0.05 * rng.random(9)).astype(np.float32),
    )
    alt = (3000 * rng.random(9)).astype(np.float32)
    frame = LocalFrame(37.6, -122.37, 13.0, 297.0)
    wide = [a.astype(np.float64) for a in (lat, lon, alt)]
    np.testing.assert_array_equal(local_positions(frame, lat, lon, alt), local_positions(frame, *wide))
    angles = [rng.uniform(-80, 80, 9).astype(np.float32) for _ in range(2)] + [
        rng.uniform(0, 360, 9).astype(np.float32)
    ]
    np.testing.assert_array_equal(
        attitude_quaternions(*angles, 297.0),
        attitude_quaternions(*[a.astype(np.float64) for a in angles], 297.0),
    )


def test_the_quaternion_terms_are_the_documented_products():
    # qx = sr cp cy - cr sp sy, qy = cr sp cy + sr cp sy, qz = cr cp sy - sr sp cy,
    # qw = cr cp cy + sr sp sy; the terms' rows are (roll, pitch, yaw) each cos (0) or sin (1)
    rng = np.random.default_rng(6)
    for r, p, y in rng.uniform(-np.pi, np.pi, (5, 3)):
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        products = np.array([a * b * c for a in (cr, sr) for b in (cp, sp) for c in (cy, sy)])
        documented = [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
        np.testing.assert_allclose(products @ encoding._quaternion_terms(), documented, rtol=0, atol=1e-15)
