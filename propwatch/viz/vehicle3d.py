"""The 3D vehicle: arms, rotor discs and their numbers from the Vehicle geometry, and its attitude.

The attitude is shown without its heading (roll and pitch only), so the front stays up the
screen and each rotor keeps its place in a camera fixed behind the vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from propwatch.flight import Flight, Stream
from propwatch.vehicle import Vehicle

#: Rotor discs sit this far above the arms (FRD: up is -z), metres.
ROTOR_HEIGHT = 0.03
#: Attitude is logged at about this rate (the viewer interpolates nothing): a film's frame rate,
#: smooth at real time for manoeuvres of a few hertz, and half the space of 50 Hz.
ATTITUDE_RATE_HZ = 25.0


def rotor_radius(vehicle: Vehicle) -> float:
    """Propeller radius: ``params['prop_radius_m']`` when given, else 40% of the closest rotor
    spacing (a 10-inch propeller on the 450 mm F450)."""
    if "prop_radius_m" in vehicle.params:
        return float(vehicle.params["prop_radius_m"])
    xy = vehicle.rotor_xy
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=2)
    return 0.4 * float(np.min(d[~np.eye(len(xy), dtype=bool)]))


def rotor_centers(vehicle: Vehicle) -> np.ndarray:
    """(n, 3) rotor hub positions in the body frame (FRD), metres."""
    n = vehicle.n_rotors
    return np.column_stack([vehicle.rotor_xy, np.full(n, -ROTOR_HEIGHT)])


def arm_strips(vehicle: Vehicle) -> list[np.ndarray]:
    """One line strip per arm, body centre to rotor hub (FRD)."""
    return [np.array([[0.0, 0.0, 0.0], [x, y, 0.0], [x, y, -ROTOR_HEIGHT]]) for x, y in vehicle.rotor_xy]


def extent(vehicle: Vehicle) -> float:
    """Half the vehicle's span (farthest hub plus a propeller radius), metres: what the camera
    frames and the marks are sized by."""
    return float(np.max(np.hypot(vehicle.rotor_xy[:, 0], vehicle.rotor_xy[:, 1]))) + rotor_radius(vehicle)


def label_positions(vehicle: Vehicle) -> np.ndarray:
    """(n, 3) where each rotor's text label goes: in front of a front rotor's disc, behind a rear
    one's (side rotors: beside it), so that from behind the text never covers the number."""
    c = rotor_centers(vehicle)
    x, y = c[:, 0], c[:, 1]
    side = np.abs(x) < 0.3 * np.hypot(x, y)
    step = 1.6 * rotor_radius(vehicle)
    return np.column_stack([x + np.where(side, 0.0, np.sign(x) * step), y + np.where(side, np.sign(y) * step, 0.0), c[:, 2]])


#: Seven-segment strokes (u right, v up, in units of the digit's width and height).
_SEGMENTS = {
    "a": ((0, 1), (1, 1)), "b": ((1, 1), (1, 0.5)), "c": ((1, 0.5), (1, 0)), "d": ((0, 0), (1, 0)),
    "e": ((0, 0), (0, 0.5)), "f": ((0, 0.5), (0, 1)), "g": ((0, 0.5), (1, 0.5)), "i": ((0.5, 0), (0.5, 1)),
}
_DIGITS = ("abcdef", "i", "abged", "abgcd", "fgbc", "afgcd", "afgedc", "abc", "abcdefg", "abfgcd")


def number_strokes(vehicle: Vehicle) -> list[np.ndarray]:
    """Line strips drawing each rotor's number on its disc (seven-segment digits, FRD metres),
    read from behind: the digits' tops point forward (+x) and they run left to right (+y).
    Text labels in Rerun have one small size; these scale with the view."""
    h = 0.9 * rotor_radius(vehicle)
    w, gap = 0.5 * h, 0.25 * h
    z = -ROTOR_HEIGHT - 0.006  # just above the disc
    strips = []
    for (cx, cy, _), number in zip(rotor_centers(vehicle), range(1, vehicle.n_rotors + 1)):
        text = str(number)
        left = cy - (len(text) * w + (len(text) - 1) * gap) / 2
        for k, ch in enumerate(text):
            u0 = left + k * (w + gap)
            for seg in _DIGITS[int(ch)]:
                (ua, va), (ub, vb) = _SEGMENTS[seg]
                strips.append(np.array([[cx + (va - 0.5) * h, u0 + ua * w, z], [cx + (vb - 0.5) * h, u0 + ub * w, z]]))
    return strips


def heading_free(q: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) x, y, z, w body FRD -> NED with the heading (ZYX yaw) taken out: the
    same roll and pitch, the nose pointing north. ``q_yaw^-1 * q``."""
    x, y, z, w = (q[:, i].astype(np.float64) for i in range(4))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    cw, sz = np.cos(yaw / 2), -np.sin(yaw / 2)  # the inverse heading rotation (0, 0, sz, cw)
    out = np.column_stack([cw * x - sz * y, cw * y + sz * x, cw * z + sz * w, cw * w - sz * z])
    return np.ascontiguousarray(out / np.linalg.norm(out, axis=1, keepdims=True), dtype=np.float32)


def rotor_labels(vehicle: Vehicle) -> list[str]:
    """``1 ccw``, ``2 cw`` ... in the vehicle's numbering."""
    return [f"{k + 1} {'cw' if s > 0 else 'ccw'}" for k, s in enumerate(vehicle.spin)]


def ring(center: np.ndarray, radius: float, n: int = 48) -> np.ndarray:
    """(n+1, 3) closed circle in the body's horizontal plane."""
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a), np.full(n + 1, center[2])])


def located_marks(center: np.ndarray, radius: float) -> list[np.ndarray]:
    """The declared rotor's marks (FRD): a ring around its disc and a pin standing over its hub,
    seen from any angle."""
    top = center + np.array([0.0, 0.0, -1.6 * radius])
    bottom = center + np.array([0.0, 0.0, -0.15 * radius])
    return [ring(center, 1.25 * radius), np.array([top, bottom])]


def attitude(flight: Flight) -> tuple[np.ndarray, np.ndarray, str]:
    """(t (N,), quaternions (N, 4) x, y, z, w body FRD -> NED, origin) at <= ATTITUDE_RATE_HZ.

    The log's attitude when present (``origin`` = ``log``), else the gyro integrated from level
    (``origin`` = ``integrated gyro``; it drifts, but shows the manoeuvres), else level.
    """
    if flight.attitude is not None:
        t, q = flight.attitude.t, flight.attitude.values  # w, x, y, z
        origin = "log"
    elif flight.gyro is not None:
        t, q = flight.gyro.t, _integrate(flight.gyro.t, flight.gyro.values)
        origin = "integrated gyro"
    else:  # a log without an IMU or attitude: the vehicle stays level
        t, q = np.array([flight.t_start, flight.t_end]), np.tile([1.0, 0.0, 0.0, 0.0], (2, 1))
        origin = "level (no IMU)"
    step = max(1, int(round(_rate(t) / ATTITUDE_RATE_HZ)))
    return (*_kept(t[::step], q[::step]), origin)


class AttitudeBlocks:
    """:func:`attitude` of a flight that comes block by block: :meth:`push` gives each block's
    ``(t, quaternions x, y, z, w)``. ``rates_hz``: the nominal rate of each of the flight's
    streams; ``span``: its first and last time (the level vehicle of a flight without an IMU or
    attitude, given by :meth:`level`)."""

    def __init__(self, rates_hz: Mapping[str, float], span: tuple[float, float]) -> None:
        self.stream: str | None
        if "attitude" in rates_hz:
            self.stream, self.origin = "attitude", "log"
        elif "gyro" in rates_hz:
            self.stream, self.origin = "gyro", "integrated gyro"
        else:
            self.stream, self.origin = None, "level (no IMU)"
        rate = (rates_hz.get(self.stream, 0.0) if self.stream else 0.0) or ATTITUDE_RATE_HZ
        self.step = max(1, round(rate / ATTITUDE_RATE_HZ))
        self.span = span
        self._seen = 0  # samples of the stream so far: every step-th from the first is kept
        self._q = (1.0, 0.0, 0.0, 0.0)
        self._t_last: float | None = None

    def level(self) -> tuple[np.ndarray, np.ndarray]:
        """The level vehicle over the span (a flight without an IMU or attitude)."""
        return _kept(np.array(self.span), np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)))

    def push(self, block: Mapping[str, Stream]) -> tuple[np.ndarray, np.ndarray]:
        """The kept samples of one block (none when it has no samples of the stream)."""
        s = block.get(self.stream) if self.stream else None
        if s is None or len(s) == 0:
            return np.zeros(0), np.zeros((0, 4), np.float32)
        if self.stream == "attitude":
            q = s.values
        else:
            q = _integrate(s.t, s.values, self._q, self._t_last)
            self._q = tuple(float(v) for v in q[-1])  # type: ignore[assignment]
            self._t_last = float(s.t[-1])
        first = (-self._seen) % self.step
        self._seen += len(s)
        return _kept(s.t[first :: self.step], q[first :: self.step])


def _kept(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit quaternions x, y, z, w (float32) of ``q`` w, x, y, z at ``t``."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return t, np.ascontiguousarray(q[:, [1, 2, 3, 0]], dtype=np.float32)


def _rate(t: np.ndarray) -> float:
    return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else ATTITUDE_RATE_HZ


def _integrate(
    t: np.ndarray, w: np.ndarray, q0: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0), t0: float | None = None
) -> np.ndarray:
    """Body rates (N, 3) rad/s -> quaternions (N, 4) w, x, y, z by exact per-step rotation, from
    ``q0`` at ``t0`` (default: level at ``t[0]``).

    A plain loop over floats: a cumulative quaternion product has no vectorised form in numpy or
    scipy, and this takes ~0.1 s for a 120 s flight at 222 Hz.
    """
    n = len(t)
    out = np.empty((n, 4))
    qw, qx, qy, qz = q0
    dt = np.diff(t, prepend=t[0] if t0 is None else t0)
    rx, ry, rz = (w[:, 0] * dt).tolist(), (w[:, 1] * dt).tolist(), (w[:, 2] * dt).tolist()
    for i in range(n):
        ax, ay, az = rx[i], ry[i], rz[i]
        angle = math.sqrt(ax * ax + ay * ay + az * az)
        if angle > 0.0:
            s = math.sin(angle / 2) / angle
            dw, dx, dy, dz = math.cos(angle / 2), ax * s, ay * s, az * s
            # q <- q * dq (body-frame increment)
            qw, qx, qy, qz = (
                qw * dw - qx * dx - qy * dy - qz * dz,
                qw * dx + qx * dw + qy * dz - qz * dy,
                qw * dy - qx * dz + qy * dw + qz * dx,
                qw * dz + qx * dy - qy * dx + qz * dw,
            )
        out[i] = (qw, qx, qy, qz)
    return out
