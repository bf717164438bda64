"""Hops: the stretches of a recording between a take-off and a landing.

A recording may hold several flights with ground time between them (CrazyPAD's: two hops with
about 5 s on the ground), and most logs begin before the take-off and end after the landing.
The vehicle is taken to be in the air while its activity level is above a quarter of its 90th
percentile, the level of hover-like flight: on the ground the motors are off or idle. The level
is the thrust command, else the mean motor output, else (an IMU-only log) the vibration of the
IMU: the rms of acc (else gyro) about its mean in blocks of ``BLOCK_S``, which falls tens of
times when the rotors stop. Short drops (under ``MERGE_S``) do not end a hop, and stretches
shorter than ``MIN_HOP_S`` are not hops.

No feature window may overlap the ground, nor ``EDGE_S`` either side of a take-off or a landing
inside the log (:func:`ground_intervals`): the spin-up, the touch-down's impact and the
spin-down are neither flight nor ground, and are unlike every window a model learns from. A
flight in the air from its first sample to its last (every simulated flight) loses nothing.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import numpy as np

from propwatch.errors import MissingSignalError
from propwatch.flight import Flight, Stream, merge_gaps

#: Fraction of the 90th percentile of thrust above which the vehicle is in the air.
AIRBORNE_FRACTION = 0.25
MERGE_S = 0.5
MIN_HOP_S = 2.0
#: The streams :func:`activity_level` reads, in the order it prefers them.
ACTIVITY_STREAMS = ("thrust", "motors", "acc", "gyro")
#: Seconds of the IMU's vibration blocks (an IMU-only log's activity level).
BLOCK_S = 0.25
#: Seconds no window may overlap either side of a take-off or landing inside the log.
EDGE_S = 1.5
#: The flight metadata key that keeps a recording's ground intervals (a flight file writes them,
#: so a replay streamed from the file knows them before its last block).
GROUND_KEY = "ground_s"


def activity_level(flight: Flight) -> Stream:
    """The stream hops are found on: thrust, else the mean of the motor outputs, else the IMU's
    vibration level (one sample per ``BLOCK_S`` block, at the block's middle)."""
    if flight.thrust is not None:
        return flight.thrust
    if flight.motors is not None:
        return Stream(flight.motors.t, np.nanmean(flight.motors.values, axis=1))
    imu = flight.acc if flight.acc is not None else flight.gyro
    if imu is None or len(imu) < 2:
        raise MissingSignalError(
            f"{flight.source.path or 'the flight'} has no thrust command, motor outputs or IMU: its hops cannot be found"
        )
    return vibration_level(imu)


def vibration_level(imu: Stream) -> Stream:
    """rms about the block mean of the logged axes of ``imu``, per ``BLOCK_S`` block of at least
    four samples (a block over a gap in the samples is empty and left out)."""
    x = imu.values[:, imu.logged]
    block = np.floor((imu.t - imu.t[0]) / BLOCK_S).astype(np.int64)
    n = np.bincount(block)
    full = np.flatnonzero(n >= 4)
    var = np.zeros(n.shape[0])
    for col in x.T:  # per-block variance from the block sums of x and x**2
        m = np.bincount(block, col, n.shape[0])[full] / n[full]
        var[full] += np.bincount(block, col * col, n.shape[0])[full] / n[full] - m * m
    level = np.sqrt(np.maximum(var[full], 0.0) / x.shape[1])
    return Stream(imu.t[0] + (full + 0.5) * BLOCK_S, level)


def _airborne(flight: Flight) -> tuple[Stream, np.ndarray]:
    s = activity_level(flight)
    level = s.values[:, 0]
    if level.shape[0] == 0:  # an IMU too short for one vibration block
        return s, np.zeros(0, dtype=bool)
    return s, level > AIRBORNE_FRACTION * _percentile_90(level)


def _percentile_90(x: np.ndarray) -> float:
    """``np.percentile(x, 90)`` (linear), by hand: np.percentile imports numpy.ma, which a flight
    file's writer (every convert) keeps out of its start-up."""
    v = np.sort(x)
    pos = 0.9 * (v.shape[0] - 1)
    lo = int(pos)
    hi = min(lo + 1, v.shape[0] - 1)
    return float(v[lo] + (pos - lo) * (v[hi] - v[lo]))


def hops(flight: Flight) -> list[tuple[float, float]]:
    """(start, end) seconds of each hop, in order."""
    s, on = _airborne(flight)
    return _hops(s, on)


def _hops(s: Stream, on: np.ndarray) -> list[tuple[float, float]]:
    if not on.any():
        return []
    # a run of airborne samples ends at a ground sample or where the samples stop for a while
    # (ground time already left out, see without_ground_time)
    apart = np.diff(s.t) > MERGE_S
    starts = np.flatnonzero(on & ~np.r_[False, on[:-1] & ~apart])
    ends = np.flatnonzero(on & ~np.r_[on[1:] & ~apart, False])
    spans = [[float(s.t[a]), float(s.t[b])] for a, b in zip(starts, ends, strict=True)]
    merged = [spans[0]]
    for a, b in spans[1:]:
        if a - merged[-1][1] < MERGE_S:
            merged[-1][1] = b
        else:
            merged.append([a, b])
    return [(a, b) for a, b in merged if b - a >= MIN_HOP_S]


def ground_intervals(flight: Flight) -> np.ndarray:
    """(k, 2) sorted, disjoint seconds that no feature window may overlap: the ground before,
    between and after the hops, widened by ``EDGE_S`` into each hop at a take-off or landing that
    the log holds. Those kept in the flight's metadata (:data:`GROUND_KEY`, found on the whole
    recording) when it has them; none when the flight has no hop to tell by, or no signal."""
    if GROUND_KEY in flight.metadata:
        return np.reshape(np.asarray(flight.metadata[GROUND_KEY], dtype=np.float64), (-1, 2))
    try:
        s, on = _airborne(flight)
    except MissingSignalError:
        return np.empty((0, 2))
    found = _hops(s, on)
    if not found:
        return np.empty((0, 2))
    first, last = flight.t_start, flight.t_end
    out = []
    if found[0][0] > first + MERGE_S:  # the log holds the first take-off
        out.append((first, found[0][0] + EDGE_S))
    out += [(b - EDGE_S, a + EDGE_S) for (_, b), (a, _) in pairwise(found)]
    if found[-1][1] < last - MERGE_S:  # and the last landing
        out.append((found[-1][1] - EDGE_S, last))
    return merge_gaps(np.asarray(out, dtype=np.float64).reshape(-1, 2))


def with_ground_intervals(flight: Flight) -> Flight:
    """The flight with its :func:`ground_intervals` kept in its metadata (so a slice or a block of
    it keeps those of the whole recording)."""
    if GROUND_KEY in flight.metadata:
        return flight
    return replace(flight, metadata={**flight.metadata, GROUND_KEY: ground_intervals(flight).tolist()})


def split(flight: Flight) -> list[Flight]:
    """One flight per hop (each keeps the recording's vehicle, label, source and metadata)."""
    found = hops(flight)
    return [
        replace(f, metadata={**f.metadata, "hop": {"index": i + 1, "of": len(found), "start_s": a, "end_s": b}})
        for i, (a, b) in enumerate(found)
        for f in [flight.slice(a, b + 1e-9)]
    ]


def without_ground_time(flight: Flight) -> Flight:
    """The flight with its samples outside the hops left out: a gap (:data:`propwatch.flight.GAP_S`)
    where the vehicle stood between two hops, so no feature window mixes ground and air.
    Unchanged with fewer than two hops."""
    found = hops(flight)
    if len(found) < 2:
        return flight
    flight = with_ground_intervals(flight)

    def keep(st: Stream | None) -> Stream | None:
        if st is None:
            return None
        m = np.zeros(len(st), dtype=bool)
        for a, b in found:
            m |= (st.t >= a) & (st.t <= b)
        return Stream(st.t[m], st.values[m])

    ground = flight.duration - sum(b - a for a, b in found)
    note = f"{ground:.1f} s on the ground before, between and after {len(found)} hops left out (no window spans it)"
    return replace(
        flight,
        **{n: keep(st) for n, st in flight.streams().items()},
        warnings=(*flight.warnings, note),
        metadata={**flight.metadata, "hops": [[a, b] for a, b in found]},
    )
