"""Spectral helpers for the simulator's tests."""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import welch


def acc_peak(flight, axis: int = 0, lo: float = 60.0, hi: float = 111.0) -> tuple[float, float]:
    """(frequency Hz, power (m/s^2)^2/Hz) of the strongest Welch bin of acc[axis] in [lo, hi]."""
    f, p = welch(flight.acc.values[:, axis], fs=222.0, nperseg=256)
    band = (f >= lo) & (f <= hi)
    i = int(np.argmax(p[band]))
    return float(f[band][i]), float(p[band][i])



def band_power(flight, lo: float, hi: float, axis: int = 0) -> float:
    """Mean Welch PSD of acc[axis] in [lo, hi] Hz."""
    f, p = welch(flight.acc.values[:, axis], fs=222.0, nperseg=256)
    band = (f >= lo) & (f <= hi)
    return float(p[band].mean())


def spectral_centroid(flight, lo: float = 70.0, hi: float = 100.0, axis: int = 0) -> float:
    """Power-weighted mean frequency (Hz) of acc[axis] in [lo, hi]: where the rotor peaks sit,
    robust to the bin-to-bin noise of a broad peak."""
    f, p = welch(flight.acc.values[:, axis], fs=222.0, nperseg=256)
    band = (f >= lo) & (f <= hi)
    return float((f[band] * p[band]).sum() / p[band].sum())


def rotor_hz(flight, rotor: int) -> float:
    """Mean speed (Hz) of a rotor from its logged motor output and the vehicle's ESC law
    (speed linear in the output between idle and full-throttle speed)."""
    p = flight.vehicle.params
    w_max = p["loaded_speed_ratio"] * p["kv_rpm_per_v"] * p["battery_v"] * 2 * math.pi / 60
    w_idle = p["idle_speed_ratio"] * w_max
    return (w_idle + (w_max - w_idle) * flight.motors.values[:, rotor - 1].mean()) / (2 * math.pi)
