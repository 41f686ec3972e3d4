"""A minimal, crash-safe MCAP chunk writer (zstd chunks with message indexes, summary).

Each :meth:`McapFile.chunk` call writes one compressed chunk and its message indexes and
flushes them, so a killed writer leaves every complete chunk readable.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

from sim.logs.encoding import CHUNK_HEAD, INDEX_HEAD

ZSTD_LEVEL = -10
"""A fast zstd level: compression ~2× faster than level -1 for ~35 % bigger chunks (the
wide protobuf rows still shrink ~1.7×); logging cost matters more than file size here."""


_U32, _RECORD_START, _CHUNK_INDEX_HEAD = struct.Struct("<I"), struct.Struct("<BQ"), struct.Struct("<QQQQI")


def _string(value: str) -> bytes:
    data = value.encode()
    return _U32.pack(len(data)) + data


def encode_record(record) -> bytes:
    """One record's bytes, as ``mcap.data_stream.RecordBuilder`` writes them.

    Metadata and chunk index records (the ones written many times or with many strings)
    are packed here directly, ~10x faster; the others go through ``RecordBuilder``.
    """
    if isinstance(record, Metadata):
        pairs = b"".join([_string(k) + _string(v) for k, v in record.metadata.items()])
        op, body = Opcode.METADATA, _string(record.name) + _U32.pack(len(pairs)) + pairs
    elif isinstance(record, ChunkIndex):
        offsets = b"".join([struct.pack("<HQ", ch, at) for ch, at in record.message_index_offsets.items()])
        op, body = (
            Opcode.CHUNK_INDEX,
            b"".join(
                [
                    _CHUNK_INDEX_HEAD.pack(
                        record.message_start_time,
                        record.message_end_time,
                        record.chunk_start_offset,
                        record.chunk_length,
                        len(offsets),
                    ),
                    offsets,
                    struct.pack("<Q", record.message_index_length),
                    _string(record.compression),
                    struct.pack("<QQ", record.compressed_size, record.uncompressed_size),
                ]
            ),
        )
    else:
        builder = RecordBuilder()
        record.write(builder)
        return builder.end()
    return _RECORD_START.pack(op, len(body)) + body


class McapFile:
    """Minimal chunked MCAP writer; records other than messages come from ``mcap.records``.

    Messages arrive a chunk at a time as ready-made record bytes with, per channel,
    their log times and offsets in the chunk, so the per-message cost is numpy's.
    Schemas and channels are written in the data section (outside chunks) as soon as
    they are registered; every chunk is followed by its message indexes and flushed.
    """

    def __init__(self, stream, library: str, zstd_level: int = ZSTD_LEVEL) -> None:
        self.stream = stream
        self.stats = Statistics(
            message_count=0,
            schema_count=0,
            channel_count=0,
            attachment_count=0,
            metadata_count=0,
            chunk_count=0,
            message_start_time=0,
            message_end_time=0,
            channel_message_counts={},
        )
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self._chunks: list[tuple[int, int, int, int, dict[int, int], int, int, int]] = []
        self.attachment_indexes: list[AttachmentIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self._zstd = zstandard.ZstdCompressor(level=zstd_level)
        stream.write(MCAP0_MAGIC)
        self._record(Header(profile="", library=library))

    def _record(self, record) -> tuple[int, int]:
        data = encode_record(record)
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
        channel = Channel(
            id=len(self.channels) + 1,
            topic=topic,
            message_encoding="protobuf",
            metadata=metadata,
            schema_id=schema_id,
        )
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
        offset, length = self._record(
            Attachment(create_time=0, log_time=0, name=name, media_type=media_type, data=data)
        )
        self.attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                log_time=0,
                create_time=0,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )
        self.stats.attachment_count += 1

    def chunk(self, data: bytes | bytearray, index: dict[int, np.ndarray]) -> None:
        """Write one chunk of message records, its message indexes, and flush.

        ``index`` maps channel id to a (messages, 2) uint64 table of (log time, offset of
        the record in ``data``), in log-time order.
        """
        start = min(int(t[0, 0]) for t in index.values())
        end = max(int(t[-1, 0]) for t in index.values())
        compressed = self._zstd.compress(data)
        offset = self.stream.tell()
        head = CHUNK_HEAD.pack(
            Opcode.CHUNK,
            8 + 8 + 8 + 4 + 4 + 4 + 8 + len(compressed),
            start,
            end,
            len(data),
            zlib.crc32(data),
            4,
            b"zstd",
            len(compressed),
        )
        length = len(head) + len(compressed)
        offsets, parts, pos = {}, [head, compressed], offset + length
        counts = self.stats.channel_message_counts
        for ch, table in index.items():
            nbytes = 16 * len(table)
            part = INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + nbytes, ch, nbytes)
            parts += [part, table.astype("<u8", copy=False).tobytes()]
            offsets[ch] = pos
            pos += len(part) + nbytes
            counts[ch] += len(table)
            self.stats.message_count += len(table)
        self.stream.write(b"".join(parts))
        # the ChunkIndex records are built at finish (a dataclass per chunk costs ~10 µs)
        self._chunks.append(
            (start, end, offset, length, offsets, pos - offset - length, len(compressed), len(data))
        )
        st = self.stats
        st.message_start_time = start if st.chunk_count == 0 else min(start, st.message_start_time)
        st.message_end_time = max(end, st.message_end_time)
        st.chunk_count += 1
        self.stream.flush()

    @property
    def chunk_indexes(self) -> list[ChunkIndex]:
        """The chunk index records of the chunks written so far."""
        return [
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=offset,
                chunk_length=length,
                message_index_offsets=offsets,
                message_index_length=index_length,
                compression="zstd",
                compressed_size=compressed,
                uncompressed_size=uncompressed,
            )
            for start, end, offset, length, offsets, index_length, compressed, uncompressed in self._chunks
        ]

    def finish(self) -> None:
        """Data end, summary (schemas, channels, statistics, indexes), footer, magic."""
        self._record(DataEnd(data_section_crc=0))
        summary_start = self.stream.tell()
        parts, count, offsets = [], 0, []
        groups = [
            (Opcode.SCHEMA, self.schemas),
            (Opcode.CHANNEL, self.channels),
            (Opcode.STATISTICS, [self.stats]),
            (Opcode.CHUNK_INDEX, self.chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, self.attachment_indexes),
            (Opcode.METADATA_INDEX, self.metadata_indexes),
        ]
        for opcode, records in groups:
            if not records:
                continue
            group = b"".join([encode_record(record) for record in records])
            parts.append(group)
            offsets.append(
                SummaryOffset(group_opcode=opcode, group_start=summary_start + count, group_length=len(group))
            )
            count += len(group)
        summary_offset_start = summary_start + count
        summary = b"".join(parts + [encode_record(record) for record in offsets])
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start), zlib.crc32(summary)
        )
        self.stream.write(summary)
        self._record(
            Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc)
        )
        self.stream.write(MCAP0_MAGIC)
        self.stream.flush()
