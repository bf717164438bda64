"""The paper's flight profile as seeded random pilot setpoints.

The flight is split in three equal parts (120 s flights: 40 s each, as in the paper's section
"Data acquisition"): hover with slight corrections; soft manoeuvres (roll and pitch under
5 degrees, yaw rate under 10 deg/s, gentle climbs and descents); aggressive manoeuvres (roll and
pitch around 20 degrees, yaw rate up to 50 deg/s, abrupt climbs and descents). A pilot holds
random stick targets for random times; targets are smoothed by a critically damped second-order
filter (the pilot's hand and PX4's stick shaping). Take-off and landing are not simulated: the
flight starts in hover.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal


@dataclass(frozen=True)
class Phase:
    name: str
    tilt_deg: tuple[float, float]  # range of |roll| and |pitch| targets
    yaw_rate_deg_s: float  # max |yaw rate| target
    vz_m_s: float  # max |vertical speed| target
    hold_s: tuple[float, float]  # how long each target is held
    active: float  # probability that a target is a manoeuvre rather than level
    smooth_s: float  # time constant of the smoothing


PHASES = (
    Phase("hover", (0.0, 1.0), 2.0, 0.1, (1.0, 3.0), 0.5, 0.4),
    Phase("soft", (1.0, 5.0), 10.0, 0.4, (1.5, 4.0), 0.7, 0.35),
    Phase("aggressive", (12.0, 22.0), 50.0, 1.0, (0.6, 2.0), 0.75, 0.08),
)


@dataclass(frozen=True)
class Setpoints:
    """Pilot setpoints at the controller rate, arrays (B, K): rad, rad, rad/s, m/s (NED, down +)."""

    roll: np.ndarray
    pitch: np.ndarray
    yaw_rate: np.ndarray
    vz: np.ndarray


def phase_index(k: int) -> np.ndarray:
    """Phase of each of ``k`` samples at ``fs``: equal thirds of the flight."""
    return np.minimum((np.arange(k) * 3) // max(k, 1), 2)


def _targets(rng: np.random.Generator, k: int, fs: float, phase: np.ndarray) -> np.ndarray:
    out = np.zeros((4, k))
    i = 0
    while i < k:
        ph = PHASES[int(phase[i])]
        n = max(1, int(rng.uniform(*ph.hold_s) * fs))
        lo, hi = ph.tilt_deg
        tilt = np.radians(rng.uniform(lo, hi, 2)) * rng.choice([-1.0, 1.0], 2)
        act = rng.random(4) < ph.active
        tilt = np.where(act[:2], tilt, 0.0)
        if ph.name == "aggressive" and act[0] and act[1]:
            tilt *= 0.75  # combined roll and pitch stay around 20 degrees in total
        yaw = np.radians(rng.uniform(-ph.yaw_rate_deg_s, ph.yaw_rate_deg_s)) * act[2]
        vz = rng.uniform(-ph.vz_m_s, ph.vz_m_s) * act[3]
        out[:, i : i + n] = np.array([tilt[0], tilt[1], yaw, vz])[:, None]
        i += n
    return out


#: Samples smoothed at a time (the filters' states carried), so no whole-flight temporaries pile up.
_SMOOTH_BLOCK = 1 << 16


def setpoints(rngs: list[np.random.Generator], k: int, fs: float) -> Setpoints:
    """Setpoints for one flight per generator, ``k`` samples at ``fs`` Hz."""
    phase = phase_index(k)
    arr = np.empty((4, len(rngs), k))
    for b, rng in enumerate(rngs):
        raw = _targets(rng, k, fs, phase)
        # Smoothing time constant per phase: each phase's samples come from its own filter, run
        # from rest at the flight's start up to the phase's end.
        for p_i, ph in enumerate(PHASES):
            where = np.flatnonzero(phase == p_i)
            if where.size == 0:
                continue
            lo, hi = int(where[0]), int(where[-1]) + 1
            a = np.exp(-1.0 / (ph.smooth_s * fs))
            num, den = [(1 - a) ** 2], [1.0, -2 * a, a * a]
            zi = np.zeros((4, 2))
            for s0 in range(0, hi, _SMOOTH_BLOCK):
                s1 = min(hi, s0 + _SMOOTH_BLOCK)
                y, zi = signal.lfilter(num, den, raw[:, s0:s1], axis=1, zi=zi)
                if s1 > lo:
                    arr[:, b, max(lo, s0) : s1] = y[:, max(lo, s0) - s0 :]
    return Setpoints(arr[0], arr[1], arr[2], arr[3])
