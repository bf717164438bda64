"""PX4 ULog (.ulg) with pyulog.

acc and gyro from the highest-rate IMU the log has: ``sensor_gyro_fifo`` and ``sensor_accel_fifo``
(PX4's high-rate IMU logging: each message holds up to 32 raw samples ``dt`` µs apart,
``timestamp_sample`` the last one's time, values times ``scale``; the first instance of each)
when logged, else ``sensor_combined``; ``imu="combined"`` or ``"fifo"`` picks one, and the flight
records which (``metadata["imu"]``). Torque from ``vehicle_torque_setpoint`` ``xyz[0..2]``
(PX4 >= 1.13; the paper's published features use it) else ``actuator_controls_0``
``control[0..2]``; thrust from minus ``vehicle_thrust_setpoint`` ``xyz[2]`` else ``control[3]``;
motor outputs from ``actuator_motors`` (normalised) else ``actuator_outputs`` (PWM); attitude
from ``vehicle_attitude`` ``q`` (w, x, y, z; FRD body -> NED). Times are the topics'
``timestamp`` fields, seconds from the log's start.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from pyulog import ULog
from pyulog.exceptions import ULogException

from propwatch.converters.common import (
    build_flight,
    parse_pwm_range,
    pwm_to_unit,
    resolve_label,
    resolve_vehicle,
)
from propwatch.errors import CorruptFileError, InvalidValueError, MissingSignalError, UnsupportedFormatError
from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.paths import check_input
from propwatch.vehicle import Vehicle

log = logging.getLogger(__name__)

MAGIC = b"ULog\x01\x12\x35"
#: IMU sources by name: the topics of acc and gyro.
IMUS = {"fifo": ("sensor_accel_fifo", "sensor_gyro_fifo"), "combined": ("sensor_combined", "sensor_combined")}
TOPICS = (
    "sensor_combined",
    "sensor_accel_fifo",
    "sensor_gyro_fifo",
    "vehicle_torque_setpoint",
    "vehicle_thrust_setpoint",
    "actuator_controls_0",
    "actuator_motors",
    "actuator_outputs",
    "vehicle_attitude",
)
#: Parameters worth keeping with the flight (filters shape the spectrum; the profile sets rates).
PARAM_PREFIXES = ("IMU_", "SDLOG_PROFILE", "SYS_AUTOSTART", "CA_AIRFRAME", "MAV_TYPE", "CA_ROTOR_COUNT")
#: SDLOG_PROFILE bits that log the rate controller's topics at full rate: 3 system identification, 4 high rate.
SDLOG_FULL_RATE_BITS = (1 << 3) | (1 << 4)


def read(
    path: str | Path,
    *,
    vehicle: Vehicle | str | None = None,
    label: DamageLabel | str | None = None,
    pwm_range: str | tuple[float, float] | None = None,
    imu: str | None = None,
) -> Flight:
    """Read a PX4 ULog into a Flight (vehicle default: ``px4-quad-x`` when motors are logged,
    else ``paper-quad``; ``imu``: ``fifo`` or ``combined``, default the highest-rate one logged)."""
    p = check_input(path)
    with open(p, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise UnsupportedFormatError(f"{p} is not a PX4 ULog file (no 'ULog' header)")
    ulog = _parse(p)
    warnings: list[str] = []
    if ulog.file_corruption:
        warnings.append("pyulog reported corrupt data in the file; the damaged part was skipped")
    cut = _cut_at(p)
    if cut is not None:
        warnings.append(f"the file ends inside a message at byte {cut} of {p.stat().st_size}: truncated (was the log cut "
                        "short?); the flight ends at the last whole message")
    data = {d.name: d.data for d in ulog.data_list if d.multi_id == 0}
    start = int(ulog.start_timestamp)
    streams, topics, source = _imu(data, imu, start, p)
    if "vehicle_torque_setpoint" in data:
        d = data["vehicle_torque_setpoint"]
        streams["torque"] = (_seconds(d["timestamp"], start), _cols(d, "xyz", 3, f"{p}: vehicle_torque_setpoint"))
        topics["torque"] = "vehicle_torque_setpoint"
    elif "actuator_controls_0" in data:
        d = data["actuator_controls_0"]
        streams["torque"] = (_seconds(d["timestamp"], start), _cols(d, "control", 3, f"{p}: actuator_controls_0"))
        topics["torque"] = "actuator_controls_0"
    if "vehicle_thrust_setpoint" in data:
        d = data["vehicle_thrust_setpoint"]
        streams["thrust"] = (_seconds(d["timestamp"], start), -d["xyz[2]"].astype(np.float64)[:, None])
        topics["thrust"] = "vehicle_thrust_setpoint"
    elif "actuator_controls_0" in data:
        d = data["actuator_controls_0"]
        streams["thrust"] = (_seconds(d["timestamp"], start), d["control[3]"].astype(np.float64)[:, None])
        topics["thrust"] = "actuator_controls_0"
    if "vehicle_attitude" in data:
        d = data["vehicle_attitude"]
        streams["attitude"] = (_seconds(d["timestamp"], start), _cols(d, "q", 4, f"{p}: vehicle_attitude"))
        topics["attitude"] = "vehicle_attitude"
    motors = _motors(data, pwm_range, start)
    if motors is not None:
        topic, t_m, m = motors
        streams["motors"] = (t_m, m)
        topics["motors"] = topic
    # Motor columns are in PX4's output order, so they imply PX4's quad-x numbering by default.
    default_vehicle = "px4-quad-x" if motors is not None and (motors[0] == "actuator_outputs" or motors[2].shape[1] == 4) else "paper-quad"
    veh = resolve_vehicle(vehicle, default_vehicle)
    if "motors" in streams and streams["motors"][1].shape[1] != veh.n_rotors:
        if motors is not None and motors[0] == "actuator_outputs":
            streams["motors"] = (streams["motors"][0], streams["motors"][1][:, : veh.n_rotors])
        else:
            warnings.append(
                f"{topics['motors']} has {streams['motors'][1].shape[1]} motors but vehicle "
                f"{veh.name!r} has {veh.n_rotors}: motor outputs left out"
            )
            del streams["motors"], topics["motors"]
    params = {k: v for k, v in ulog.initial_parameters.items() if k.startswith(PARAM_PREFIXES)}
    profile = params.get("SDLOG_PROFILE")
    if "torque" in streams and profile is not None and not int(profile) & SDLOG_FULL_RATE_BITS:
        warnings.append(
            f"SDLOG_PROFILE={int(profile)} has neither the high-rate (16) nor the system-identification (8) "
            "bit, so PX4 logged the torque commands at its default 50 Hz"
        )
    info = {k: v for k, v in ulog.msg_info_dict.items() if k in ("sys_name", "ver_hw", "ver_sw", "ver_sw_release", "sys_mcu")}
    metadata: dict[str, Any] = {"parameters": params, "log_info": info, "imu": source}
    return build_flight(
        p,
        "ulog",
        "propwatch.converters.ulog",
        streams,
        vehicle=veh,
        label=resolve_label(label),
        topics=topics,
        warnings=warnings,
        metadata=metadata,
        t0=0.0,
        start_time=_utc_start(ulog, data),
    )


def _cut_at(path: Path) -> int | None:
    """Where the last, incomplete message starts if the file ends inside one, else None.

    pyulog stops silently at a message that runs past the end of the file; every ULog message
    after the 16-byte header is (uint16 size, uint8 type, payload), so walking the sizes finds it.
    """
    data = path.read_bytes()
    n = len(data)
    pos, end = 16, n - 3
    while pos <= end:
        pos += 3 + (data[pos] | data[pos + 1] << 8)
    if pos == n:
        return None
    if pos < n:
        return pos  # a partial message header
    last = 16  # the last message runs past the end: walk again to find where it starts
    while pos > 16 and (after := last + 3 + (data[last] | data[last + 1] << 8)) < pos:
        last = after
    return last


def _parse(path: Path) -> ULog:
    """pyulog's parse; what it prints about corruption becomes the flight's warnings (converters.guard)."""
    try:
        return ULog(str(path), list(TOPICS) + ["vehicle_gps_position", "sensor_gps"])
    except (ULogException, EOFError, ValueError, IndexError, KeyError, UnicodeDecodeError) as exc:
        raise CorruptFileError(f"{path}: cannot parse ULog ({exc}); the file is truncated or damaged") from exc


def _imu(data: dict[str, Any], imu: str | None, start: int, p: Path) -> tuple[dict, dict, str]:
    """(acc and gyro streams, their topics, the IMU's name) of the IMU asked for, else of the
    highest-rate one logged."""
    have = [name for name, (acc, gyro) in IMUS.items() if acc in data and gyro in data]
    if imu is not None and imu not in IMUS:
        raise InvalidValueError(f"unknown IMU {imu!r}: use one of {', '.join(IMUS)}")
    if imu is not None and imu not in have:
        raise MissingSignalError(
            f"{p}: no {imu} IMU ({' and '.join(sorted(set(IMUS[imu])))}); the log has {', '.join(have) or 'no IMU'}"
        )
    if not have:
        raise MissingSignalError(f"{p}: no sensor_combined topic (the IMU); topics present: {', '.join(sorted(data)) or 'none'}")
    streams: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    topics: dict[str, str] = {}
    source, best = "", 0.0
    for name in [imu] if imu else have:
        acc_topic, gyro_topic = IMUS[name]
        if name == "fifo":
            found = {"acc": _fifo(data[acc_topic], start, f"{p}: {acc_topic}"), "gyro": _fifo(data[gyro_topic], start, f"{p}: {gyro_topic}")}
        else:
            sc = data["sensor_combined"]
            t = _seconds(sc["timestamp"], start)
            found = {"acc": (t, _cols(sc, "accelerometer_m_s2", 3, f"{p}: sensor_combined")),
                     "gyro": (t, _cols(sc, "gyro_rad", 3, f"{p}: sensor_combined"))}
        rate = min(_rate(t) for t, _ in found.values())
        if not streams or rate > best:
            streams, topics, source, best = found, {"acc": acc_topic, "gyro": gyro_topic}, name, rate
    return streams, topics, source


def _rate(t: np.ndarray) -> float:
    return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0


def _fifo(d: dict[str, np.ndarray], start_us: int, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Samples (t, (N, 3)) of a ``sensor_*_fifo`` topic: message i holds ``samples[i]`` raw
    samples ``dt[i]`` µs apart, the last at ``timestamp_sample[i]``, each value times ``scale[i]``."""
    try:
        count = np.clip(d["samples"].astype(np.int64), 0, 32)
        stamp, dt, scale = d["timestamp_sample"].astype(np.int64), d["dt"].astype(np.float64), d["scale"].astype(np.float64)
        width = max((int(k.split("[")[1][:-1]) + 1 for k in d if k.startswith("x[")), default=0)
        axes = [np.column_stack([d[f"{a}[{i}]"] for i in range(width)]).astype(np.float64) for a in "xyz"]
    except KeyError as exc:
        raise MissingSignalError(f"{what} lacks field {exc}") from None
    slot = np.arange(width)
    keep = slot[None, :] < count[:, None]  # (messages, 32): the valid samples of each message
    t_us = stamp[:, None] - (count[:, None] - 1 - slot[None, :]) * dt[:, None]
    values = np.stack([a * scale[:, None] for a in axes], axis=2)  # (messages, 32, 3)
    return _seconds(t_us[keep], start_us), values[keep]


def _seconds(ts: np.ndarray, start_us: int) -> np.ndarray:
    """µs stamps -> seconds from the log's start (subtracting in integers keeps the µs exact)."""
    return (ts.astype(np.int64) - np.int64(start_us)) / 1e6


def _cols(d: dict[str, np.ndarray], field: str, n: int, where: str) -> np.ndarray:
    try:
        return np.column_stack([d[f"{field}[{i}]"] for i in range(n)]).astype(np.float64)
    except KeyError as exc:
        raise MissingSignalError(f"{where} lacks field {exc}: not a PX4 message layout propwatch knows") from exc


def _motors(
    data: dict[str, dict[str, np.ndarray]], pwm_range: Any, start: int
) -> tuple[str, np.ndarray, np.ndarray] | None:
    """(topic, t, outputs in [0, 1]) from actuator_motors (unused motors are NaN) or actuator_outputs."""
    if "actuator_motors" in data:
        d = data["actuator_motors"]
        cols = []
        i = 0
        while f"control[{i}]" in d and np.any(np.isfinite(d[f"control[{i}]"])):
            cols.append(d[f"control[{i}]"])
            i += 1
        if cols:
            return "actuator_motors", _seconds(d["timestamp"], start), np.clip(np.column_stack(cols).astype(np.float64), 0.0, 1.0)
    if "actuator_outputs" in data:
        d = data["actuator_outputs"]
        n = int(np.max(d["noutputs"])) if "noutputs" in d and len(d["noutputs"]) else 0
        n = min(n, sum(1 for k in d if k.startswith("output[")))
        if n:
            pwm = np.column_stack([d[f"output[{i}]"] for i in range(n)])
            return "actuator_outputs", _seconds(d["timestamp"], start), pwm_to_unit(pwm, parse_pwm_range(pwm_range))
    return None


def _utc_start(ulog: ULog, data: dict[str, dict[str, np.ndarray]]) -> float:
    """Unix time of the log's start from the first GPS fix with UTC time, 0 when none."""
    for topic in ("vehicle_gps_position", "sensor_gps"):
        d = data.get(topic)
        if d is None or "time_utc_usec" not in d:
            continue
        ok = np.flatnonzero(d["time_utc_usec"] > 0)
        if ok.size:
            i = int(ok[0])
            return (float(d["time_utc_usec"][i]) - float(d["timestamp"][i]) + ulog.start_timestamp) / 1e6
    return 0.0
