"""Moving a flight's damage to another rotor: the Vehicle's symmetries, or the paper's rotation.

``symmetry`` uses the isometry that carries the damaged rotor onto the target rotor with spins
consistent (``Vehicle.symmetries``): acceleration (a polar vector) transforms by R, angular rate
and torque (axial vectors) by det(R) R. ``rotation`` is what the paper did: rotate every vector
about z by the angle between the rotors, which keeps the yaw sign even where the target rotor
spins the other way. Thrust is a scalar and never changes.

What moves with the damage is the flight's deviation from the vehicle's healthy mean signal
(``trim``): the torque commands that hold a centre of mass off centre or twisted arms belong to
the airframe, not to the damaged rotor, so a copy keeps them where they are
(``benchmarks/check_models.py --only symmetry`` compares the copies with real rotor-2 flights).
"""

from __future__ import annotations

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.flight import SIGNAL_CHANNELS
from propwatch.labels import DamageLabel
from propwatch.vehicle import Vehicle, rot_z

AUGMENTS = ("symmetry", "rotation", "none")
_POLAR = ("acc",)
_AXIAL = ("gyro", "torque")


def rotor_transform(vehicle: Vehicle, src: int, dst: int, method: str) -> tuple[np.ndarray, float]:
    """(R (3, 3), axial sign) carrying damage on rotor ``src`` to rotor ``dst`` (1-based)."""
    n = vehicle.n_rotors
    if not (1 <= src <= n and 1 <= dst <= n):
        raise InvalidValueError(f"rotor numbers must be 1..{n} for vehicle {vehicle.name!r}, got {src} -> {dst}")
    if method == "symmetry":
        sym = vehicle.symmetries
        m = sym[dst - 1].matrix @ sym[src - 1].matrix.T
        return m, float(np.sign(np.linalg.det(m)))
    if method == "rotation":
        a = np.arctan2(vehicle.rotor_xy[:, 1], vehicle.rotor_xy[:, 0])
        return rot_z(float(a[dst - 1] - a[src - 1])), 1.0
    raise InvalidValueError(f"unknown augmentation {method!r}: use one of {', '.join(AUGMENTS)}")


def transform_signals(matrix: np.ndarray, signals: tuple[str, ...], r: np.ndarray, axial_sign: float) -> np.ndarray:
    """Apply (R, axial sign) to an (N, C) signal matrix whose columns follow ``signals`` (groups,
    or single IMU axes such as ``acc_z``). A vector with only some of its axes is transformed when
    R maps those axes onto themselves (the z-preserving symmetries carry z onto z); otherwise the
    symmetry would need an axis the flight lacks, and it is refused."""
    out = np.array(matrix, dtype=np.float64, copy=True)
    channels = [c for s in signals for c in SIGNAL_CHANNELS.get(s, (s,))]
    for group in (*_POLAR, *_AXIAL):
        axes = [k for k, c in enumerate(SIGNAL_CHANNELS[group]) if c in channels]
        if not axes:
            continue
        cols = [channels.index(SIGNAL_CHANNELS[group][k]) for k in axes]
        others = [k for k in range(3) if k not in axes]
        if others and np.any(np.abs(r[np.ix_(axes, others)]) > 1e-9):
            names = ", ".join(SIGNAL_CHANNELS[group][k] for k in axes)
            raise InvalidValueError(
                f"augmentation needs all of {group}'s axes to move {names} to another rotor; train on all three, "
                "on the axes a symmetry keeps (z), or with --augment none"
            )
        scale = axial_sign if group in _AXIAL else 1.0
        out[:, cols] = scale * (matrix[:, cols] @ r[np.ix_(axes, axes)].T)
    return out


def healthy_trim(matrices: list[np.ndarray]) -> np.ndarray | None:
    """The vehicle's healthy mean signal (C,): the mean over every sample of its healthy
    flights' (N, C) signal matrices; None without healthy flights."""
    return np.concatenate(matrices).mean(axis=0) if matrices else None


def augment(
    matrix: np.ndarray,
    signals: tuple[str, ...],
    vehicle: Vehicle,
    label: DamageLabel,
    method: str,
    trim: np.ndarray | None = None,
) -> list[tuple[np.ndarray, DamageLabel]]:
    """The flight itself plus one copy per other rotor (nothing added for ``none``).

    A healthy flight's copies are healthy flights seen through each symmetry, so they are
    kept (more healthy data of the same vehicle); damage moves to the target rotor. ``trim``
    (C,), from :func:`healthy_trim`, stays fixed in every copy; None transforms the whole signal.
    """
    if method not in AUGMENTS:
        raise InvalidValueError(f"unknown augmentation {method!r}: use one of {', '.join(AUGMENTS)}")
    out = [(matrix, label)]
    if method == "none":
        return out
    src = label.rotor if label.damaged else 1
    if src is None or not 1 <= src <= vehicle.n_rotors:
        raise InvalidValueError(f"label {label} names rotor {src}, but vehicle {vehicle.name!r} has {vehicle.n_rotors}")
    fixed = np.zeros(matrix.shape[1]) if trim is None else np.asarray(trim, dtype=np.float64)
    moving = matrix - fixed
    for dst in range(1, vehicle.n_rotors + 1):
        if dst == src:
            continue
        r, sign = rotor_transform(vehicle, src, dst, method)
        out.append((transform_signals(moving, signals, r, sign) + fixed, label.on_rotor(dst)))
    return out
