"""Finding logs: which paths under a folder are flights propwatch reads.

Every command that takes folders (convert, scan, train, calibrate, evaluate) lists logs here,
so they all see the same files. A ROS 2 bag folder (one holding ``metadata.yaml``) is one log;
companion files (the paper's ``<name>_cont.csv``, UAV-FD's per-table CSVs) are read with their
flight, not alone; hidden files and folders are skipped; a file whose name no reader takes
(README.md, .npz) or a CSV in a layout propwatch does not know is not a log. A file without an
extension is a log when it starts like a Crazyflie uSD log (the uSD deck's files, as CrazyPAD
keeps them, have no extension); its first bytes decide, so LICENSE or Makefile are not.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path

from propwatch.errors import InputNotFoundError

#: File names a folder scan picks up (content decides the format; ``.log`` must be DataFlash text).
LOG_SUFFIXES = frozenset({".ulg", ".bag", ".tlog", ".bin", ".log", ".mat", ".csv", ".db3", ".mcap"})
#: Companion files read together with another file of the same flight, not converted alone.
_COMPANION = re.compile(r"(_cont\.csv|_(RCOU|ATT|RATE|ESC_\d+)\.csv)$")


def is_ros2_bag(path: Path) -> bool:
    """Whether ``path`` is a ROS 2 bag folder."""
    return path.is_dir() and (path / "metadata.yaml").is_file()


def find_logs(folder: Path, any_csv: bool = False) -> list[Path]:
    """Logs under ``folder`` (recursing, sorted), ROS 2 bag folders as one log each.

    CSV files count only in a layout propwatch knows, unless ``any_csv`` (a ``--columns`` mapping).
    """
    found: list[Path] = []
    for p in sorted(folder.iterdir()):
        if p.name.startswith("."):
            continue
        if p.is_dir():
            found.extend([p] if is_ros2_bag(p) else find_logs(p, any_csv))
        elif (p.suffix.lower() in LOG_SUFFIXES or not p.suffix) and not _is_companion(p) and _plausible(p, any_csv):
            found.append(p)
    return found


def log_paths(paths: Iterable[str | os.PathLike[str]], any_csv: bool = False) -> list[Path]:
    """Files named (as they are) and the logs under folders named (:func:`find_logs`), each once.

    InputNotFoundError for a path that does not exist, a folder with no log, or no paths.
    """
    out: list[Path] = []
    given = [Path(p) for p in paths]
    for p in given:
        if not p.exists():
            raise InputNotFoundError(f"no such file or folder: {p}")
        if p.is_dir() and not is_ros2_bag(p):
            logs = find_logs(p, any_csv)
            if not logs:
                raise InputNotFoundError(
                    f"no logs found under {p} (looked for {', '.join(sorted(LOG_SUFFIXES))} and Crazyflie uSD logs)"
                )
            out.extend(logs)
        else:
            out.append(p)
    if not out:
        raise InputNotFoundError("no logs given")
    return list(dict.fromkeys(out))


def _is_companion(p: Path) -> bool:
    m = _COMPANION.search(p.name)
    if m is None:
        return False
    stem = p.name[: m.start()]
    if m.group(1) == "_cont.csv":
        return p.with_name(stem + "_inertial.csv").is_file()
    return any(p.with_name(f"{stem}_{imu}.csv").is_file() for imu in ("IMU_0", "IMU"))


def _plausible(p: Path, any_csv: bool) -> bool:
    suffix = p.suffix.lower()
    if not suffix:
        # lazy: the Crazyflie reader, only for files without an extension
        from propwatch.converters.crazyflie import SNIFF_BYTES
        from propwatch.converters.crazyflie import sniff as is_crazyflie

        try:
            with open(p, "rb") as f:
                return is_crazyflie(f.read(SNIFF_BYTES))
        except OSError:
            return False
    if suffix == ".log":
        with open(p, "rb") as f:
            return f.read(4) == b"FMT,"
    if suffix == ".csv" and not any_csv:
        with open(p, encoding="utf-8-sig", errors="replace") as f:
            header = {c.strip() for c in f.readline().split(",")}
        return {"timestamp", "accelerometer_m_s2_1"} <= header or {"TimeUS", "GyrX"} <= header
    return True
