"""MAVLink telemetry logs (.tlog: each frame prefixed by a big-endian uint64 Unix time in µs).

IMU from the best message present: HIGHRES_IMU (SI units) > SCALED_IMU > SCALED_IMU2 >
SCALED_IMU3 (mG, mrad/s) > RAW_IMU (ArduPilot fills it in mG and mrad/s too; other autopilots'
raw sensor counts have no known scale and are refused). Commands from ACTUATOR_CONTROL_TARGET
group 0, else SERVO_OUTPUT_RAW (port 0) through the vehicle's mixer. Times are the vehicle's
boot clock in each message (``time_usec`` / ``time_boot_ms``; SERVO_OUTPUT_RAW's 32-bit µs
counter is unwrapped). Only messages of the system that sent the IMU are used. Telemetry
delivers some messages late: steps back of up to ``REORDER_S`` are sorted (with a warning);
a larger step back (a reboot, merged logs) is an error.
"""

from __future__ import annotations

import logging
import struct
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink import mavutil

from propwatch.converters import attitude
from propwatch.converters.common import (
    build_flight,
    parse_channels,
    parse_pwm_range,
    pwm_to_unit,
    resolve_label,
    resolve_vehicle,
)
from propwatch.converters.detect import MAVLINK_STX
from propwatch.errors import CorruptFileError, MissingSignalError, UnsupportedFormatError
from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.paths import check_input
from propwatch.vehicle import Vehicle

log = logging.getLogger(__name__)

G = 9.80665
IMU_MESSAGES = ("HIGHRES_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3", "RAW_IMU")
OTHER_MESSAGES = ("ACTUATOR_CONTROL_TARGET", "SERVO_OUTPUT_RAW", "ATTITUDE", "HEARTBEAT")
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_TYPE_GCS = 6
#: MAV_TYPE values of multirotors (quad, coaxial, hexa, octo, tri, dodeca, deca...); others
#: (planes, VTOLs) may drive control surfaces on the first servo outputs.
MULTIROTOR_TYPES = {2, 3, 13, 14, 15, 29, 35}
REORDER_S = 5.0


def read(
    path: str | Path,
    *,
    vehicle: Vehicle | str | None = None,
    label: DamageLabel | str | None = None,
    pwm_range: str | tuple[float, float] | None = None,
    motor_channels: str | list[int] | None = None,
) -> Flight:
    """Read a MAVLink .tlog (vehicle default ``px4-quad-x``, the PX4/ArduPilot quad-X output order)."""
    p = check_input(path)
    with open(p, "rb") as f:
        head = f.read(9)
    if len(head) < 9 or head[8] not in MAVLINK_STX:
        raise UnsupportedFormatError(f"{p} is not a MAVLink telemetry log (.tlog)")
    msgs = _messages(p)
    imu_kind = next((k for k in IMU_MESSAGES if len(msgs.get(k, [])) >= 2), None)
    if imu_kind is None:
        raise MissingSignalError(f"{p}: no IMU messages ({', '.join(IMU_MESSAGES)}); found {', '.join(sorted(msgs)) or 'none'}")
    sysid = msgs[imu_kind][0].get_srcSystem()
    msgs = {k: [m for m in v if m.get_srcSystem() == sysid] for k, v in msgs.items()}
    heartbeat = next((m for m in msgs.get("HEARTBEAT", []) if m.type != MAV_TYPE_GCS), None)
    autopilot = heartbeat.autopilot if heartbeat is not None else None
    veh = resolve_vehicle(vehicle, "px4-quad-x")
    imu = msgs[imu_kind]
    t_imu = _boot_seconds(imu)
    acc = np.array([[m.xacc, m.yacc, m.zacc] for m in imu], dtype=np.float64)
    gyro = np.array([[m.xgyro, m.ygyro, m.zgyro] for m in imu], dtype=np.float64)
    if imu_kind != "HIGHRES_IMU":
        if imu_kind == "RAW_IMU" and autopilot != MAV_AUTOPILOT_ARDUPILOTMEGA:
            raise MissingSignalError(
                f"{p}: only RAW_IMU, whose raw sensor units are unknown for autopilot {autopilot}; "
                "need HIGHRES_IMU or SCALED_IMU*"
            )
        acc *= G / 1000.0  # mG -> m/s^2
        gyro /= 1000.0  # mrad/s -> rad/s
    streams: dict[str, tuple[np.ndarray, np.ndarray]] = {"acc": (t_imu, acc), "gyro": (t_imu, gyro)}
    topics = {"acc": imu_kind, "gyro": imu_kind}
    act = [m for m in msgs.get("ACTUATOR_CONTROL_TARGET", []) if m.group_mlx == 0]
    if act:
        t = _boot_seconds(act)
        c = np.array([m.controls[:4] for m in act], dtype=np.float64)
        streams["torque"], streams["thrust"] = (t, c[:, :3]), (t, c[:, 3:])
        topics["torque"] = topics["thrust"] = "ACTUATOR_CONTROL_TARGET"
    servo = [m for m in msgs.get("SERVO_OUTPUT_RAW", []) if m.port == 0]
    warnings: list[str] = []
    if servo and "torque" not in streams and motor_channels is None and heartbeat is not None and heartbeat.type not in MULTIROTOR_TYPES:
        warnings.append(
            f"vehicle type {heartbeat.type} is not a multirotor: servo outputs 1-{veh.n_rotors} may not be its lift "
            "motors (ArduPilot quadplanes use 5-8); choose them with --motor-channels"
        )
    if servo:
        chans = parse_channels(motor_channels, veh.n_rotors)
        pwm = np.array([[getattr(m, f"servo{c}_raw", np.nan) for c in chans] for m in servo], dtype=np.float64)
        streams["motors"] = (_boot_seconds(servo, wrap32=True), pwm_to_unit(pwm, parse_pwm_range(pwm_range)))
        topics["motors"] = "SERVO_OUTPUT_RAW." + ",".join(f"servo{c}_raw" for c in chans)
    att = msgs.get("ATTITUDE", [])
    if att:
        e = np.array([[m.roll, m.pitch, m.yaw] for m in att], dtype=np.float64)
        streams["attitude"] = (_boot_seconds(att), attitude.from_euler(e[:, 0], e[:, 1], e[:, 2]))
        topics["attitude"] = "ATTITUDE"
    t0 = min(s[0][0] for s in streams.values() if len(s[0]))
    start_time = float(imu[0]._timestamp) - (t_imu[0] - t0)
    return build_flight(
        p, "tlog", "propwatch.converters.tlog", streams,
        vehicle=veh, label=resolve_label(label), topics=topics, warnings=warnings,
        metadata={"system_id": int(sysid), "autopilot": autopilot}, start_time=start_time, reorder_s=REORDER_S,
    )


def _messages(p: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    try:  # what pymavlink prints about parse problems becomes the flight's warnings (converters.guard)
        conn = mavutil.mavlink_connection(str(p), notimestamps=False, dialect="ardupilotmega")
        try:
            while (m := conn.recv_match(type=list(IMU_MESSAGES + OTHER_MESSAGES))) is not None:
                out.setdefault(m.get_type(), []).append(m)
        finally:
            conn.close()
    except (struct.error, ValueError, IndexError, TypeError, EOFError, AttributeError) as exc:
        raise CorruptFileError(f"{p}: cannot parse MAVLink log ({type(exc).__name__}: {exc}); truncated or damaged") from exc
    if not out:
        raise CorruptFileError(f"{p}: no MAVLink messages could be decoded (truncated or damaged)")
    return out


def _boot_seconds(msgs: list[Any], wrap32: bool = False) -> np.ndarray:
    if hasattr(msgs[0], "time_usec"):
        t = np.array([m.time_usec for m in msgs], dtype=np.float64)
        if wrap32:
            t = t + np.concatenate([[0.0], np.cumsum(np.diff(t) < -(2.0**31))]) * 2.0**32
        return t / 1e6
    return np.array([m.time_boot_ms for m in msgs], dtype=np.float64) / 1e3
