"""Quaternions (w, x, y, z; FRD body -> NED world) from the conventions of other logs.

Hand-written in numpy rather than with scipy.spatial.transform: importing scipy.spatial costs
about 0.6 s per process, more than reading a whole bag, and these are three formulas.
"""

from __future__ import annotations

import numpy as np

_H = np.sqrt(0.5)
#: ENU world -> NED world (swap x/y, flip z): 180 degrees about (1, 1, 0)/sqrt(2).
ENU_TO_NED = np.array([0.0, _H, _H, 0.0])
#: FRD body -> FLU body (flip y and z): 180 degrees about x.
FRD_TO_FLU = np.array([0.0, 1.0, 0.0, 0.0])


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p * q of (..., 4) w, x, y, z quaternions (broadcasting)."""
    pw, px, py, pz = np.moveaxis(np.asarray(p, dtype=np.float64), -1, 0)
    qw, qx, qy, qz = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def from_ros(xyzw: np.ndarray) -> np.ndarray:
    """ROS orientation (x, y, z, w; FLU body -> ENU world) -> (w, x, y, z) FRD body -> NED world,
    normalised (logged quaternions are unit only to float precision)."""
    q = np.asarray(xyzw, dtype=np.float64)[:, [3, 0, 1, 2]]
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    return multiply(multiply(ENU_TO_NED, q), FRD_TO_FLU)


def from_euler(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Aerospace Z-Y-X Euler angles (rad) -> (w, x, y, z)."""
    cr, sr = np.cos(np.asarray(roll) / 2), np.sin(np.asarray(roll) / 2)
    cp, sp = np.cos(np.asarray(pitch) / 2), np.sin(np.asarray(pitch) / 2)
    cy, sy = np.cos(np.asarray(yaw) / 2), np.sin(np.asarray(yaw) / 2)
    return np.column_stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
