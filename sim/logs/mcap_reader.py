"""Fast sequential reading of MCAP records, for pitl's wide fixed-layout messages.

mcap's ``StreamReader`` parses every message record in Python (~4 µs each: ~0.2 s for a
two-minute run). Here the records outside chunks are parsed by ``mcap.records``, and a
chunk's message records are split with numpy: a run of records that all have one known
size and channel (pitl's signal messages) is checked and sliced in one go, anything else
record by record. Chunk CRCs are checked.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Iterator
from io import BytesIO
from typing import IO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Footer, Header, Metadata, Schema

from pilots.errors import LogError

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


class TruncatedRecord(Exception):
    """The stream ends inside a record (a killed writer)."""


def iter_records(stream: IO[bytes]) -> Iterator[tuple[int, object]]:
    """Top-level records after the magic: ``(opcode, record)``.

    Headers, schemas, channels, metadata, attachments and the footer come as
    ``mcap.records`` objects, a chunk as its decompressed records (bytes); other
    records (indexes, statistics, ...) are skipped. Stops after the footer, or at the
    end of the stream if it ends between records.

    Raises
    ------
    TruncatedRecord
        The stream ends inside a record.
    LogError
        A record does not parse (its fields run past its end, a string is not UTF-8), or a
        chunk does not decompress, fails its CRC or uses an unknown compression.
    """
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
        if end is not None and stream.tell() + length > end:  # never read a damaged length
            raise TruncatedRecord(f"the file ends inside a record (opcode {opcode:#x})")
        body = stream.read(length)
        if len(body) < length:
            raise TruncatedRecord(f"the file ends inside a record (opcode {opcode:#x})")
        if opcode == Opcode.CHUNK:
            yield opcode, chunk_records(body)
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


def chunk_records(body: bytes) -> bytes:
    """The decompressed, CRC-checked records of a chunk record's body.

    Raises
    ------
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
    if compression == "zstd":
        data = _zstd_decompressed(data, size)
    elif compression == "lz4":
        data = _lz4_decompressed(data)
    elif compression:
        raise LogError(f"unknown chunk compression {compression!r}")
    if len(data) != size:
        raise LogError(f"chunk holds {len(data)} bytes, its header says {size}")
    if crc and zlib.crc32(data) != crc:
        raise LogError("chunk CRC mismatch")
    return data


def _zstd_decompressed(data: bytes, size: int) -> bytes:
    import zstandard

    try:
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    except zstandard.ZstdError as exc:  # a corrupt or cut frame
        raise LogError(f"chunk does not decompress ({exc})") from exc


def _lz4_decompressed(data: bytes) -> bytes:
    import lz4.frame

    try:
        return bytes(lz4.frame.decompress(data))
    except RuntimeError as exc:  # lz4's error for a corrupt or cut frame
        raise LogError(f"chunk does not decompress ({exc})") from exc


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
