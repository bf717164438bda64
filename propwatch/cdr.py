"""Fixed-size ROS 2 CDR layouts of the flight format's messages, as numpy structured dtypes.

Every message the flight format writes has a constant size (a fixed ``frame_id`` and, for motor
outputs, a sequence whose length is fixed per flight), so a whole channel is one numpy array:
serialising is a structured-array fill and decoding is a ``view``. This is hand-written because
going through a per-message Python serialiser is two orders of magnitude slower (see
``benchmarks/bench_flightfile.py``); tests check every layout against ``mcap_ros2``'s decoder.

XCDR1 little-endian: a 4-byte encapsulation header (00 01 00 00), then fields aligned to their
size relative to the end of that header.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"
FRAME_ID = "base_link_frd"

_SEP = "=" * 80
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
_QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"


def _schema(main: str, *deps: tuple[str, str]) -> str:
    parts = [main]
    for name, text in deps:
        parts.append(f"{_SEP}\nMSG: {name}\n{text}")
    return "\n".join(parts)


_STD_DEPS = (("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME))

SCHEMAS: dict[str, str] = {
    "sensor_msgs/msg/Imu": _schema(
        "std_msgs/Header header\n"
        "geometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\n"
        "geometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\n"
        "geometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n",
        *_STD_DEPS,
        ("geometry_msgs/Quaternion", _QUATERNION),
        ("geometry_msgs/Vector3", _VECTOR3),
    ),
    "geometry_msgs/msg/Vector3Stamped": _schema(
        "std_msgs/Header header\ngeometry_msgs/Vector3 vector\n", *_STD_DEPS, ("geometry_msgs/Vector3", _VECTOR3)
    ),
    "geometry_msgs/msg/QuaternionStamped": _schema(
        "std_msgs/Header header\ngeometry_msgs/Quaternion quaternion\n",
        *_STD_DEPS,
        ("geometry_msgs/Quaternion", _QUATERNION),
    ),
    "propwatch_msgs/msg/ThrustSetpoint": _schema(
        "# Collective thrust command, normalised: 0 = none, 1 = all rotors at full output.\n"
        "std_msgs/Header header\nfloat32 thrust\n",
        *_STD_DEPS,
    ),
    "propwatch_msgs/msg/MotorOutputs": _schema(
        "# Normalised motor outputs in [0, 1], rotor 1 first (the vehicle's numbering).\n"
        "std_msgs/Header header\nfloat32[] outputs\n",
        *_STD_DEPS,
    ),
}


@dataclass(frozen=True)
class Layout:
    """A message type's CDR layout: ``dtype`` covers the whole payload, header included."""

    schema: str
    dtype: np.dtype

    @property
    def size(self) -> int:
        return self.dtype.itemsize


class _Builder:
    def __init__(self) -> None:
        self.names: list[str] = []
        self.formats: list[object] = []
        self.offsets: list[int] = []
        self.pos = 0

    def add(self, name: str, fmt: str, count: int = 1, align: int | None = None) -> None:
        item = np.dtype(fmt).itemsize
        a = align or item
        pad = (-(self.pos - 4)) % a if self.pos >= 4 else 0  # aligned after the 4-byte header
        self.pos += pad
        self.names.append(name)
        self.formats.append((fmt, (count,)) if count > 1 else fmt)
        self.offsets.append(self.pos)
        self.pos += item * count

    def header(self) -> None:
        frame = FRAME_ID.encode() + b"\x00"
        self.add("enc", "S4", align=1)
        self.add("sec", "<i4")
        self.add("nanosec", "<u4")
        self.add("frame_len", "<u4")
        self.add("frame", f"S{len(frame)}", align=1)

    def dtype(self) -> np.dtype:
        return np.dtype({"names": self.names, "formats": self.formats, "offsets": self.offsets, "itemsize": self.pos})


def _imu() -> np.dtype:
    b = _Builder()
    b.header()
    b.add("orientation", "<f8", 4)
    b.add("orientation_cov", "<f8", 9)
    b.add("gyro", "<f8", 3)
    b.add("gyro_cov", "<f8", 9)
    b.add("acc", "<f8", 3)
    b.add("acc_cov", "<f8", 9)
    return b.dtype()


def _vector3() -> np.dtype:
    b = _Builder()
    b.header()
    b.add("vector", "<f8", 3)
    return b.dtype()


def _quaternion() -> np.dtype:
    b = _Builder()
    b.header()
    b.add("quaternion", "<f8", 4)
    return b.dtype()


def _thrust() -> np.dtype:
    b = _Builder()
    b.header()
    b.add("thrust", "<f4")
    return b.dtype()


def _motors(n: int) -> np.dtype:
    b = _Builder()
    b.header()
    b.add("count", "<u4")
    b.add("outputs", "<f4", n)
    return b.dtype()


def layout(schema: str, n_motors: int = 0) -> Layout:
    """The fixed layout of ``schema`` (``n_motors`` sets the MotorOutputs sequence length)."""
    make = {
        "sensor_msgs/msg/Imu": _imu,
        "geometry_msgs/msg/Vector3Stamped": _vector3,
        "geometry_msgs/msg/QuaternionStamped": _quaternion,
        "propwatch_msgs/msg/ThrustSetpoint": _thrust,
    }
    if schema == "propwatch_msgs/msg/MotorOutputs":
        return Layout(schema, _motors(n_motors))
    return Layout(schema, make[schema]())


def new_messages(lay: Layout, stamps_ns: np.ndarray) -> np.ndarray:
    """A zeroed structured array of ``len(stamps_ns)`` messages with headers filled in."""
    msgs = np.zeros(stamps_ns.shape[0], dtype=lay.dtype)
    frame = FRAME_ID.encode() + b"\x00"
    msgs["enc"] = ENCAPSULATION
    msgs["sec"] = stamps_ns // 1_000_000_000
    msgs["nanosec"] = stamps_ns % 1_000_000_000
    msgs["frame_len"] = len(frame)
    msgs["frame"] = frame
    return msgs
