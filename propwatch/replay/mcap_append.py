"""Copy an MCAP file with extra channels added, without decoding or re-chunking its messages.

The source's bytes up to its DataEnd record are copied verbatim (so every offset in its
summary stays valid), then the new schemas, channels, one chunk of the new messages and the
new metadata records follow, then a fresh summary section holding the old and the new index
records. Hand-written on ``mcap.records`` because copying through ``mcap``'s reader and writer
takes one Python call per message: about 50 s for a 1-hour flight file (270 MB), against about
2 s here (measured with ``propwatch replay --mcap-out``). Output is checked with ``mcap``'s reader in the tests.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from propwatch.errors import CorruptFileError

_MAGIC = b"\x89MCAP0\r\n"
_MAGIC_LEN = len(_MAGIC)
_FOOTER_LEN = 29  # opcode 1 + length 8 + summary start 8 + summary offset start 8 + crc 4
_DATA_END_LEN = 13  # opcode 1 + length 8 + crc 4


@dataclass
class NewChannel:
    """A channel to add: its topic, ROS 2 schema and messages ``(log_time_ns, cdr_bytes)``."""

    topic: str
    schema_name: str
    schema_text: str
    message_encoding: str = "cdr"
    schema_encoding: str = "ros2msg"
    messages: list[tuple[int, bytes]] = field(default_factory=list)


def _bytes(record: Any) -> bytes:
    b = RecordBuilder()
    record.write(b)
    return b.end()


def _data_end_offset(path: Path, f: BinaryIO) -> int:
    """Where the source's DataEnd record starts (just before its summary section)."""
    f.seek(-(_MAGIC_LEN + _FOOTER_LEN), 2)
    footer = f.read(_FOOTER_LEN)
    if len(footer) != _FOOTER_LEN or footer[0] != Opcode.FOOTER:
        raise CorruptFileError(f"{path}: no MCAP footer; cannot copy it")
    (summary_start,) = struct.unpack_from("<Q", footer, 9)
    if summary_start < _DATA_END_LEN:
        raise CorruptFileError(f"{path} has no MCAP summary section; cannot copy it")
    f.seek(summary_start - _DATA_END_LEN)
    data_end = f.read(_DATA_END_LEN)
    if data_end[0] != Opcode.DATA_END or struct.unpack_from("<Q", data_end, 1)[0] != 4:
        raise CorruptFileError(f"{path}: no DataEnd record before the summary; cannot copy it")
    return summary_start - _DATA_END_LEN


def append_channels(
    source: Path, out: BinaryIO, channels: Sequence[NewChannel], metadata: dict[str, dict[str, str]]
) -> None:
    """Write ``source`` plus ``channels`` and ``metadata`` records to ``out``."""
    with source.open("rb") as f:
        try:
            summary = make_reader(f).get_summary()
        except McapError as exc:
            raise CorruptFileError(f"{source} is a corrupt MCAP file: {exc}") from exc
        if summary is None or summary.statistics is None:
            raise CorruptFileError(f"{source} has no MCAP summary with statistics; cannot copy it")
        end = _data_end_offset(source, f)
        f.seek(0)
        pos = 0
        while pos < end:  # the data section, byte for byte
            n = min(1 << 22, end - pos)
            out.write(f.read(n))
            pos += n
    buf = bytearray()

    def put(record: Any) -> int:
        at = end + len(buf)
        buf.extend(_bytes(record))
        return at

    schemas = dict(summary.schemas)
    chans = dict(summary.channels)
    counts = dict(summary.statistics.channel_message_counts)
    new_ids: list[int] = []
    for c in channels:
        sid = max(schemas, default=0) + 1
        schemas[sid] = Schema(id=sid, name=c.schema_name, encoding=c.schema_encoding, data=c.schema_text.encode())
        cid = max(chans, default=0) + 1
        chans[cid] = Channel(id=cid, topic=c.topic, message_encoding=c.message_encoding, schema_id=sid, metadata={})
        counts[cid] = len(c.messages)
        new_ids.append(cid)
        put(schemas[sid])
        put(chans[cid])

    chunk_indexes = list(summary.chunk_indexes)
    stamps = [t for c in channels for t, _ in c.messages]
    if stamps:
        data = bytearray()
        index: dict[int, list[tuple[int, int]]] = {}
        for cid, c in zip(new_ids, channels):
            for seq, (t, payload) in enumerate(c.messages):
                index.setdefault(cid, []).append((t, len(data)))
                data.extend(_bytes(Message(channel_id=cid, log_time=t, data=payload, publish_time=t, sequence=seq)))
        chunk = Chunk(
            compression="zstd",
            data=zstandard.ZstdCompressor(level=3).compress(bytes(data)),
            message_start_time=min(stamps),
            message_end_time=max(stamps),
            uncompressed_crc=zlib.crc32(data),
            uncompressed_size=len(data),
        )
        chunk_start = put(chunk)
        chunk_length = end + len(buf) - chunk_start
        offsets = {cid: put(MessageIndex(channel_id=cid, records=recs)) for cid, recs in index.items()}
        chunk_indexes.append(
            ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time,
                chunk_start_offset=chunk_start,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=end + len(buf) - chunk_start - chunk_length,
                compression="zstd",
                compressed_size=len(chunk.data),
                uncompressed_size=len(data),
            )
        )

    metadata_indexes = list(summary.metadata_indexes)
    for name, values in metadata.items():
        at = put(Metadata(name=name, metadata=values))
        metadata_indexes.append(MetadataIndex(offset=at, length=end + len(buf) - at, name=name))
    put(DataEnd(data_section_crc=0))  # 0: not computed (the copied part is not re-read)

    old = summary.statistics
    stats = Statistics(
        message_count=old.message_count + len(stamps),
        schema_count=len(schemas),
        channel_count=len(chans),
        attachment_count=old.attachment_count,
        metadata_count=old.metadata_count + len(metadata),
        chunk_count=len(chunk_indexes),
        message_start_time=min([old.message_start_time, *stamps]) if old.message_count else min(stamps, default=0),
        message_end_time=max([old.message_end_time, *stamps]),
        channel_message_counts=counts,
    )
    summary_start = end + len(buf)
    groups: list[tuple[Opcode, list[Any]]] = [
        (Opcode.SCHEMA, list(schemas.values())),
        (Opcode.CHANNEL, list(chans.values())),
        (Opcode.STATISTICS, [stats]),
        (Opcode.CHUNK_INDEX, chunk_indexes),
        (Opcode.ATTACHMENT_INDEX, list(summary.attachment_indexes)),
        (Opcode.METADATA_INDEX, metadata_indexes),
    ]
    offsets_out = []
    for opcode, records in groups:
        if not records:
            continue
        start = end + len(buf)
        for r in records:
            put(r)
        offsets_out.append(SummaryOffset(group_opcode=opcode, group_start=start, group_length=end + len(buf) - start))
    summary_offset_start = end + len(buf)
    for o in offsets_out:
        put(o)
    crc = zlib.crc32(buf[summary_start - end :])
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start), crc)
    put(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc))
    out.write(bytes(buf))
    out.write(_MAGIC)
