"""Fast sequential reading of MCAP records, for pitl's wide fixed-layout messages.

mcap's ``StreamReader`` parses every message record in Python (~4 µs each: ~0.2 s for a
two-minute run). Here the records outside chunks are parsed by ``mcap.records``, and a
chunk's message records are split with numpy: a run of records that all have one known
size and channel (pitl's signal messages) is checked and sliced in one go, anything else
record by record. Chunk CRCs are checked.

A log is a file from outside: what it claims about itself is checked before it is believed
(:class:`RecordLimits`). A record longer than any pitl writes, or a chunk that declares more
bytes than any honest pitl chunk holds (:func:`max_chunk_bytes`), is refused as
:class:`RefusedRecord` before anything is decompressed, and a chunk is decompressed into a
buffer no larger than the size it declares: memory and time are bounded by the file, not by
what it claims.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from io import BytesIO
from typing import IO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Footer, Header, Metadata, Schema

from pilots.errors import LogError
from sim.logs.encoding import MAX_CHUNK_ROWS

_HEAD = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
_MESSAGE_HEAD = 31  # opcode, length, channel, sequence, log time, publish time
_MESSAGE_START = struct.Struct("<BQH")  # opcode, length and (for a message) channel
_MESSAGE = int(Opcode.MESSAGE)
_PARSED = {
    Opcode.HEADER: Header,
    Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel,
    Opcode.METADATA: Metadata,
    Opcode.ATTACHMENT: Attachment,
    Opcode.FOOTER: Footer,
}


POSE_RECORD_BYTES = 31 + 105
"""Largest pose record: the 31-byte message head and a ``foxglove.FrameTransform`` of at most
105 bytes (``sim.logs.encoding.encode_pose``). A chunk holds at most one per row."""

MIN_ROW_COMPRESSED_BYTES = 4
"""Fewest compressed bytes a chunk of pitl rows takes per row. Every row changes its sequence
number, two timestamps and its time column; pitl's writer (zstd level -10) needs 32 to 67 bytes
a row even when every other signal is constant, and zstd level 22 still 8.7 (3 to 6000
columns, 1000 rows, measured). Half of that is a bound no honest log reaches, and it caps the
decompressed size of a whole log at ``file size × row bytes / 4``."""

MAX_RECORD_BYTES = 64 * 2**20
"""Longest record read (64 MiB), chunks included. pitl's largest records are a chunk (about
1 MB for 60 columns, :func:`max_chunk_bytes`) and a JSON attachment (at most
``scenarios.user_files.MAX_JSON_BYTES``, 10 MB): 64 MiB is a chunk of 1000 rows of 7000
signals. No decompressed chunk is larger either."""

UNKNOWN_ROW_BYTES = 65_536
"""The row size assumed for a chunk read before its log's columns are known (pitl writes the
columns first, so only a direct call of :func:`chunk_records` meets one): a row of ~7000
signals, wider than any pitl run logs (a Padé-500 run logs ~560)."""


@dataclass
class RecordLimits:
    """What the records of one log may claim, tightened as the log's own records come.

    Attributes
    ----------
    row_bytes : int
        Largest row a chunk may hold, bytes: the log's signal record plus one pose record
        (:data:`POSE_RECORD_BYTES`), once its ``pitl.units`` metadata gave the columns;
        :data:`UNKNOWN_ROW_BYTES` until then.
    """

    row_bytes: int = UNKNOWN_ROW_BYTES


def max_chunk_bytes(row_bytes: int, compressed_bytes: int) -> int:
    """Most uncompressed bytes an honest pitl chunk holds, given its row size and compressed size.

    At most :data:`MAX_CHUNK_ROWS` rows, and at most one per :data:`MIN_ROW_COMPRESSED_BYTES`
    compressed bytes (at least one row), each at most ``row_bytes``; never more than
    :data:`MAX_RECORD_BYTES`.

    Parameters
    ----------
    row_bytes : int
        Largest row, bytes (:attr:`RecordLimits.row_bytes`).
    compressed_bytes : int
        Size of the chunk's compressed records, bytes.
    """
    rows = min(MAX_CHUNK_ROWS, max(1, compressed_bytes // MIN_ROW_COMPRESSED_BYTES))
    return min(rows * row_bytes, MAX_RECORD_BYTES)


class TruncatedRecord(Exception):
    """The stream ends inside a record (a killed writer)."""


class RefusedRecord(LogError):
    """A record no honest pitl log holds (a length or a size beyond any pitl writes).

    Not damage that a killed writer leaves: the whole log is refused, not read up to it.
    """


def iter_records(stream: IO[bytes], limits: RecordLimits | None = None) -> Iterator[tuple[int, object]]:
    """Top-level records after the magic: ``(opcode, record)``.

    Headers, schemas, channels, metadata, attachments and the footer come as
    ``mcap.records`` objects, a chunk as its decompressed records (bytes); other
    records (indexes, statistics, ...) are skipped. Stops after the footer, or at the
    end of the stream if it ends between records.

    Parameters
    ----------
    stream : binary file
        Positioned after the magic.
    limits : RecordLimits, optional
        What a chunk may declare (read at each chunk: the caller tightens it as the log's
        columns become known). Default: :class:`RecordLimits` ().

    Raises
    ------
    TruncatedRecord
        The stream ends inside a record.
    RefusedRecord
        A record longer than :data:`MAX_RECORD_BYTES`, or a chunk declaring more than
        :func:`max_chunk_bytes` (named by its number and offset).
    LogError
        A record does not parse (its fields run past its end, a string is not UTF-8), or a
        chunk does not decompress, fails its CRC or uses an unknown compression.
    """
    limits = limits or RecordLimits()
    chunks = 0
    try:
        end = os.fstat(stream.fileno()).st_size
    except (AttributeError, OSError, io.UnsupportedOperation):  # not a file: BytesIO, pipe
        end = None
    while True:
        head = stream.read(_HEAD.size)
        if not head:
            return
        if len(head) < _HEAD.size:
            raise TruncatedRecord("the file ends inside a record header")
        opcode, length = _HEAD.unpack(head)
        at = stream.tell() - _HEAD.size
        if end is not None and stream.tell() + length > end:  # never read a damaged length
            raise TruncatedRecord(f"the file ends inside a record (opcode {opcode:#x})")
        if length > MAX_RECORD_BYTES:  # in the file, yet longer than any record pitl writes
            raise RefusedRecord(
                f"a record (opcode {opcode:#x}) at byte {at} claims {length} bytes; "
                f"pitl writes none longer than {MAX_RECORD_BYTES}"
            )
        body = stream.read(length)
        if len(body) < length:
            raise TruncatedRecord(f"the file ends inside a record (opcode {opcode:#x})")
        if opcode == Opcode.CHUNK:
            chunks += 1
            try:
                records = chunk_records(body, limits.row_bytes)
            except RefusedRecord as exc:
                raise RefusedRecord(f"chunk {chunks} (at byte {at}) {exc}") from None
            yield opcode, records
        elif opcode in _PARSED:
            yield opcode, _parsed_record(opcode, body)
            if opcode == Opcode.FOOTER:
                return


def _parsed_record(opcode: int, body: bytes) -> object:
    """The ``mcap.records`` object of a header, schema, channel, metadata, attachment or footer.

    Raises
    ------
    LogError
        The body does not parse: a field runs past its end or a string is not UTF-8.
    """
    try:
        return _PARSED[opcode].read(ReadDataStream(BytesIO(body)))
    except (EndOfFile, struct.error, UnicodeDecodeError) as exc:
        raise LogError(
            f"a damaged {Opcode(opcode).name.lower()} record ({str(exc) or type(exc).__name__})"
        ) from None


def chunk_records(body: bytes, row_bytes: int = UNKNOWN_ROW_BYTES) -> bytes:
    """The decompressed, CRC-checked records of a chunk record's body.

    The size the chunk's header declares is checked against :func:`max_chunk_bytes` before
    anything is decompressed, and the records are decompressed into at most that many bytes.

    Parameters
    ----------
    body : bytes
        The chunk record after its opcode and length.
    row_bytes : int, optional
        Largest row of the log (:attr:`RecordLimits.row_bytes`).

    Raises
    ------
    RefusedRecord
        The chunk declares more bytes than an honest pitl chunk of that compressed size holds.
    LogError
        The chunk's fields run past its end, its compression is unknown, its records do
        not decompress to the size its header gives, or their CRC does not match.
    """
    try:
        _, _, size, crc, name_length = _CHUNK_HEAD.unpack_from(body)
        at = _CHUNK_HEAD.size
        compression = body[at : at + name_length].decode()
        at += name_length
        (data_length,) = struct.unpack_from("<Q", body, at)
    except (struct.error, UnicodeDecodeError) as exc:
        raise LogError(f"a damaged chunk header ({exc})") from None
    data = body[at + 8 : at + 8 + data_length]
    limit = max_chunk_bytes(row_bytes, len(data))
    if size > limit:
        rows = limit // row_bytes
        per = "" if rows >= MAX_CHUNK_ROWS else f", one per {MIN_ROW_COMPRESSED_BYTES} compressed bytes"
        raise RefusedRecord(
            f"declares {size} bytes uncompressed from {len(data)} compressed; an honest pitl chunk "
            f"holds at most {limit} ({rows} rows of at most {row_bytes} bytes{per})"
        )
    if compression == "zstd":
        data = _zstd_decompressed(data, size)
    elif compression == "lz4":
        data = _lz4_decompressed(data, size)
    elif compression:
        raise LogError(f"unknown chunk compression {compression!r}")
    if len(data) != size:
        raise LogError(f"chunk holds {len(data)} bytes, its header says {size}")
    if crc and zlib.crc32(data) != crc:
        raise LogError("chunk CRC mismatch")
    return data


def _zstd_decompressed(data: bytes, size: int) -> bytes:
    """At most ``size`` bytes out of a zstd frame.

    zstandard's ``decompress`` allocates what the frame header declares, whatever its limit:
    a frame declaring another size than its chunk is refused unread, and a frame declaring
    none (pitl's writer always declares it) is read in bounded pieces, refused once it gives
    more than ``size`` bytes.
    """
    import zstandard

    try:
        framed = zstandard.frame_content_size(data)
    except zstandard.ZstdError:  # no frame header: decompress() below raises, naming why
        framed = size
    if framed not in (-1, size):
        raise RefusedRecord(f"holds a zstd frame declaring {framed} bytes; its header says {size}")
    try:
        if framed == size:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        with zstandard.ZstdDecompressor().stream_reader(data) as reader:
            out = _read_at_most(reader, size + 1)
    except zstandard.ZstdError as exc:  # a corrupt or cut frame
        raise LogError(f"chunk does not decompress ({exc})") from exc
    if len(out) > size:
        raise RefusedRecord(f"decompresses to more than the {size} bytes its header says")
    return out


def _read_at_most(reader: IO[bytes], limit: int, piece: int = 1 << 20) -> bytes:
    """Up to ``limit`` bytes of a decompressing reader, read ``piece`` bytes at a time."""
    parts, got = [], 0
    while got < limit:
        part = reader.read(min(piece, limit - got))
        if not part:
            break
        parts.append(part)
        got += len(part)
    return b"".join(parts)


def _lz4_decompressed(data: bytes, size: int) -> bytes:
    """At most ``size`` bytes out of an lz4 frame; a frame holding more is refused."""
    import lz4.frame

    decompressor = lz4.frame.LZ4FrameDecompressor()
    try:
        out = bytes(decompressor.decompress(data, max_length=size))
    except RuntimeError as exc:  # lz4's error for a corrupt or cut frame
        raise LogError(f"chunk does not decompress ({exc})") from exc
    if len(out) == size and not decompressor.eof:
        raise RefusedRecord(f"decompresses to more than the {size} bytes its header says")
    return out


def split_messages(data: bytes, channel: int | None, size: int | None) -> Iterator[tuple[int, bytes, int]]:
    """The message records of a chunk: ``(channel id, payloads, count)``.

    Runs of ``count`` consecutive records on ``channel`` whose record size is ``size``
    come as one block of ``count`` payloads of ``size - 31`` bytes each; every other
    message comes alone (count 1). Non-message records are skipped.
    """
    pos, end = 0, len(data)
    layout = wanted = None
    if channel is not None and size:
        layout = np.dtype(
            {
                "names": ["op", "len", "ch"],
                "formats": ["u1", "<u8", "<u2"],
                "offsets": [0, 1, 9],
                "itemsize": size,
            }
        )
        wanted = (_MESSAGE, size - 9, channel)
    while pos < end:
        opcode, length, ch = _MESSAGE_START.unpack_from(data, pos) if end - pos >= 11 else (0, end, 0)
        if (opcode, length, ch) == wanted and end - pos >= size:  # a run of fixed-size records
            view = np.frombuffer(data, layout, count=(end - pos) // size, offset=pos)
            ok = (view["op"] == _MESSAGE) & (view["len"] == size - 9) & (view["ch"] == channel)
            count = len(ok) if ok.all() else int(np.argmin(ok))
            block = np.frombuffer(data, np.uint8, count * size, pos).reshape(count, size)
            yield channel, block[:, _MESSAGE_HEAD:].tobytes(), count
            pos += count * size
            continue
        if opcode == _MESSAGE:
            yield ch, data[pos + _MESSAGE_HEAD : pos + 9 + length], 1
        pos += 9 + length
