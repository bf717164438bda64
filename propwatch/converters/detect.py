"""Format detection from content: magic bytes first, the header line for text, extension last."""

from __future__ import annotations

import struct
from pathlib import Path

from propwatch.converters.discover import is_ros2_bag
from propwatch.errors import CorruptFileError, UnsupportedFormatError

ULOG_MAGIC = b"ULog\x01\x12\x35"
ROSBAG1_MAGIC = b"#ROSBAG V2.0"
SQLITE_MAGIC = b"SQLite format 3\x00"
MCAP_MAGIC = b"\x89MCAP0\r\n"
MAT5_MAGIC = b"MATLAB 5.0 MAT-file"
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
DATAFLASH_MAGIC = b"\xa3\x95\x80"  # DataFlash record header (0xA3 0x95) of the FMT message (type 128)
MAVLINK_STX = (0xFE, 0xFD)  # MAVLink 1 and 2 frame start
#: tlog records start with a big-endian uint64 Unix time in microseconds; accept 1990-2100.
_TLOG_USEC = (631152000 * 10**6, 4102444800 * 10**6)


def detect(path: Path) -> str:
    """The format name for ``path`` (a file, or a ROS 2 bag folder)."""
    if path.is_dir():
        if is_ros2_bag(path):
            return "rosbag"
        raise UnsupportedFormatError(f"{path} is a folder but not a ROS 2 bag (no metadata.yaml)")
    with open(path, "rb") as f:
        head = f.read(4096)
    if not head:
        raise CorruptFileError(f"{path} is empty (0 bytes)")
    if head.startswith(ULOG_MAGIC):
        return "ulog"
    if head.startswith((ROSBAG1_MAGIC, SQLITE_MAGIC)):
        return "rosbag"
    if head.startswith(MCAP_MAGIC):
        return _mcap_kind(path)
    if head.startswith(MAT5_MAGIC):
        return "uavfd"
    if len(head) >= 520 and head[512:520] == HDF5_MAGIC:
        raise UnsupportedFormatError(
            f"{path} is a MATLAB v7.3 (HDF5) file, which scipy.io cannot read: re-save it with save(..., '-v7')"
        )
    if head.startswith(DATAFLASH_MAGIC):
        return "dataflash"
    from propwatch.converters.crazyflie import sniff as is_crazyflie  # lazy: the Crazyflie reader, past the magic bytes

    if is_crazyflie(head):
        return "crazyflie"
    if len(head) > 8 and head[8] in MAVLINK_STX:
        (usec,) = struct.unpack(">Q", head[:8])
        if _TLOG_USEC[0] <= usec <= _TLOG_USEC[1]:
            return "tlog"
    hint = {
        ".ulg": "ulog", ".bag": "rosbag", ".db3": "rosbag", ".mcap": "mcap", ".tlog": "tlog", ".bin": "dataflash",
        ".mat": "uavfd",
    }.get(path.suffix.lower())
    text = _text_head(head)
    if text is not None:
        first = text.lstrip("\ufeff").splitlines()[0] if text.strip() else ""
        if first.startswith("FMT,"):
            return "dataflash"
        cols = {c.strip() for c in first.split(",")}
        if {"TimeUS", "GyrX", "AccX"} <= cols or {"TimeUS", "C9"} <= cols or {"TimeUS", "Roll"} <= cols:
            return "uavfd"
        if hint is None and (path.suffix.lower() == ".csv" or ("," in first and len(cols) >= 3)):
            return "csv"  # a text file under a binary format's name is that file damaged, never a CSV
    if hint:
        raise CorruptFileError(f"{path} has a {path.suffix} name but its content is not a {hint} log (damaged or mislabelled)")
    raise UnsupportedFormatError(
        f"{path}: unknown log format (not ULog, ROS bag, MAVLink tlog, DataFlash, Crazyflie uSD, MATLAB or CSV)"
    )


def _text_head(head: bytes) -> str | None:
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        # the 4 KiB read may end inside a multi-byte character
        try:
            text = head[:-3].decode("utf-8")
        except UnicodeDecodeError:
            return None
    return text if all(c.isprintable() or c in "\r\n\t" for c in text) else None


def _mcap_kind(path: Path) -> str:
    """``mcap`` for propwatch's own flight files (a ``propwatch`` metadata record), else ``rosbag``."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    from propwatch.mcap_writer import check_ends

    try:
        with open(path, "rb") as f:
            check_ends(path, f)
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is not None:
                return "mcap" if any(m.name == "propwatch" for m in summary.metadata_indexes) else "rosbag"
            return "mcap" if any(m.name == "propwatch" for m in reader.iter_metadata()) else "rosbag"
    except (McapError, OSError, ValueError, EOFError, struct.error) as exc:
        raise CorruptFileError(f"{path}: damaged MCAP file ({exc})") from exc
