"""The MCAP flight format: one file per flight that Foxglove, PlotJuggler and Rerun open as is.

Profile ``ros2``, schema encoding ``ros2msg``, message encoding ``cdr``, zstd chunks.

=====================  ===========================================  =========================
topic                  type                                         Flight stream
=====================  ===========================================  =========================
``/imu``               ``sensor_msgs/msg/Imu``                      acc + gyro (same stamps)
``/imu/accel``         ``sensor_msgs/msg/Imu`` (gyro cov[0] = -1)   acc, when stamps differ
``/imu/gyro``          ``sensor_msgs/msg/Imu`` (acc cov[0] = -1)    gyro, when stamps differ
``/torque_setpoint``   ``geometry_msgs/msg/Vector3Stamped``         torque (roll, pitch, yaw)
``/thrust_setpoint``   ``propwatch_msgs/msg/ThrustSetpoint``        thrust
``/motors``            ``propwatch_msgs/msg/MotorOutputs``          motors
``/attitude``          ``geometry_msgs/msg/QuaternionStamped``      attitude
=====================  ===========================================  =========================

IMU orientation covariance[0] is -1 (no attitude in the IMU message). Vectors are in the FRD
body frame (``frame_id`` ``base_link_frd``), unlike ROS's FLU ``base_link``. One metadata
record ``propwatch`` holds the format version, vehicle, label, source, warnings and the
topic -> stream map.

The file is written in blocks of ``BLOCK_S`` seconds, one chunk per block holding a run of
messages per channel; the reader decodes a chunk's runs in bulk with numpy (see
:mod:`propwatch.cdr`) and :func:`iter_blocks` streams a flight block by block in time order with
bounded memory. The writer is hand-written on ``mcap.records`` because ``mcap.writer.Writer``
takes one Python call per message, which is far too slow for the write target (0.5 s for a
10-minute flight); files are checked against ``mcap``'s reader and ``mcap_ros2``'s decoder.
"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    Header,
    Schema,
    Statistics,
)

from propwatch import __version__
from propwatch.atomic import atomic_write
from propwatch.cdr import SCHEMAS, Layout, layout, new_messages
from propwatch.errors import CorruptFileError, InvalidValueError, UnsupportedFormatError
from propwatch.flight import Flight, Source, Stream
from propwatch.hops import with_ground_intervals
from propwatch.labels import DamageLabel
from propwatch.mcap_writer import MAGIC, MESSAGE_HEADER, McapBuilder, check_ends, message_records
from propwatch.paths import check_input
from propwatch.vehicle import Vehicle

FORMAT_VERSION = 1
METADATA_NAME = "propwatch"
BLOCK_S = 10.0
_ZSTD_LEVEL = 1


@dataclass(frozen=True)
class _ChannelSpec:
    topic: str
    schema: str
    streams: tuple[str, ...]


@dataclass(frozen=True)
class FlightHeader:
    """Everything in a flight file but the samples."""

    vehicle: Vehicle
    label: DamageLabel | None
    source: Source
    warnings: tuple[str, ...]
    metadata: dict[str, Any]
    start_time: float
    streams: tuple[str, ...]
    t_start: float
    t_end: float
    message_counts: dict[str, int]  # topic -> messages

    def flight(self, streams: dict[str, Stream]) -> Flight:
        """A Flight of ``streams`` (all of the file's or one block's) with this header's metadata."""
        return Flight(
            **streams,
            start_time=self.start_time,
            vehicle=self.vehicle,
            label=self.label,
            source=self.source,
            warnings=self.warnings,
            metadata=self.metadata,
        )


# ---- writing ------------------------------------------------------------------------------


def _channel_specs(flight: Flight) -> list[_ChannelSpec]:
    specs = []
    if flight.acc is not None and flight.gyro is not None and np.array_equal(flight.acc.t, flight.gyro.t):
        specs.append(_ChannelSpec("/imu", "sensor_msgs/msg/Imu", ("acc", "gyro")))
    else:  # a log without an IMU has neither channel
        if flight.acc is not None:
            specs.append(_ChannelSpec("/imu/accel", "sensor_msgs/msg/Imu", ("acc",)))
        if flight.gyro is not None:
            specs.append(_ChannelSpec("/imu/gyro", "sensor_msgs/msg/Imu", ("gyro",)))
    optional = {
        "torque": ("/torque_setpoint", "geometry_msgs/msg/Vector3Stamped"),
        "thrust": ("/thrust_setpoint", "propwatch_msgs/msg/ThrustSetpoint"),
        "motors": ("/motors", "propwatch_msgs/msg/MotorOutputs"),
        "attitude": ("/attitude", "geometry_msgs/msg/QuaternionStamped"),
    }
    for name, (topic, schema) in optional.items():
        if getattr(flight, name) is not None:
            specs.append(_ChannelSpec(topic, schema, (name,)))
    return specs


def _payloads(flight: Flight, spec: _ChannelSpec, lay: Layout, log_ns: np.ndarray) -> np.ndarray:
    """The channel's messages as a structured array in ``lay``."""
    msgs = new_messages(lay, log_ns)
    if spec.schema == "sensor_msgs/msg/Imu":
        msgs["orientation"][:, 3] = 1.0
        msgs["orientation_cov"][:, 0] = -1.0
        if "acc" in spec.streams:
            msgs["acc"] = flight.acc.values
        else:
            msgs["acc_cov"][:, 0] = -1.0
        if "gyro" in spec.streams:
            msgs["gyro"] = flight.gyro.values
        else:
            msgs["gyro_cov"][:, 0] = -1.0
    elif spec.schema == "geometry_msgs/msg/Vector3Stamped":
        msgs["vector"] = flight.torque.values
    elif spec.schema == "propwatch_msgs/msg/ThrustSetpoint":
        msgs["thrust"] = flight.thrust.values[:, 0]
    elif spec.schema == "propwatch_msgs/msg/MotorOutputs":
        msgs["count"] = flight.vehicle.n_rotors
        msgs["outputs"] = flight.motors.values
    else:  # QuaternionStamped: ROS order x, y, z, w; Flight keeps w, x, y, z
        msgs["quaternion"] = flight.attitude.values[:, [1, 2, 3, 0]]
    return msgs


def _metadata(flight: Flight, specs: list[_ChannelSpec], t0_ns: int) -> dict[str, str]:
    return {
        "format_version": str(FORMAT_VERSION),
        "writer": f"propwatch {__version__}",
        "vehicle": json.dumps(flight.vehicle.to_dict()),
        "label": json.dumps(flight.label.to_dict() if flight.label is not None else None),
        "source": json.dumps(flight.source.to_dict()),
        "warnings": json.dumps(list(flight.warnings)),
        "metadata": json.dumps(flight.metadata, default=str),
        "start_time": repr(float(flight.start_time)),
        "t0_ns": str(t0_ns),
        "channels": json.dumps({s.topic: list(s.streams) for s in specs}),
    }


def write_flight(flight: Flight, path: str | Path) -> Path:
    """Write ``flight`` to ``path`` (an .mcap file); atomic: a failed write leaves nothing."""
    path = Path(path)
    if path.is_dir():
        raise InvalidValueError(f"output {path} is a folder; give a file name ending in .mcap")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as f:
        write_flight_to(flight, f)
    return path


def write_flight_to(flight: Flight, f: BinaryIO) -> None:
    """Write ``flight`` as a flight file to the open binary file ``f`` (with its ground intervals
    in its metadata, found on the whole flight, so a replay streamed from the file knows them)."""
    flight = with_ground_intervals(flight)
    specs = _channel_specs(flight)
    t_min = min(float(s.t[0]) for s in flight.streams().values())
    start_ns = int(round(flight.start_time * 1e9))
    # Log times are absolute when the start is known; t0_ns maps them back to flight seconds.
    t0_ns = start_ns if start_ns + int(np.floor(t_min * 1e9)) >= 0 else -int(np.floor(t_min * 1e9))

    channels = []  # (id, spec, t, log_ns, records)
    for cid, spec in enumerate(specs, start=1):
        stream: Stream = getattr(flight, spec.streams[0])
        log_ns = t0_ns + np.round(stream.t * 1e9).astype(np.int64)
        lay = layout(spec.schema, flight.vehicle.n_rotors)
        payload = _payloads(flight, spec, lay, log_ns)
        channels.append((cid, spec, stream.t, log_ns, message_records(cid, log_ns, payload)))

    out = McapBuilder(zstd_level=_ZSTD_LEVEL)
    out.buf += MAGIC
    out.add(Header(profile="ros2", library=f"propwatch {__version__}"))
    schema_records = [
        Schema(id=i, name=name, encoding="ros2msg", data=SCHEMAS[name].encode())
        for i, name in enumerate(sorted({s.schema for s in specs}), start=1)
    ]
    schema_id = {s.name: s.id for s in schema_records}
    channel_records = [
        Channel(id=cid, topic=spec.topic, message_encoding="cdr", schema_id=schema_id[spec.schema], metadata={})
        for cid, spec, *_ in channels
    ]
    for r in (*schema_records, *channel_records):
        out.add(r)

    chunk_indexes = []
    counts = {cid: 0 for cid, *_ in channels}
    n_blocks = max(1, int(np.ceil((flight.t_end - t_min + 1e-9) / BLOCK_S)))
    edges = t_min + BLOCK_S * np.arange(n_blocks + 1)
    edges[-1] = np.inf
    for b in range(n_blocks):
        parts, index, pos = [], [], 0
        for cid, _spec, t, log_ns, records in channels:
            i, j = np.searchsorted(t, edges[b : b + 2], side="left")
            if j <= i:
                continue
            part = records[i:j]
            size = part.shape[1]
            parts.append(memoryview(part).cast("B"))
            index.append((cid, log_ns[i:j], pos + size * np.arange(j - i, dtype=np.uint64)))
            pos += size * (j - i)
            counts[cid] += j - i
        if parts:
            chunk_indexes.append(out.add_chunk(b"".join(parts), index))

    meta_index = out.add_metadata(METADATA_NAME, _metadata(flight, specs, t0_ns))
    statistics = Statistics(
        message_count=sum(counts.values()),
        schema_count=len(schema_records),
        channel_count=len(channel_records),
        attachment_count=0,
        metadata_count=1,
        chunk_count=len(chunk_indexes),
        message_start_time=min((c.message_start_time for c in chunk_indexes), default=0),
        message_end_time=max((c.message_end_time for c in chunk_indexes), default=0),
        channel_message_counts=counts,
    )
    out.end(schema_records, channel_records, statistics, chunk_indexes, [meta_index])
    f.write(out.buf)


# ---- reading ------------------------------------------------------------------------------


@dataclass
class _Opened:
    header: FlightHeader
    topics: dict[int, tuple[str, Layout, tuple[str, ...]]]  # channel id -> topic, layout, streams
    chunks: list[ChunkIndex]
    t0_ns: int


def _open(path: Path, f: BinaryIO) -> _Opened:
    if f.read(len(MAGIC)) != MAGIC:
        raise UnsupportedFormatError(f"{path} is not an MCAP file (bad magic bytes)")
    check_ends(path, f)
    from mcap.reader import make_reader  # lazy: mcap's reader (lz4 among it), not needed to write

    try:
        reader = make_reader(f)
        summary = reader.get_summary()
        meta = next((m.metadata for m in reader.iter_metadata() if m.name == METADATA_NAME), None)
    except McapError as exc:
        raise CorruptFileError(f"{path} is a corrupt MCAP file: {exc}") from exc
    except (OSError, ValueError, struct.error, KeyError) as exc:
        raise CorruptFileError(f"{path} is a corrupt MCAP file ({type(exc).__name__}: {exc})") from exc
    if summary is None:
        raise CorruptFileError(f"{path} has no MCAP summary section")
    if meta is None:
        raise UnsupportedFormatError(
            f"{path} is an MCAP file but not a propwatch flight (no '{METADATA_NAME}' metadata); "
            "convert it with 'propwatch convert'"
        )
    try:
        version = int(meta["format_version"])
        if version != FORMAT_VERSION:
            raise UnsupportedFormatError(
                f"{path} is flight format version {version}; this propwatch reads version {FORMAT_VERSION}"
            )
        vehicle = Vehicle.from_dict(json.loads(meta["vehicle"]))
        label_d = json.loads(meta["label"])
        channel_streams = json.loads(meta["channels"])
        t0_ns = int(meta["t0_ns"])
        header_kw = {
            "vehicle": vehicle,
            "label": DamageLabel.from_dict(label_d) if label_d is not None else None,
            "source": Source.from_dict(json.loads(meta["source"])),
            "warnings": tuple(json.loads(meta["warnings"])),
            "metadata": json.loads(meta["metadata"]),
            "start_time": float(meta["start_time"]),
        }
    except (KeyError, ValueError, TypeError) as exc:
        raise CorruptFileError(f"{path}: bad '{METADATA_NAME}' metadata ({type(exc).__name__}: {exc})") from exc
    topics = {}
    for cid, ch in summary.channels.items():
        if ch.topic not in channel_streams:
            continue
        schema = summary.schemas.get(ch.schema_id)
        if schema is None or schema.name not in SCHEMAS or ch.message_encoding != "cdr":
            raise CorruptFileError(f"{path}: channel {ch.topic} has an unexpected schema or encoding")
        topics[cid] = (ch.topic, layout(schema.name, vehicle.n_rotors), tuple(channel_streams[ch.topic]))
    chunks = sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset))
    counts = dict(summary.statistics.channel_message_counts) if summary.statistics else {}
    if not chunks or not topics:
        raise CorruptFileError(f"{path} holds no flight data")
    streams = tuple(s for _, _, ss in topics.values() for s in ss)
    header = FlightHeader(
        **header_kw,
        streams=streams,
        t_start=(chunks[0].message_start_time - t0_ns) / 1e9,
        t_end=(max(c.message_end_time for c in chunks) - t0_ns) / 1e9,
        message_counts={topics[c][0]: int(n) for c, n in counts.items() if c in topics},
    )
    return _Opened(header, topics, chunks, t0_ns)


def _check_path(path: str | Path) -> Path:
    return check_input(path, what="flight file")


def read_header(path: str | Path) -> FlightHeader:
    """The vehicle, label, source, warnings and streams of a flight file, without its samples."""
    path = _check_path(path)
    with path.open("rb") as f:
        return _open(path, f).header


def _runs(buf: bytes) -> Iterator[tuple[int, np.ndarray]]:
    """Split a chunk's records into runs of same-channel, same-size messages, without a Python
    loop per message: a run is grown by checking the next records' headers in bulk."""
    pos, end = 0, len(buf)
    data = np.frombuffer(buf, dtype=np.uint8)
    while pos < end:
        if end - pos < 9:
            raise CorruptFileError("chunk ends inside a record")
        op = buf[pos]
        length = int.from_bytes(buf[pos + 1 : pos + 9], "little")
        size = 9 + length
        if op != Opcode.MESSAGE:
            pos += size
            continue
        if pos + size > end or length < MESSAGE_HEADER - 9:
            raise CorruptFileError("chunk ends inside a message")
        head = data[pos : pos + 11]
        n, block = 1, 64
        while pos + (n + 1) * size <= end:
            k = min(block, (end - pos) // size - n)
            rows = data[pos + n * size : pos + (n + k) * size].reshape(k, size)[:, :11]
            same = np.all(rows == head, axis=1)
            if not same.all():
                n += int(np.argmin(same))
                break
            n += k
            block *= 2
        channel = int.from_bytes(buf[pos + 9 : pos + 11], "little")
        yield channel, data[pos : pos + n * size].reshape(n, size)
        pos += n * size


def _decode_chunk(f: BinaryIO, opened: _Opened, index: ChunkIndex, path: Path) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    f.seek(index.chunk_start_offset)
    raw = f.read(index.chunk_length)
    if len(raw) != index.chunk_length or raw[0] != Opcode.CHUNK:
        raise CorruptFileError(f"{path}: chunk at byte {index.chunk_start_offset} is truncated or missing")
    try:
        chunk = Chunk.read(ReadDataStream(_BytesReader(raw[9:])))
        if chunk.compression == "zstd":
            buf = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        elif chunk.compression == "":
            buf = chunk.data
        else:
            raise UnsupportedFormatError(f"{path}: chunk compression {chunk.compression!r} is not supported")
    except (zstandard.ZstdError, struct.error, ValueError, EOFError) as exc:
        raise CorruptFileError(f"{path}: corrupt chunk at byte {index.chunk_start_offset} ({exc})") from exc
    if chunk.uncompressed_crc and zlib.crc32(buf) != chunk.uncompressed_crc:
        raise CorruptFileError(f"{path}: chunk at byte {index.chunk_start_offset} fails its CRC check")
    out: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for channel, rows in _runs(buf):
        if channel not in opened.topics:
            continue
        topic, lay, streams = opened.topics[channel]
        if rows.shape[1] != MESSAGE_HEADER + lay.size:
            raise CorruptFileError(
                f"{path}: {topic} messages are {rows.shape[1] - MESSAGE_HEADER} bytes, expected {lay.size}"
            )
        rows = np.ascontiguousarray(rows)
        log_ns = rows[:, 15:23].copy().view("<u8")[:, 0].astype(np.int64)
        msgs = np.ascontiguousarray(rows[:, MESSAGE_HEADER:]).view(lay.dtype)[:, 0]
        t = (log_ns - opened.t0_ns) / 1e9
        for name in streams:
            out.setdefault(name, []).append((t, _field(msgs, name)))
    return out


def _field(msgs: np.ndarray, stream: str) -> np.ndarray:
    if stream == "acc":
        return msgs["acc"]
    if stream == "gyro":
        return msgs["gyro"]
    if stream == "torque":
        return msgs["vector"]
    if stream == "thrust":
        return msgs["thrust"].astype(np.float64)[:, None]
    if stream == "motors":
        return msgs["outputs"].astype(np.float64)
    return msgs["quaternion"][:, [3, 0, 1, 2]]


class _BytesReader:
    """The minimal read() interface ReadDataStream needs, over bytes."""

    def __init__(self, data: bytes) -> None:
        self._view = memoryview(data)
        self._pos = 0

    def read(self, n: int) -> bytes:
        out = self._view[self._pos : self._pos + n]
        self._pos += n
        if len(out) < n:
            raise EOFError("record ends early")
        return bytes(out)


def _merge(parts: dict[str, list[tuple[np.ndarray, np.ndarray]]]) -> dict[str, Stream]:
    streams = {}
    for name, pieces in parts.items():
        t = np.concatenate([p[0] for p in pieces])
        v = np.concatenate([p[1] for p in pieces])
        if t.shape[0] > 1 and np.any(np.diff(t) < 0):
            order = np.argsort(t, kind="stable")
            t, v = t[order], v[order]
        streams[name] = Stream(t, v)
    return streams


def iter_blocks(path: str | Path) -> Iterator[tuple[FlightHeader, dict[str, Stream]]]:
    """Stream a flight file chunk by chunk in log-time order, with bounded memory.

    Yields ``(header, streams)`` where ``streams`` maps stream names to the samples of one block
    (``BLOCK_S`` seconds for files propwatch wrote).
    """
    path = _check_path(path)
    with path.open("rb") as f:
        opened = _open(path, f)
        for index in opened.chunks:
            yield opened.header, _merge(_decode_chunk(f, opened, index, path))


def read_flight(path: str | Path) -> Flight:
    """Read a flight file written by :func:`write_flight`."""
    path = _check_path(path)
    with path.open("rb") as f:
        opened = _open(path, f)
        parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        for index in opened.chunks:
            for name, pieces in _decode_chunk(f, opened, index, path).items():
                parts.setdefault(name, []).extend(pieces)
    h = opened.header
    missing = [s for s in h.streams if s not in parts]
    if missing:
        raise CorruptFileError(f"{path}: no samples for {', '.join(missing)}")
    return h.flight(_merge(parts))


def load_any(path: str | Path) -> Flight:
    """A flight file, or any other log through the converters (converted in memory)."""
    path = _check_path(path)
    with path.open("rb") as f:
        is_mcap = f.read(len(MAGIC)) == MAGIC
    if is_mcap:
        try:
            return read_flight(path)
        except UnsupportedFormatError:
            pass  # an MCAP without propwatch metadata (e.g. a ROS 2 bag): try the converters
    try:
        from propwatch.converters import read_log
    except ImportError:
        raise UnsupportedFormatError(f"{path} is not a propwatch flight file") from None
    return read_log(path)
