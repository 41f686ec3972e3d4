"""A damaged log is a LogError or a recovered, incomplete read; a bug of the reader is neither.

Every file here is a real pitl log with real damage: bytes changed in place, a chunk's
compressed frame cut or overwritten.
"""

from __future__ import annotations

import struct
import warnings

import pytest
from mcap.reader import make_reader

from pilots.errors import LogError
from sim.engine.spec import RunSpec
from sim.logs.mcap_reader import chunk_records
from sim.logs.recorder import run_logged
from sim.logs.run_log import TruncatedLogWarning, load_run

CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    spec = RunSpec.from_scenario("pitch_step", delay="pade:2", duration=3.0)
    return run_logged(spec, tmp_path_factory.mktemp("damaged"))


@pytest.fixture
def damaged(logged, tmp_path):
    """``damaged(edit)``: a copy of the log whose bytes ``edit(bytearray)`` changed."""

    def make(edit) -> object:
        data = bytearray(logged.log_path.read_bytes())
        edit(data)
        path = tmp_path / "damaged.mcap"
        path.write_bytes(bytes(data))
        return path

    return make


def _replace_after(data: bytearray, anchor: bytes, old: bytes, new: bytes) -> None:
    """Replace the first ``old`` after the first ``anchor`` with ``new`` (same length)."""
    assert len(old) == len(new)
    at = data.index(old, data.index(anchor))
    data[at : at + len(old)] = new


def _chunks(path) -> list[tuple[int, int]]:
    """(offset, record length) of every chunk, as mcap's own summary places them."""
    with open(path, "rb") as f:
        return [(c.chunk_start_offset, c.chunk_length) for c in make_reader(f).get_summary().chunk_indexes]


def _chunk_parts(body: bytes) -> tuple[bytes, bytes]:
    """(chunk header up to the compressed data's length field, compressed data) of a chunk body."""
    name_length = CHUNK_HEAD.unpack_from(body)[4]
    at = CHUNK_HEAD.size + name_length
    (data_length,) = struct.unpack_from("<Q", body, at)
    return body[:at], body[at + 8 : at + 8 + data_length]


@pytest.mark.jsbsim
def test_a_spec_attachment_that_is_not_json_is_a_log_error(logged, damaged):
    spec_json = logged.spec.to_json().encode()
    path = damaged(lambda d: _replace_after(d, b"spec.json", spec_json[:2], b"[" + spec_json[1:2]))
    with pytest.raises(
        LogError, match=r"damaged\.mcap: log damaged \(its attachment 'spec\.json' is not JSON"
    ):
        load_run(path)


@pytest.mark.jsbsim
def test_an_end_record_without_its_status_is_a_log_error(damaged):
    path = damaged(lambda d: _replace_after(d, b"pitl.end", b"status", b"statux"))
    with pytest.raises(LogError, match=r"log damaged \(its end record lacks the status or the reason"):
        load_run(path)


@pytest.mark.jsbsim
def test_a_record_that_does_not_parse_ends_the_read_with_the_rows_before(logged, damaged):
    # the end record's key "status" is no longer UTF-8: its metadata record does not parse
    path = damaged(lambda d: _replace_after(d, b"pitl.end", b"status", b"\xffstatu"))
    with pytest.warns(TruncatedLogWarning, match="a damaged metadata record"):
        log = load_run(path)
    assert not log.complete and log.status == "incomplete"
    assert log.signals["time"].tobytes() == logged.signals["time"].tobytes()  # every chunk came before


def _with_chunk(data: bytearray, offset: int, length: int, compressed: bytes) -> None:
    """Put ``compressed`` in place of the chunk's compressed data (record and data lengths fixed)."""
    head, _ = _chunk_parts(bytes(data[offset + 9 : offset + length]))
    body = head + struct.pack("<Q", len(compressed)) + compressed
    data[offset : offset + length] = struct.pack("<BQ", 0x06, len(body)) + body


@pytest.mark.parametrize(
    "damage, shown",
    [
        (lambda frame: frame[: len(frame) // 2], "did not decompress full frame"),  # a cut frame
        (lambda frame: frame[: len(frame) // 2] + b"\xff" * (len(frame) - len(frame) // 2), "corruption"),
        (lambda frame: b"\x00\x00\x00\x00" + frame[4:], "content size from frame header"),  # no magic
    ],
)
@pytest.mark.jsbsim
def test_a_chunk_whose_zstd_frame_is_cut_or_corrupt_ends_the_read_there(logged, damaged, damage, shown):
    offset, length = _chunks(logged.log_path)[1]
    body = logged.log_path.read_bytes()[offset + 9 : offset + length]
    head, frame = _chunk_parts(body)
    with pytest.raises(LogError, match=f"chunk does not decompress.*{shown}"):
        chunk_records(head + struct.pack("<Q", len(damage(frame))) + damage(frame))
    path = damaged(lambda d: _with_chunk(d, offset, length, damage(frame)))
    with pytest.warns(TruncatedLogWarning, match="log damaged \\(chunk does not decompress"):
        log = load_run(path)
    assert log.signals["time"].size == 120  # the first chunk (1 s at 120 Hz) only


@pytest.mark.jsbsim
def test_a_chunk_header_cut_short_is_a_log_error(logged):
    offset, _ = _chunks(logged.log_path)[0]
    body = logged.log_path.read_bytes()[offset + 9 : offset + 9 + CHUNK_HEAD.size + 2]
    with pytest.raises(LogError, match="a damaged chunk header"):
        chunk_records(body)


def _a_bug(*args, **kwargs):
    raise IndexError("a bug in the reader")


@pytest.mark.parametrize("where", ["split_messages", "decode_rows"])
@pytest.mark.jsbsim
def test_a_bug_in_the_reader_is_not_reported_as_a_damaged_log(logged, monkeypatch, where):
    monkeypatch.setattr(f"sim.logs.run_log.{where}", _a_bug)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nor recovered from as if the file were cut
        with pytest.raises(IndexError, match="a bug in the reader"):
            load_run(logged.log_path)
