"""Spectral helpers for the simulator's tests."""

from __future__ import annotations

import numpy as np
from scipy.signal import welch


def acc_peak(flight, axis: int = 0, lo: float = 60.0, hi: float = 111.0) -> tuple[float, float]:
    """(frequency Hz, power (m/s^2)^2/Hz) of the strongest Welch bin of acc[axis] in [lo, hi]."""
    f, p = welch(flight.acc.values[:, axis], fs=222.0, nperseg=256)
    band = (f >= lo) & (f <= hi)
    i = int(np.argmax(p[band]))
    return float(f[band][i]), float(p[band][i])
