"""Hostile logs: what a log claims about itself is checked before pitl believes it.

Every file here is a real pitl log (``pitch_step_logs``) rewritten by the test: a chunk replaced
by a real zstd (or lz4) bomb, compressed in pieces so that the test stays small; a chunk header
claiming 2**62 bytes; a ``spec.json`` attachment of 200 000 ``[``; length fields that lie. Each
goes through the real ``pitl`` command in a process whose address space is limited
(:data:`MEMORY_LIMIT`) and whose time is limited (:data:`TIME_LIMIT_S`): a reader that believes
the file fails the test instead of taking the machine.
"""

from __future__ import annotations

import os
import resource
import struct
import subprocess
import sys
import warnings
from pathlib import Path

import lz4.frame
import numpy as np
import pytest
import zstandard
from mcap.records import Attachment, Footer

from scenarios.user_files import MAX_JSON_BYTES
from sim.logs.encoding import MAX_CHUNK_ROWS, signal_record_layout
from sim.logs.mcap_reader import POSE_RECORD_BYTES, max_chunk_bytes
from sim.logs.mcap_writer import encode_record
from sim.logs.run_log import load_run

PITL = Path(sys.executable).with_name("pitl")
MEMORY_LIMIT = 2**30
"""Address space of a checked ``pitl`` process (1 GiB). An honest review of a 3-s log peaks at
0.71 GB of address space (VmPeak, ``MALLOC_ARENA_MAX=2``), ``identify`` and ``run --compare`` at
0.47 GB. Not 1.5 GB: given that much, Rerun reserves more and an honest review then fails
(measured: it passes at 1.0, fails at 1.5 and passes again at 2 GB). The 3 GiB bomb took
3.3 GB of resident memory before it was bounded."""
TIME_LIMIT_S = 120
"""Wall time of a checked process: an honest review takes ~2 s on a busy 2-core machine."""

MAGIC = b"\x89MCAP0\r\n"
CHUNK, ATTACHMENT, FOOTER, SCHEMA, METADATA = 0x06, 0x09, 0x02, 0x03, 0x0C
GIB = 2**30


def bounded_pitl(*args: str | os.PathLike, cwd: Path) -> subprocess.CompletedProcess:
    """``pitl ARGS`` with at most :data:`MEMORY_LIMIT` bytes of address space and :data:`TIME_LIMIT_S`."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))

    env = {**os.environ, "MALLOC_ARENA_MAX": "2"}  # glibc reserves 64 MiB per arena, one per thread
    return subprocess.run(
        [str(PITL), *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=TIME_LIMIT_S,
        env=env,
        preexec_fn=limit,
    )


def records(data: bytes) -> list[tuple[int, int, int]]:
    """(opcode, offset, record length) of every top-level record, up to the footer."""
    found, pos = [], len(MAGIC)
    while pos + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, pos)
        found.append((opcode, pos, 9 + length))
        if opcode == FOOTER:
            break
        pos += 9 + length
    return found


def chunks(data: bytes) -> list[tuple[int, int]]:
    """(offset, record length) of every chunk."""
    return [(at, n) for op, at, n in records(data) if op == CHUNK]


def chunk_fields(data: bytes, at: int) -> tuple[int, int, int, bytes]:
    """(start time, end time, declared uncompressed size, compressed records) of the chunk at ``at``."""
    start, end, size, _crc, name_length = struct.unpack_from("<QQQII", data, at + 9)
    pos = at + 9 + 28 + name_length
    (length,) = struct.unpack_from("<Q", data, pos)
    return start, end, size, data[pos + 8 : pos + 8 + length]


def with_chunk(data: bytes, k: int, frame: bytes, declared: int, compression: bytes = b"zstd") -> bytes:
    """``data`` with chunk ``k``'s records replaced by ``frame``, declaring ``declared`` bytes (no CRC)."""
    at, n = chunks(data)[k]
    start, end, _, _ = chunk_fields(data, at)
    body = (
        struct.pack("<QQQII", start, end, declared, 0, len(compression))
        + compression
        + struct.pack("<Q", len(frame))
        + frame
    )
    return data[:at] + struct.pack("<BQ", CHUNK, len(body)) + body + data[at + n :]


def with_attachment(data: bytes, name: str, content: bytes) -> bytes:
    """``data`` with the attachment ``name`` holding ``content`` instead."""
    for op, at, n in records(data):
        if op == ATTACHMENT and name.encode() in data[at : at + 64]:
            record = Attachment(
                log_time=0, create_time=0, name=name, media_type="application/json", data=content
            )
            return data[:at] + encode_record(record) + data[at + n :]
    raise AssertionError(f"no attachment {name!r}")


def lie_in_record(data: bytes, opcode: int, field_offset: int, value: int = 2**62) -> bytes:
    """``data`` with the u64 (or u32) length field ``field_offset`` bytes into the first ``opcode``
    record's body set to ``value`` (the record's own length unchanged)."""
    at = next(at for op, at, _ in records(data) if op == opcode) + 9 + field_offset
    width = 8 if value >= 2**32 else 4
    return data[:at] + value.to_bytes(width, "little") + data[at + width :]


def zeros_zstd(n: int, content_size: bool = True, piece: int = 16 * 2**20) -> bytes:
    """A zstd frame of ``n`` zero bytes, compressed ``piece`` bytes at a time (never ``n`` in memory)."""
    compressor = zstandard.ZstdCompressor(level=3, write_content_size=content_size)
    stream = compressor.compressobj(size=n if content_size else -1)
    zeros, parts, left = bytes(piece), [], n
    while left:
        take = min(piece, left)
        parts.append(stream.compress(zeros if take == piece else zeros[:take]))
        left -= take
    return b"".join([*parts, stream.flush()])


def zeros_lz4(n: int, piece: int = 16 * 2**20) -> bytes:
    """An lz4 frame of ``n`` zero bytes, compressed ``piece`` bytes at a time."""
    compressor = lz4.frame.LZ4FrameCompressor()
    zeros, parts, left = bytes(piece), [compressor.begin()], n
    while left:
        take = min(piece, left)
        parts.append(compressor.compress(zeros if take == piece else zeros[:take]))
        left -= take
    return b"".join([*parts, compressor.flush()])


@pytest.fixture(scope="module")
def real_log(pitch_step_logs: Path) -> bytes:
    """The bytes of a real 3-s pitch_step log (exact delay)."""
    return (pitch_step_logs / "pitch_step_c172p_exact.mcap").read_bytes()


@pytest.fixture(scope="module")
def zstd_bomb() -> bytes:
    """3 GiB of zeros as one zstd frame declaring its size (~100 kB)."""
    return zeros_zstd(3 * GIB)


@pytest.fixture(scope="module")
def zstd_bomb_unsized() -> bytes:
    """3 GiB of zeros as one zstd frame that does not declare its size."""
    return zeros_zstd(3 * GIB, content_size=False)


def row_bytes_of(path: Path) -> int:
    """The largest row a chunk of the log at ``path`` may hold: its signal record and a pose record."""
    return signal_record_layout(len(load_run(path).units), 0)[0].itemsize + POSE_RECORD_BYTES


@pytest.fixture(scope="module")
def hostile(real_log, pitch_step_logs, zstd_bomb, zstd_bomb_unsized) -> dict[str, tuple[bytes, str]]:
    """Hostile logs built from the real one: name -> (bytes, a text the refusal must show)."""
    real = real_log
    _, _, honest, frame = chunk_fields(real, chunks(real)[0][0])
    over = max_chunk_bytes(row_bytes_of(pitch_step_logs / "pitch_step_c172p_exact.mcap"), len(frame)) + 1
    full = over - 1  # what an honest chunk of 1000 rows may hold, from any number of compressed bytes
    lz4_bomb = zeros_lz4(256 * 2**20)
    built = {
        "3 GiB of zeros": (with_chunk(real, 0, zstd_bomb, 3 * GIB), "declares 3221225472 bytes"),
        "a header claiming 2**62": (with_chunk(real, 0, frame, 2**62), "declares 4611686018427387904"),
        "one byte past the bound": (with_chunk(real, 0, frame, over), f"declares {over} bytes"),
        "a full chunk's size in a few bytes": (  # each of many such chunks would be a bomb
            with_chunk(real, 0, zeros_zstd(full), full),
            f"declares {full} bytes uncompressed from {len(zeros_zstd(full))} compressed",
        ),
        "a frame declaring 3 GiB in an honest chunk": (
            with_chunk(real, 0, zstd_bomb, honest),
            "zstd frame declaring 3221225472 bytes",
        ),
        "an unsized frame of 3 GiB in an honest chunk": (
            with_chunk(real, 0, zstd_bomb_unsized, honest),
            f"decompresses to more than the {honest} bytes",
        ),
        "lz4: 256 MiB of zeros": (with_chunk(real, 0, lz4_bomb, 256 * 2**20, b"lz4"), "declares 268435456"),
        "lz4: 256 MiB of zeros in an honest chunk": (
            with_chunk(real, 0, lz4_bomb, honest, b"lz4"),
            f"decompresses to more than the {honest} bytes",
        ),
        "uncompressed, claiming 2**62": (
            with_chunk(real, 0, frame, 2**62, b""),
            "declares 4611686018427387904",
        ),
    }
    assert list(built) == HOSTILE
    return built


HOSTILE = [
    "3 GiB of zeros",
    "a header claiming 2**62",
    "one byte past the bound",
    "a full chunk's size in a few bytes",
    "a frame declaring 3 GiB in an honest chunk",
    "an unsized frame of 3 GiB in an honest chunk",
    "lz4: 256 MiB of zeros",
    "lz4: 256 MiB of zeros in an honest chunk",
    "uncompressed, claiming 2**62",
]


@pytest.mark.jsbsim
def test_an_honest_review_fits_in_the_memory_limit(pitch_step_logs, tmp_path):
    res = bounded_pitl("review", pitch_step_logs / "pitch_step_c172p_exact.mcap", "-o", "r.rrd", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r.rrd").stat().st_size > 0


@pytest.mark.jsbsim
@pytest.mark.parametrize("name", HOSTILE)
def test_review_refuses_a_bomb_in_one_line_within_the_limit(hostile, name, tmp_path, one_line_exit_2):
    data, shown = hostile[name]
    path = tmp_path / "bomb.mcap"
    path.write_bytes(data)
    assert len(data) < 2_000_000  # the file is small: what it claims is not
    res = bounded_pitl("review", path, "-o", "r.rrd", cwd=tmp_path)
    one_line_exit_2(res, str(path), "refused: chunk 1 (at byte", shown)
    assert not (tmp_path / "r.rrd").exists()


@pytest.mark.jsbsim
@pytest.mark.parametrize("name", ["3 GiB of zeros", "a header claiming 2**62"])
@pytest.mark.parametrize(
    "command",
    [
        ("identify", "{log}", "--no-plots", "--out", "id"),
        ("run", "pitch_step", "--no-log", "--duration", "0.2", "--compare", "human:{log}"),
    ],
    ids=["identify", "run --compare human:LOG"],
)
def test_identify_and_compare_refuse_a_bomb_in_one_line(hostile, name, command, tmp_path, one_line_exit_2):
    data, shown = hostile[name]
    path = tmp_path / "bomb.mcap"
    path.write_bytes(data)
    res = bounded_pitl(*[a.format(log=path) for a in command], cwd=tmp_path)
    one_line_exit_2(res, str(path), "refused: chunk 1", shown)


@pytest.mark.jsbsim
def test_a_bomb_in_a_cut_partial_log_is_refused_not_recovered(hostile, tmp_path, one_line_exit_2):
    data, shown = hostile["3 GiB of zeros"]
    at, n = chunks(data)[1]
    path = tmp_path / "cut.mcap.partial"  # a killed writer's file: no footer, cut mid-chunk
    path.write_bytes(data[: at + n // 2])
    one_line_exit_2(bounded_pitl("review", path, "-o", "r.rrd", cwd=tmp_path), str(path), shown)


@pytest.mark.jsbsim
def test_a_sweep_resumed_on_a_bomb_baseline_notes_it_within_the_limit(zstd_bomb, tmp_path):
    # the sweep's resume reads a finished baseline's log back to compare the Padé runs still to
    # fly; an unreadable baseline log is a note on those runs (sim.sweep.runner), not a stop
    out = tmp_path / "sw"
    sweep = ("sweep", "pitch_step", "--orders", "1,2", "--taus", "0.3", "--duration", "0.5", "--workers", "1")
    first = bounded_pitl(*sweep, "--out", out, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    rows = (out / "summary.csv").read_text().splitlines()
    baseline = next(r.split(",")[0] for r in rows[1:] if ",exact," in r)
    pade2 = next(r.split(",")[0] for r in rows[1:] if ",pade:2," in r)
    (out / "summary.csv").write_text("\n".join(r for r in rows if not r.startswith(pade2)) + "\n")
    (out / "runs" / f"{pade2}.mcap").unlink()  # flown again, against the stored baseline
    log = out / "runs" / f"{baseline}.mcap"
    log.write_bytes(with_chunk(log.read_bytes(), 0, zstd_bomb, 3 * GIB))
    res = bounded_pitl(*sweep, "--out", out, "--resume", "--predict", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert f"baseline log {baseline}.mcap unreadable" in (out / "summary.csv").read_text()
    assert f"{log}: refused: chunk 1 (at byte" in (out / "min_order.csv").read_text()


DEEP = b"[" * 200_000


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    "attachment, content, shown",
    [
        ("spec.json", DEEP, "its attachment 'spec.json' is not JSON: JSON nested 200000 deep"),
        ("metrics.json", DEEP, "its attachment 'metrics.json' is not JSON: JSON nested 200000 deep"),
        (
            "spec.json",
            b'{"name": "\xff\xfe"}',
            "its attachment 'spec.json' is not JSON: not JSON (not UTF-8 text at byte 10",
        ),
        (
            "spec.json",
            b" " * (MAX_JSON_BYTES + 1),
            f"its attachment 'spec.json' holds {MAX_JSON_BYTES + 1} bytes (at most {MAX_JSON_BYTES} read)",
        ),
    ],
    ids=["deep spec", "deep metrics", "not UTF-8", "huge"],
)
@pytest.mark.parametrize("command", ["review", "identify"])
def test_a_hostile_json_attachment_is_one_line(
    real_log, attachment, content, shown, command, tmp_path, one_line_exit_2
):
    path = tmp_path / "hostile.mcap"
    path.write_bytes(with_attachment(real_log, attachment, content))
    args = ("-o", "r.rrd") if command == "review" else ("--no-plots", "--out", "id")
    one_line_exit_2(bounded_pitl(command, path, *args, cwd=tmp_path), f"{path}: log damaged ({shown}")


@pytest.mark.jsbsim
@pytest.mark.parametrize(
    "opcode, field, shown",
    [
        (ATTACHMENT, 16, "a pitl log damaged (a damaged attachment record"),  # the name's u32 length
        (METADATA, 0, "a pitl log damaged (a damaged metadata record"),  # the name's u32 length
        (SCHEMA, 2, "a pitl log damaged (a damaged schema record"),  # the schema name's u32 length
    ],
    ids=["attachment", "metadata", "schema"],
)
@pytest.mark.parametrize("value", [2**31, 2**32 - 1])
def test_a_length_field_that_lies_inside_a_record_is_one_line(
    real_log, opcode, field, shown, value, tmp_path, one_line_exit_2
):
    path = tmp_path / "lying.mcap"
    path.write_bytes(lie_in_record(real_log, opcode, field, value))
    one_line_exit_2(bounded_pitl("review", path, "-o", "r.rrd", cwd=tmp_path), str(path), shown)


@pytest.mark.jsbsim
def test_a_footer_pointing_outside_the_file_is_not_followed(real_log, pitch_step_logs, tmp_path):
    # pitl reads a log from its start, record by record: the summary offsets are never followed
    op, at, n = records(real_log)[-1]
    assert op == FOOTER
    footer = encode_record(Footer(summary_start=2**63, summary_offset_start=2**63 + 1, summary_crc=1))
    path = tmp_path / "footer.mcap"
    path.write_bytes(real_log[:at] + footer + real_log[at + n :])
    log, honest = load_run(path), load_run(pitch_step_logs / "pitch_step_c172p_exact.mcap")
    assert log.complete and log.signals["time"].tobytes() == honest.signals["time"].tobytes()
    res = bounded_pitl("review", path, "-o", "r.rrd", cwd=tmp_path)
    assert res.returncode == 0 and "footer: completed" in res.stdout, res.stderr


def test_the_chunk_bound_is_the_writers_one_chunk_per_second_at_the_top_rate():
    from scenarios import RATE_RANGE_HZ
    from sim.engine.plan import FLUSH_EVERY_S

    assert MAX_CHUNK_ROWS == round(FLUSH_EVERY_S * RATE_RANGE_HZ[1])


@pytest.mark.jsbsim
def test_an_honest_chunk_at_the_top_rate_is_within_the_bound(tmp_path):
    from sim.engine.spec import RunSpec
    from sim.logs.recorder import run_logged

    spec = RunSpec.from_scenario("pitch_step", delay="pade:8", overrides=["rate_hz=1000"], duration=1.5)
    path = run_logged(spec, tmp_path).log_path
    data, rows = path.read_bytes(), row_bytes_of(path)
    sizes = [(chunk_fields(data, at)[2], len(chunk_fields(data, at)[3])) for at, _ in chunks(data)]
    assert sizes[0][0] >= MAX_CHUNK_ROWS * (rows - POSE_RECORD_BYTES)  # a full chunk: 1000 rows
    assert all(size <= max_chunk_bytes(rows, compressed) for size, compressed in sizes)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_run(path).signals["time"].size == 1501


@pytest.mark.jsbsim
@pytest.mark.parametrize("flush_every_s", [0.25, 3.0])
def test_pitl_reads_every_log_it_writes_whatever_the_flush(tmp_path, flush_every_s):
    """A flush longer than the engine's second at 1000 Hz gives blocks of more rows than a chunk
    may hold: the recorder cuts them, so its own reader never refuses them (it did at 3 s)."""
    from sim.engine.run import run
    from sim.engine.spec import RunSpec
    from sim.logs.recorder import McapRecorder

    spec = RunSpec.from_scenario("pitch_step", duration=4.0, overrides=["rate_hz=1000"])
    path = tmp_path / "long_flush.mcap"
    result = run(spec, None, McapRecorder(path), flush_every_s=flush_every_s)
    log = load_run(path)
    assert log.complete and log.signals["time"].size == result.signals["time"].size
    for name, values in result.signals.items():
        np.testing.assert_array_equal(log.signals[name], values, err_msg=name)
    data, rows = path.read_bytes(), row_bytes_of(path)
    declared = [chunk_fields(data, at)[2] for at, _ in chunks(data)]
    per_flush = round(flush_every_s * 1000)
    expected = -(-4001 // per_flush) if per_flush <= MAX_CHUNK_ROWS else -(-4001 // MAX_CHUNK_ROWS)
    assert len(declared) >= expected and max(declared) <= MAX_CHUNK_ROWS * rows
