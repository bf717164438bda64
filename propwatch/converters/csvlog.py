"""CSV exports: the paper authors' PX4 exports and generic CSVs with a column mapping.

Paper layout: ``<name>_inertial.csv`` (``timestamp`` HH:MM:SS.ffffff, ``accelerometer_m_s2_1..3``,
``gyro_rad_1..3``, FRD as PX4 logs it) with an optional ``<name>_cont.csv`` beside it (``Time``,
``control_1..4`` = roll, pitch, yaw, thrust of ``actuator_controls_0``), read as one flight
whichever of the two is named.

Generic: ``columns`` maps canonical channels to header names, e.g.
``"t=time_us:us,acc_x=ax,acc_y=ay,acc_z=az,gyro_x=gx,gyro_y=gy,gyro_z=gz,torque_roll=r,..."``;
``t`` may carry a unit (s, ms, us, ns; default s) and values must already be FRD and SI.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from propwatch.converters.common import build_flight, resolve_label, resolve_vehicle
from propwatch.converters.table import Table
from propwatch.errors import CorruptFileError, InvalidValueError, MissingSignalError
from propwatch.flight import SIGNAL_CHANNELS, Flight
from propwatch.labels import DamageLabel
from propwatch.paths import check_input
from propwatch.vehicle import Vehicle

INERTIAL_SUFFIX = "_inertial.csv"
CONT_SUFFIX = "_cont.csv"
ACC_COLUMNS = ("accelerometer_m_s2_1", "accelerometer_m_s2_2", "accelerometer_m_s2_3")
GYRO_COLUMNS = ("gyro_rad_1", "gyro_rad_2", "gyro_rad_3")
CONT_COLUMNS = ("control_1", "control_2", "control_3", "control_4")
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
_CANONICAL = ("t", *(c for chans in SIGNAL_CHANNELS.values() for c in chans))


def read(
    path: str | Path,
    *,
    vehicle: Vehicle | str | None = None,
    label: DamageLabel | str | None = None,
    columns: str | dict[str, str] | None = None,
) -> Flight:
    """Read a CSV export (the paper's ``_inertial``/``_cont`` pair, or any CSV with ``columns``)."""
    p = check_input(path)
    veh = resolve_vehicle(vehicle, "paper-quad")
    if columns is not None:
        return _generic(p, Table(p), parse_columns(columns), veh, resolve_label(label))
    inertial, cont = _pair(p)
    table = Table(inertial)
    if not table.has("timestamp", *ACC_COLUMNS, *GYRO_COLUMNS):
        raise MissingSignalError(
            f"{inertial}: not the paper's inertial CSV layout (needs timestamp, "
            f"{', '.join(ACC_COLUMNS + GYRO_COLUMNS)}); for another layout pass --columns"
        )
    t = clock_seconds(table.text("timestamp"), inertial)
    streams = {"acc": (t, table.numbers(*ACC_COLUMNS)), "gyro": (t, table.numbers(*GYRO_COLUMNS))}
    topics = {"acc": inertial.name, "gyro": inertial.name}
    if cont is not None:
        ct = Table(cont)
        if not ct.has("Time", *CONT_COLUMNS):
            raise MissingSignalError(f"{cont}: needs columns Time, {', '.join(CONT_COLUMNS)}")
        tc = clock_seconds(ct.text("Time"), cont)
        c = ct.numbers(*CONT_COLUMNS)
        streams["torque"] = (tc, c[:, :3])
        streams["thrust"] = (tc, c[:, 3:])
        topics["torque"] = topics["thrust"] = cont.name
    return build_flight(
        p, "csv", "propwatch.converters.csvlog", streams, vehicle=veh, label=resolve_label(label), topics=topics,
        warnings=_truncation(table, *([ct] if cont is not None else [])),
    )


def _truncation(*tables: Table) -> list[str]:
    return [f"{t.path.name} ends inside a row: truncated (was it cut short?); its last row is dropped" for t in tables if t.truncated]


def _pair(path: Path) -> tuple[Path, Path | None]:
    """The (inertial, cont) files of the flight that ``path`` belongs to."""
    name = path.name
    if name.endswith(CONT_SUFFIX):
        inertial = path.with_name(name[: -len(CONT_SUFFIX)] + INERTIAL_SUFFIX)
        if not inertial.is_file():
            raise MissingSignalError(f"{path} holds only commands; the IMU file {inertial.name} is not beside it")
        return inertial, path
    if name.endswith(INERTIAL_SUFFIX):
        cont = path.with_name(name[: -len(INERTIAL_SUFFIX)] + CONT_SUFFIX)
        return path, cont if cont.is_file() else None
    return path, None


def clock_seconds(values: np.ndarray, path: Path) -> np.ndarray:
    """``HH:MM:SS.ffffff`` clock times (or plain seconds) -> seconds; a wrap past midnight adds a day."""
    values = np.char.strip(values)
    if not np.char.count(values, ":").any():
        try:
            return values.astype(np.float64)
        except ValueError:
            raise CorruptFileError(f"{path}: time column holds neither HH:MM:SS.ffffff nor seconds") from None
    parts = np.char.partition(values, ":")
    rest = np.char.partition(parts[:, 2], ":")
    try:
        sec = parts[:, 0].astype(np.float64) * 3600 + rest[:, 0].astype(np.float64) * 60 + rest[:, 2].astype(np.float64)
    except ValueError:
        raise CorruptFileError(f"{path}: bad clock time in the time column (expected HH:MM:SS.ffffff)") from None
    wraps = np.concatenate([[0.0], np.cumsum(np.diff(sec) < -43200.0) * 86400.0])
    return sec + wraps


def parse_columns(columns: str | dict[str, str]) -> dict[str, str]:
    """``"t=time:ms,acc_x=ax,..."`` -> {canonical channel: header name (t keeps ':unit')}."""
    if isinstance(columns, str):
        pairs = [c.split("=", 1) for c in columns.split(",") if c.strip()]
        if any(len(kv) != 2 for kv in pairs):
            raise InvalidValueError(f"bad --columns {columns!r}: expected CHANNEL=COLUMN pairs separated by commas")
        mapping = {k.strip(): v.strip() for k, v in pairs}
    else:
        mapping = dict(columns)
    unknown = sorted(set(mapping) - set(_CANONICAL) - {k for k in mapping if k.startswith("motor_")})
    if unknown:
        raise InvalidValueError(f"unknown channels in --columns: {', '.join(unknown)} (use {', '.join(_CANONICAL)}, motor_1..n)")
    if "t" not in mapping:
        raise InvalidValueError("--columns must map t (the time column)")
    for imu in ("acc", "gyro"):
        if not any(c in mapping for c in SIGNAL_CHANNELS[imu]):
            raise InvalidValueError(f"--columns must map at least one {imu} axis ({', '.join(SIGNAL_CHANNELS[imu])})")
    return mapping


def _generic(path: Path, table: Table, mapping: dict[str, str], veh: Vehicle, label: DamageLabel | None) -> Flight:
    time_col, _, unit = mapping["t"].partition(":")
    if (unit or "s") not in TIME_UNITS:
        raise InvalidValueError(f"bad time unit {unit!r} in --columns: use one of {', '.join(TIME_UNITS)}")
    t = table.numbers(time_col)[:, 0] * TIME_UNITS[unit or "s"]
    streams: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    topics: dict[str, str] = {}
    for name, chans in SIGNAL_CHANNELS.items():
        present = [c for c in chans if c in mapping]
        if not present:
            continue
        if len(present) != len(chans) and name not in ("acc", "gyro"):
            raise InvalidValueError(f"--columns maps only {', '.join(present)} of {name}: map all of {', '.join(chans)}")
        values = np.full((t.shape[0], len(chans)), np.nan)  # an IMU axis the CSV lacks stays NaN (not logged)
        values[:, [chans.index(c) for c in present]] = table.numbers(*(mapping[c] for c in present))
        streams[name] = (t, values)
        topics[name] = ",".join(mapping[c] for c in present)
    motor_keys = sorted((k for k in mapping if k.startswith("motor_")), key=lambda k: int(k[6:]) if k[6:].isdigit() else -1)
    if motor_keys:
        if [k[6:] for k in motor_keys] != [str(i) for i in range(1, len(motor_keys) + 1)]:
            raise InvalidValueError("--columns motor channels must be motor_1..motor_n")
        streams["motors"] = (t, table.numbers(*(mapping[k] for k in motor_keys)))
        topics["motors"] = ",".join(mapping[k] for k in motor_keys)
    return build_flight(
        path, "csv", "propwatch.converters.csvlog", streams, vehicle=veh, label=label, topics=topics, warnings=_truncation(table)
    )
