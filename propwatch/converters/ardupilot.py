"""ArduPilot log tables (DataFlash messages, also UAV-FD's per-message matrices) -> Flight streams.

A table is ``{column name: array}`` for one message type, columns selected by name:
``IMU`` (``TimeUS``, optional instance ``I``, ``GyrX..Z`` rad/s, ``AccX..Z`` m/s^2, FRD),
``RATE`` (``ROut``, ``POut``, ``YOut`` in [-1, 1], ``AOut`` throttle in [0, 1]),
``RCOU`` (``C1..C14`` PWM), ``ATT`` (``Roll``, ``Pitch``, ``Yaw`` degrees).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from propwatch.converters import attitude
from propwatch.converters.common import parse_channels, parse_pwm_range, pwm_to_unit
from propwatch.errors import MissingSignalError

Columns = Mapping[str, np.ndarray]

#: Parameters kept in the flight's metadata (filters shape the spectrum; frame sets numbering).
PARAM_PREFIXES = ("INS_GYRO_FILTER", "INS_ACCEL_FILTER", "INS_HNTCH_", "INS_LOG_", "FRAME", "SCHED_LOOP_RATE", "LOG_BITMASK")
IMU_COLUMNS = ("GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ")
RATE_COLUMNS = ("ROut", "POut", "YOut", "AOut")


def default_vehicle(params: Mapping[str, float], n_motors: int | None = None) -> str:
    """The preset matching ArduPilot's motor order: FRAME_CLASS 2 (hexa) or six motors ->
    ``ardupilot-hexa-x``; quads -> ``px4-quad-x`` (ArduPilot's QUAD/X order is PX4's)."""
    frame_class = params.get("FRAME_CLASS")
    if frame_class == 2 or n_motors == 6:
        return "ardupilot-hexa-x"
    return "px4-quad-x"


def imu_rows(table: Columns, source: str) -> np.ndarray:
    """Row mask of the first IMU instance (``I`` == 0 where the column exists)."""
    missing = [c for c in ("TimeUS", *IMU_COLUMNS) if c not in table]
    if missing:
        raise MissingSignalError(f"{source}: IMU table lacks columns {', '.join(missing)}")
    if "I" in table:
        return np.asarray(table["I"]) == np.min(table["I"])
    return np.ones(len(table["TimeUS"]), dtype=bool)


def streams(
    tables: Mapping[str, Columns],
    source: str,
    *,
    n_rotors: int,
    pwm_range: Any = None,
    motor_channels: Any = None,
    first_motor_channel: int = 1,
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict[str, str]]:
    """Flight streams (absolute seconds since boot) and the table each came from."""
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    topics: dict[str, str] = {}
    imu_name = next((n for n in ("IMU", "IMU_0") if n in tables), None)
    if imu_name is None:
        raise MissingSignalError(f"{source}: no IMU messages (tables: {', '.join(sorted(tables)) or 'none'})")
    imu = tables[imu_name]
    rows = imu_rows(imu, source)
    t = np.asarray(imu["TimeUS"], dtype=np.float64)[rows] / 1e6
    out["gyro"] = (t, np.column_stack([np.asarray(imu[c], dtype=np.float64)[rows] for c in IMU_COLUMNS[:3]]))
    out["acc"] = (t, np.column_stack([np.asarray(imu[c], dtype=np.float64)[rows] for c in IMU_COLUMNS[3:]]))
    topics["acc"] = topics["gyro"] = imu_name
    rate = tables.get("RATE")
    if rate is not None and all(c in rate for c in ("TimeUS", *RATE_COLUMNS)):
        tr = np.asarray(rate["TimeUS"], dtype=np.float64) / 1e6
        out["torque"] = (tr, np.column_stack([np.asarray(rate[c], dtype=np.float64) for c in RATE_COLUMNS[:3]]))
        out["thrust"] = (tr, np.asarray(rate["AOut"], dtype=np.float64)[:, None])
        topics["torque"] = "RATE.ROut/POut/YOut"
        topics["thrust"] = "RATE.AOut"
    rcou = tables.get("RCOU")
    if rcou is not None and "TimeUS" in rcou:
        chans = parse_channels(motor_channels, n_rotors, first=first_motor_channel)
        names = [f"C{c}" for c in chans]
        if all(n in rcou for n in names):
            pwm = np.column_stack([np.asarray(rcou[n], dtype=np.float64) for n in names])
            out["motors"] = (np.asarray(rcou["TimeUS"], dtype=np.float64) / 1e6, pwm_to_unit(pwm, parse_pwm_range(pwm_range)))
            topics["motors"] = "RCOU." + ",".join(names)
        elif motor_channels is not None:
            raise MissingSignalError(f"{source}: RCOU has no columns {', '.join(n for n in names if n not in rcou)}")
    att = tables.get("ATT")
    if att is not None and all(c in att for c in ("TimeUS", "Roll", "Pitch", "Yaw")):
        roll, pitch, yaw = (np.radians(np.asarray(att[c], dtype=np.float64)) for c in ("Roll", "Pitch", "Yaw"))
        q = attitude.from_euler(roll, pitch, yaw)
        out["attitude"] = (np.asarray(att["TimeUS"], dtype=np.float64) / 1e6, q)
        topics["attitude"] = "ATT"
    return out, topics


def kept_params(params: Mapping[str, float]) -> dict[str, float]:
    return {k: float(v) for k, v in sorted(params.items()) if k.startswith(PARAM_PREFIXES)}
