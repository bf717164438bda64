"""ROS 1 bags and ROS 2 bags (sqlite3 or MCAP storage) with rosbags' AnyReader.

IMU from ``sensor_msgs/msg/Imu`` (the topic with the most messages unless ``imu_topic`` names
one), converted from ROS's FLU body frame to FRD (y and z flip for acc and gyro; the orientation
becomes FRD body -> NED). Commands from, in order of preference: ``mavros_msgs/msg/ActuatorControl``
(group 0), PX4's ``px4_msgs/msg/VehicleTorqueSetpoint`` / ``VehicleThrustSetpoint``, or motor
outputs (``px4_msgs/msg/ActuatorMotors``, or ``mavros_msgs/msg/RCOut`` PWM scaled by
``pwm_range``) through the vehicle's mixer pseudo-inverse. Message definitions embedded in the
bag are used, so types unknown to rosbags decode too.

Times: ``header.stamp`` where a message has a header, else the bag's receive time; when the two
clocks do not overlap (a headerless PX4 topic stamped in boot time next to a ROS-time IMU), every
stream uses the receive time.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Connection
from rosbags.typesys import Stores, get_typestore

from propwatch.converters import attitude
from propwatch.converters.common import (
    build_flight,
    parse_channels,
    parse_pwm_range,
    pwm_to_unit,
    resolve_label,
    resolve_vehicle,
)
from propwatch.errors import CorruptFileError, MissingSignalError, UnsupportedFormatError
from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.paths import check_input
from propwatch.vehicle import Vehicle

log = logging.getLogger(__name__)

IMU = "sensor_msgs/msg/Imu"
ACTUATOR_CONTROL = "mavros_msgs/msg/ActuatorControl"
RCOUT = "mavros_msgs/msg/RCOut"
PX4_TORQUE = "px4_msgs/msg/VehicleTorqueSetpoint"
PX4_THRUST = "px4_msgs/msg/VehicleThrustSetpoint"
PX4_MOTORS = "px4_msgs/msg/ActuatorMotors"
#: FLU -> FRD for vectors: y and z flip.
FLU_TO_FRD = np.array([1.0, -1.0, -1.0])


def read(
    path: str | Path,
    *,
    vehicle: Vehicle | str | None = None,
    label: DamageLabel | str | None = None,
    imu_topic: str | None = None,
    pwm_range: str | tuple[float, float] | None = None,
    motor_channels: str | list[int] | None = None,
) -> Flight:
    """Read a ROS 1 bag file, a ROS 2 bag folder, or a ROS 2 ``.db3``/``.mcap`` storage file."""
    p = check_input(path, directory_ok=True)
    with tempfile.TemporaryDirectory(prefix="propwatch-bag-") as tmp:
        bag = _reader_path(p, Path(tmp))
        try:
            with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
                return _convert(p, reader, vehicle, label, imu_topic, pwm_range, motor_channels)
        except (AnyReaderError, AssertionError, KeyError, ValueError, EOFError, OSError) as exc:
            raise CorruptFileError(f"{p}: cannot read the bag ({exc or type(exc).__name__}); it is truncated or damaged") from exc


def _reader_path(p: Path, tmp: Path) -> Path:
    """AnyReader picks ROS 1 by the ``.bag`` suffix; give other ROS 1 names one through a link."""
    if p.is_dir():
        return p
    with open(p, "rb") as f:
        ros1 = f.read(13) == b"#ROSBAG V2.0\n"
    if ros1 and p.suffix != ".bag":
        link = tmp / (p.stem + ".bag")
        link.symlink_to(p.resolve())
        return link
    if not ros1 and p.suffix not in (".db3", ".mcap"):
        raise UnsupportedFormatError(f"{p} is not a ROS bag (ROS 1 .bag, ROS 2 folder, .db3 or .mcap)")
    return p


def _convert(
    p: Path,
    reader: AnyReader,
    vehicle: Vehicle | str | None,
    label: DamageLabel | str | None,
    imu_topic: str | None,
    pwm_range: Any,
    motor_channels: Any,
) -> Flight:
    by_type: dict[str, list[Connection]] = {}
    for c in reader.connections:
        by_type.setdefault(c.msgtype, []).append(c)
    imu = _imu_connection(p, reader, by_type, imu_topic)
    warnings: list[str] = []
    candidates = sorted({c.topic for c in by_type.get(IMU, [])})
    if imu_topic is None and len(candidates) > 1:
        warnings.append(f"several IMU topics ({', '.join(candidates)}): used {imu.topic} (choose with --imu-topic)")

    def stamps(msgs: list[tuple[int, Any]]) -> tuple[np.ndarray, np.ndarray]:
        """(own stamps, receive times) in integer ns; float seconds would lose µs at Unix times."""
        bag_t = np.array([t for t, _ in msgs], dtype=np.int64)
        if msgs and hasattr(msgs[0][1], "header"):
            hdr = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in msgs], dtype=np.int64)
            if np.all(hdr > 0):
                return hdr, bag_t
        return bag_t, bag_t

    imu_msgs = _messages(reader, [imu])
    t_imu, bag_imu = stamps(imu_msgs)
    acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z] for _, m in imu_msgs])
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for _, m in imu_msgs])
    streams: dict[str, tuple[np.ndarray, np.ndarray]] = {"acc": (t_imu, acc * FLU_TO_FRD), "gyro": (t_imu, gyro * FLU_TO_FRD)}
    bag_times: dict[str, np.ndarray] = {"acc": bag_imu, "gyro": bag_imu}
    topics = {"acc": imu.topic, "gyro": imu.topic}
    has_q = [m for _, m in imu_msgs if m.orientation_covariance[0] != -1.0]
    if len(has_q) == len(imu_msgs) and imu_msgs:
        q = np.array([[m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w] for _, m in imu_msgs])
        if np.all(np.abs(np.linalg.norm(q, axis=1) - 1.0) < 1e-3):
            streams["attitude"] = (t_imu, attitude.from_ros(q))
            bag_times["attitude"] = bag_imu
            topics["attitude"] = imu.topic

    def add(name: str, conns: list[Connection], value: Callable[[Any], Any]) -> None:
        msgs = _messages(reader, conns)
        if not msgs:
            return
        t, bag_t = stamps(msgs)
        streams[name] = (t, np.array([value(m) for _, m in msgs], dtype=np.float64).reshape(len(msgs), -1))
        bag_times[name] = bag_t
        topics[name] = ", ".join(sorted({c.topic for c in conns}))

    if ACTUATOR_CONTROL in by_type:
        conns = by_type[ACTUATOR_CONTROL]
        msgs = [(t, m) for t, m in _messages(reader, conns) if m.group_mix == 0]
        if msgs:
            t, bag_t = stamps(msgs)
            ctl = np.array([m.controls[:4] for _, m in msgs], dtype=np.float64)
            streams["torque"], streams["thrust"] = (t, ctl[:, :3]), (t, ctl[:, 3:])
            bag_times["torque"] = bag_times["thrust"] = bag_t
            topics["torque"] = topics["thrust"] = ", ".join(sorted({c.topic for c in conns}))
    if "torque" not in streams and PX4_TORQUE in by_type:
        add("torque", by_type[PX4_TORQUE], lambda m: m.xyz)
    if "thrust" not in streams and PX4_THRUST in by_type:
        add("thrust", by_type[PX4_THRUST], lambda m: -m.xyz[2])
    # Motor outputs come in PX4/mavros output order, so they imply PX4's quad-x numbering by default.
    veh = resolve_vehicle(vehicle, "px4-quad-x" if PX4_MOTORS in by_type or RCOUT in by_type else "paper-quad")
    n = veh.n_rotors
    if PX4_MOTORS in by_type:
        chans = parse_channels(motor_channels, n)
        add("motors", by_type[PX4_MOTORS], lambda m: np.clip(np.asarray(m.control)[[c - 1 for c in chans]], 0.0, 1.0))
    elif RCOUT in by_type:
        chans = parse_channels(motor_channels, n)
        rng = parse_pwm_range(pwm_range)

        def pwm(m: Any) -> np.ndarray:
            ch = np.asarray(m.channels, dtype=np.float64)
            if ch.shape[0] < max(chans):
                return np.full(len(chans), np.nan)  # dropped as a non-finite sample
            return pwm_to_unit(ch[[c - 1 for c in chans]], rng)

        add("motors", by_type[RCOUT], pwm)
    _unify_clocks(streams, bag_times, warnings)
    origin_ns = min(int(t[0]) for t, _ in streams.values() if len(t))
    seconds = {name: ((t - origin_ns) / 1e9, v) for name, (t, v) in streams.items()}
    return build_flight(
        p,
        "rosbag",
        "propwatch.converters.rosbag",
        seconds,
        vehicle=veh,
        label=resolve_label(label),
        topics=topics,
        warnings=warnings,
        metadata={"bag_topics": {c.topic: c.msgtype for c in reader.connections}},
        t0=0.0,
        start_time=origin_ns / 1e9,
    )


def _imu_connection(p: Path, reader: AnyReader, by_type: dict[str, list[Connection]], imu_topic: str | None) -> Connection:
    imus = by_type.get(IMU, [])
    if imu_topic is not None:
        chosen = [c for c in reader.connections if c.topic == imu_topic]
        if not chosen:
            raise MissingSignalError(f"{p}: no topic {imu_topic!r} (IMU topics: {', '.join(sorted(c.topic for c in imus)) or 'none'})")
        if chosen[0].msgtype != IMU:
            raise MissingSignalError(f"{p}: topic {imu_topic!r} is {chosen[0].msgtype}, not {IMU}")
        return chosen[0]
    if not imus:
        raise MissingSignalError(
            f"{p}: no {IMU} topic (topics: {', '.join(sorted({c.topic for c in reader.connections})) or 'none'})"
        )
    return max(imus, key=lambda c: (c.msgcount, c.topic))


def _messages(reader: AnyReader, conns: list[Connection]) -> list[tuple[int, Any]]:
    return [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(connections=conns)]


def _unify_clocks(streams: dict[str, tuple[np.ndarray, np.ndarray]], bag_times: dict[str, np.ndarray], warnings: list[str]) -> None:
    """Use receive times everywhere when the streams' own stamps do not overlap in time."""
    spans = [(t[0], t[-1]) for t, _ in streams.values() if len(t)]
    if len(spans) < 2 or max(a for a, _ in spans) <= min(b for _, b in spans):
        return
    for name, (_, v) in list(streams.items()):
        streams[name] = (bag_times[name], v)
    warnings.append("message stamps of different topics use different clocks: used the bag's receive times")
