"""Low-level MCAP writing: records into bytes, chunks with their message indexes, the summary.

The flight file writer (:mod:`propwatch.flightfile`) and the replay's copy of a flight file with
results added (:mod:`propwatch.replay.mcap_append`) both build their files here. Hand-written on
``mcap.records`` because ``mcap.writer.Writer`` takes one Python call per message, far too slow
for a flight's hundreds of thousands of messages: messages arrive as ready-made bytes (built
with numpy) and their indexes as arrays. Output is checked against ``mcap``'s reader in the tests.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Metadata,
    MetadataIndex,
    Statistics,
    SummaryOffset,
)

from propwatch.errors import CorruptFileError

MAGIC = b"\x89MCAP0\r\n"
#: Bytes of a Message record before its data: opcode 1 + length 8 + channel 2 + sequence 4 +
#: log time 8 + publish time 8.
MESSAGE_HEADER = 31


def check_ends(path: Path, f: BinaryIO) -> None:
    """Refuse an MCAP file cut short (no end magic), the one way every reader reports it."""
    f.seek(0, 2)
    if f.tell() < 2 * len(MAGIC):
        raise CorruptFileError(f"{path} is a truncated MCAP file ({f.tell()} bytes); was the write interrupted?")
    f.seek(-len(MAGIC), 2)
    if f.read(len(MAGIC)) != MAGIC:
        raise CorruptFileError(f"{path} is a truncated MCAP file (no end magic); was the write interrupted?")
    f.seek(0)


def record_bytes(record: Any) -> bytes:
    b = RecordBuilder()
    record.write(b)
    return b.end()


def message_records(channel_id: int, log_ns: np.ndarray, payload: np.ndarray) -> np.ndarray:
    """MCAP Message records of one channel, one row of bytes per message, from (n,) log times and
    an (n,) array of fixed-size payloads (filled column-wise: far faster than assigning a
    structured dtype with a void field). Publish time = log time; sequence = row number."""
    n, size = log_ns.shape[0], payload.dtype.itemsize
    out = np.empty((n, MESSAGE_HEADER + size), dtype=np.uint8)
    out[:, :11] = np.frombuffer(struct.pack("<BQH", Opcode.MESSAGE, MESSAGE_HEADER - 9 + size, channel_id), np.uint8)
    out[:, 11:15] = np.arange(n, dtype="<u4").view(np.uint8).reshape(n, 4)
    stamps = log_ns.astype("<u8").view(np.uint8).reshape(n, 8)
    out[:, 15:23] = stamps
    out[:, 23:31] = stamps
    out[:, MESSAGE_HEADER:] = payload.view(np.uint8).reshape(n, size)
    return out


def _message_index(channel_id: int, log_ns: np.ndarray, offsets: np.ndarray) -> bytes:
    entries = np.empty((log_ns.shape[0], 2), dtype="<u8")
    entries[:, 0] = log_ns
    entries[:, 1] = offsets
    body = entries.tobytes()
    return struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body)) + body


class McapBuilder:
    """The bytes of an MCAP file (or of its tail, after ``offset`` bytes already written)."""

    def __init__(self, offset: int = 0, zstd_level: int = 3) -> None:
        self.offset = offset
        self.buf = bytearray()
        self._zstd = zstandard.ZstdCompressor(level=zstd_level)

    @property
    def position(self) -> int:
        """The file offset of the next byte."""
        return self.offset + len(self.buf)

    def add(self, record: Any) -> int:
        """Append a record; returns its file offset."""
        at = self.position
        self.buf += record_bytes(record)
        return at

    def add_chunk(self, data: bytes, index: Sequence[tuple[int, np.ndarray, np.ndarray]]) -> ChunkIndex:
        """Append a zstd chunk of message records ``data`` and one message index per channel:
        ``index`` rows are (channel id, log times, offsets of the messages in ``data``)."""
        first = min(int(t.min()) for _, t, _ in index)
        last = max(int(t.max()) for _, t, _ in index)
        chunk = Chunk(
            compression="zstd",
            data=self._zstd.compress(data),
            message_start_time=first,
            message_end_time=last,
            uncompressed_crc=zlib.crc32(data),
            uncompressed_size=len(data),
        )
        start = self.add(chunk)
        length = self.position - start
        index_start = self.position
        offsets = {}
        for cid, log_ns, at in index:
            offsets[cid] = self.position
            self.buf += _message_index(cid, log_ns, at)
        return ChunkIndex(
            message_start_time=first,
            message_end_time=last,
            chunk_start_offset=start,
            chunk_length=length,
            message_index_offsets=offsets,
            message_index_length=self.position - index_start,
            compression="zstd",
            compressed_size=len(chunk.data),
            uncompressed_size=len(data),
        )

    def add_metadata(self, name: str, values: dict[str, str]) -> MetadataIndex:
        at = self.add(Metadata(name=name, metadata=values))
        return MetadataIndex(offset=at, length=self.position - at, name=name)

    def end(
        self,
        schemas: Sequence[Any],
        channels: Sequence[Any],
        statistics: Statistics,
        chunk_indexes: Sequence[ChunkIndex],
        metadata_indexes: Sequence[MetadataIndex],
        attachment_indexes: Sequence[Any] = (),
    ) -> None:
        """Close the data section and append the summary, its offsets, the footer and the magic."""
        self.add(DataEnd(data_section_crc=0))  # 0: not computed; chunks carry their own CRCs
        summary_start = self.position
        groups: list[tuple[Opcode, Sequence[Any]]] = [
            (Opcode.SCHEMA, schemas),
            (Opcode.CHANNEL, channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, attachment_indexes),
            (Opcode.METADATA_INDEX, metadata_indexes),
        ]
        offsets = []
        for opcode, records in groups:
            if not records:
                continue
            start = self.position
            for r in records:
                self.add(r)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=start, group_length=self.position - start))
        summary_offset_start = self.position
        for o in offsets:
            self.add(o)
        crc = zlib.crc32(self.buf[summary_start - self.offset :])
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start), crc)
        self.add(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc))
        self.buf += MAGIC
