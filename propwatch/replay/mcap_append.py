"""Copy an MCAP file with extra channels added, without decoding or re-chunking its messages.

The source's bytes up to its DataEnd record are copied verbatim (so every offset in its
summary stays valid), then the new schemas, channels, one chunk of the new messages and the
new metadata records follow, then a fresh summary section holding the old and the new index
records. Built with :mod:`propwatch.mcap_writer` because copying through ``mcap``'s reader and writer
takes one Python call per message; here the copied part is one block copy. Output is checked
with ``mcap``'s reader in the tests.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (
    Channel,
    Message,
    Schema,
    Statistics,
)

from propwatch.errors import CorruptFileError
from propwatch.mcap_writer import MAGIC, McapBuilder, record_bytes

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


def _data_end_offset(path: Path, f: BinaryIO) -> int:
    """Where the source's DataEnd record starts (just before its summary section)."""
    f.seek(-(len(MAGIC) + _FOOTER_LEN), 2)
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
    out_tail = McapBuilder(offset=end)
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
        out_tail.add(schemas[sid])
        out_tail.add(chans[cid])

    chunk_indexes = list(summary.chunk_indexes)
    stamps = [t for c in channels for t, _ in c.messages]
    if stamps:
        data = bytearray()
        index = []
        for cid, c in zip(new_ids, channels):
            if not c.messages:
                continue
            at = []
            for seq, (t, payload) in enumerate(c.messages):
                at.append(len(data))
                data += record_bytes(Message(channel_id=cid, log_time=t, data=payload, publish_time=t, sequence=seq))
            index.append((cid, np.array([t for t, _ in c.messages], dtype=np.uint64), np.array(at, dtype=np.uint64)))
        chunk_indexes.append(out_tail.add_chunk(bytes(data), index))

    metadata_indexes = list(summary.metadata_indexes)
    for name, values in metadata.items():
        metadata_indexes.append(out_tail.add_metadata(name, values))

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
    out_tail.end(
        list(schemas.values()), list(chans.values()), stats, chunk_indexes, metadata_indexes,
        list(summary.attachment_indexes),
    )
    out.write(bytes(out_tail.buf))
