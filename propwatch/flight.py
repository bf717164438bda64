"""Flight: the one in-memory representation of a log.

Each stream has its own timestamps (float64 seconds from the log's start) and values in the
canonical units and frames (FRD body frame, SI units; commands normalised). ``acc`` and ``gyro``
are required; ``torque``, ``thrust``, ``motors`` and ``attitude`` are present when the log has them.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from propwatch.errors import InvalidValueError, MissingSignalError
from propwatch.labels import DamageLabel
from propwatch.vehicle import PRESETS, Vehicle

#: Stream name -> number of columns (None: one per rotor). ``thrust`` is stored as (N, 1).
STREAM_WIDTH: dict[str, int | None] = {
    "acc": 3,
    "gyro": 3,
    "torque": 3,
    "thrust": 1,
    "motors": None,
    "attitude": 4,
}
#: A stream has a gap where two consecutive samples are further apart than this many seconds or
#: this many of its nominal intervals, whichever is longer: a logging dropout, the ground time
#: cut out of a recording, the pause between an IMU batch sampler's bursts. Interpolation across
#: one is no signal, so no feature window spans it; single dropped samples and jitter are not gaps.
GAP_S = 0.1
GAP_INTERVALS = 10
#: The detector's signals and their channel names, in canonical order.
SIGNAL_CHANNELS: dict[str, tuple[str, ...]] = {
    "acc": ("acc_x", "acc_y", "acc_z"),
    "gyro": ("gyro_x", "gyro_y", "gyro_z"),
    "torque": ("torque_roll", "torque_pitch", "torque_yaw"),
    "thrust": ("thrust",),
}
SIGNALS = tuple(SIGNAL_CHANNELS)


@dataclass(frozen=True)
class Stream:
    """Samples of one signal: ``t`` (N,) seconds from the flight start, ``values`` (N, k)."""

    t: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        v = np.asarray(self.values)
        if v.ndim == 1:
            v = v[:, None]
        if v.dtype.kind != "f":
            v = v.astype(np.float64)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", v)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def rate_hz(self) -> float:
        """Mean sample rate (0 for fewer than two samples)."""
        if len(self) < 2 or self.t[-1] <= self.t[0]:
            return 0.0
        return float((len(self) - 1) / (self.t[-1] - self.t[0]))

    @cached_property  # asked for by the compatibility check, the resampler and the gap finder alike
    def nominal_rate_hz(self) -> float:
        """The rate the stream was logged at, which dropped samples and jitter do not lower: each
        interval counts as the whole number of median intervals nearest to it (at least one), and
        the rate is those counts over the duration (0 for fewer than two samples)."""
        if len(self) < 2 or self.t[-1] <= self.t[0]:
            return 0.0
        d = np.diff(self.t)
        median = _median(d)
        if median <= 0:
            return self.rate_hz
        return float(np.maximum(np.rint(d / median), 1.0).sum() / (self.t[-1] - self.t[0]))

    def check(self, name: str, width: int | None) -> None:
        if self.t.ndim != 1 or self.values.ndim != 2 or self.values.shape[0] != self.t.shape[0]:
            raise InvalidValueError(
                f"stream {name!r}: {self.t.shape} timestamps for values of shape {self.values.shape}"
            )
        if width is not None and self.values.shape[1] != width:
            raise InvalidValueError(f"stream {name!r}: expected {width} columns, got {self.values.shape[1]}")
        if len(self) == 0:
            raise InvalidValueError(f"stream {name!r} is empty")
        finite = np.isfinite(self.values)
        logged = finite.any(axis=0)  # a column of NaN only is an axis the log lacks (a partial IMU)
        if not np.all(np.isfinite(self.t)) or not logged.any() or not np.all(finite[:, logged]):
            raise InvalidValueError(f"stream {name!r} has non-finite values")
        if len(self) > 1 and np.any(np.diff(self.t) <= 0):
            i = int(np.argmax(np.diff(self.t) <= 0))
            raise InvalidValueError(
                f"stream {name!r}: timestamps not increasing at sample {i + 1} "
                f"({self.t[i]:.6f} s then {self.t[i + 1]:.6f} s)"
            )

    @property
    def logged(self) -> np.ndarray:
        """(k,) True for each column the log has (a column of NaN only is an axis it lacks)."""
        return np.isfinite(self.values).any(axis=0) if len(self) else np.ones(self.values.shape[1], dtype=bool)

    def gaps(self, rate_hz: float | None = None) -> np.ndarray:
        """(k, 2) times of the samples on either side of each gap (see ``GAP_S``); ``rate_hz``
        the nominal rate (measured when not given)."""
        rate = self.nominal_rate_hz if rate_hz is None else rate_hz
        return gaps_in(self.t, rate)

    def slice(self, start: float, end: float) -> Stream:
        i, j = np.searchsorted(self.t, [start, end], side="left")
        return Stream(self.t[i:j], self.values[i:j])

    def interp(self, t: np.ndarray) -> np.ndarray:
        """Linear interpolation at ``t`` (clamped at the ends), shape (len(t), k)."""
        out = np.empty((t.shape[0], self.values.shape[1]), dtype=np.float64)
        for c in range(self.values.shape[1]):
            out[:, c] = np.interp(t, self.t, self.values[:, c])
        return out


def _median(x: np.ndarray) -> float:
    """``np.median`` of a 1-D array by partition: ``np.median`` imports ``numpy.ma``, which
    nothing else on the convert path needs, at every process start."""
    k = x.shape[0] // 2
    if x.shape[0] % 2:
        return float(np.partition(x, k)[k])
    low, high = np.partition(x, [k - 1, k])[k - 1 : k + 1]
    return float((low + high) / 2.0)


def missing_axes(name: str, stream: Stream) -> list[str]:
    """The channels of signal stream ``name`` that the log lacks (``acc_x`` of a partial IMU)."""
    return [c for c, ok in zip(SIGNAL_CHANNELS[name], stream.logged) if not ok]


def gap_threshold_s(rate_hz: float) -> float:
    """The longest interval between two samples that is not a gap, at ``rate_hz``."""
    return max(GAP_S, GAP_INTERVALS / rate_hz) if rate_hz > 0 else np.inf


def gaps_in(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """(k, 2) times of the samples on either side of each gap in timestamps ``t``."""
    if t.shape[0] < 2:
        return np.empty((0, 2))
    i = np.flatnonzero(np.diff(t) > gap_threshold_s(rate_hz))
    return np.column_stack([t[i], t[i + 1]])


def merge_gaps(*gaps: np.ndarray) -> np.ndarray:
    """The union of gap intervals (each (k, 2)), sorted and merged where they overlap."""
    g = np.concatenate([np.reshape(x, (-1, 2)) for x in gaps]) if gaps else np.empty((0, 2))
    if g.shape[0] < 2:
        return g
    g = g[np.argsort(g[:, 0], kind="stable")]
    out = [g[0].copy()]
    for a, b in g[1:]:
        if a < out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append(np.array([a, b]))
    return np.array(out)


def spans_gap(start: np.ndarray, end: np.ndarray, gaps: np.ndarray) -> np.ndarray:
    """For spans ``[start, end]``: True where one overlaps the inside of a gap of ``gaps`` (sorted
    and merged, see :func:`merge_gaps`)."""
    start, end = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
    if gaps.shape[0] == 0:
        return np.zeros(start.shape, dtype=bool)
    i = np.searchsorted(gaps[:, 1], start, side="right")  # the first gap ending after the span starts
    inside = i < gaps.shape[0]
    return inside & (gaps[np.minimum(i, gaps.shape[0] - 1), 0] < end)


@dataclass(frozen=True)
class Source:
    """Where a flight came from."""

    path: str = ""
    format: str = ""
    converter: str = ""
    topics: dict[str, str] = field(default_factory=dict)  # stream -> topic/message used

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "format": self.format, "converter": self.converter, "topics": dict(self.topics)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Source:
        return cls(str(d.get("path", "")), str(d.get("format", "")), str(d.get("converter", "")), dict(d.get("topics", {})))


@dataclass(frozen=True)
class Flight:
    """One flight: canonical streams, vehicle, label, provenance, warnings and metadata."""

    acc: Stream | None = None  # None only in a log without an IMU (viewable, not analysable)
    gyro: Stream | None = None
    torque: Stream | None = None
    thrust: Stream | None = None
    motors: Stream | None = None
    attitude: Stream | None = None  # quaternion w, x, y, z (body FRD -> NED)
    start_time: float = 0.0  # absolute start, Unix seconds (0 when the log has none)
    vehicle: Vehicle = field(default_factory=lambda: PRESETS["paper-quad"])
    label: DamageLabel | None = None
    source: Source = field(default_factory=Source)
    warnings: tuple[str, ...] = ()
    metadata: dict[str, Any] = field(default_factory=dict)  # e.g. autopilot parameters

    def __post_init__(self) -> None:
        object.__setattr__(self, "warnings", tuple(self.warnings))
        for name, width in STREAM_WIDTH.items():
            s = getattr(self, name)
            if s is not None:
                s.check(name, self.vehicle.n_rotors if name == "motors" else width)
        if not self.streams():
            raise MissingSignalError("a flight needs at least one stream")
        if not np.isfinite(self.start_time):
            raise InvalidValueError("flight start time is not finite")
        if self.label is not None:
            self.vehicle.check_label(self.label)

    def streams(self) -> dict[str, Stream]:
        """The present streams by name, in canonical order."""
        return {n: s for n in STREAM_WIDTH if (s := getattr(self, n)) is not None}

    @property
    def signals(self) -> tuple[str, ...]:
        """The detector signals (acc, gyro, torque, thrust) this flight has."""
        return tuple(s for s in SIGNALS if getattr(self, s) is not None)

    @property
    def t_start(self) -> float:
        return min(float(s.t[0]) for s in self.streams().values())

    @property
    def t_end(self) -> float:
        return max(float(s.t[-1]) for s in self.streams().values())

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def require(self, signals: tuple[str, ...] | list[str]) -> None:
        """Raise MissingSignalError naming every signal in ``signals`` that is absent."""
        missing = [s for s in signals if getattr(self, s) is None]
        if missing:
            raise MissingSignalError(
                f"flight {self.source.path or '(in memory)'} lacks {', '.join(missing)} "
                f"(has {', '.join(self.signals)})"
            )

    def slice(self, start: float, end: float) -> Flight:
        """The part of the flight with start <= t < end (seconds from the log's start)."""
        if not end > start:
            raise InvalidValueError(f"empty time range: start {start} s, end {end} s")
        cut = {}
        for name, s in self.streams().items():
            part = s.slice(start, end)
            if len(part) == 0 and name in ("acc", "gyro"):
                raise InvalidValueError(
                    f"no {name} samples between {start:g} s and {end:g} s "
                    f"(flight spans {self.t_start:g}-{self.t_end:g} s)"
                )
            cut[name] = part if len(part) else None
        if all(v is None for v in cut.values()):
            raise InvalidValueError(f"no samples between {start:g} s and {end:g} s (flight spans {self.t_start:g}-{self.t_end:g} s)")
        return replace(self, **cut)

    def resample(self, fs: float, top_hz: float | None = None) -> Flight:
        """All streams on one uniform grid at ``fs`` Hz, by linear interpolation.

        The grid covers the time where every present stream has data (from the latest first
        sample to the earliest last one). Commands are interpolated linearly too, which is what
        the published feature code did at the sensor timestamps. With ``top_hz`` (the upper edge
        of the highest band) an IMU stream fast enough to fold onto the bands is low-passed
        first (:mod:`propwatch.antialias`).
        """
        from propwatch.antialias import low_pass

        if not fs > 0:
            raise InvalidValueError(f"sample rate must be positive, got {fs}")
        streams = self.streams()
        t0 = max(float(s.t[0]) for s in streams.values())
        t1 = min(float(s.t[-1]) for s in streams.values())
        n = int(np.floor((t1 - t0) * fs + 1e-9)) + 1
        if t1 <= t0 or n < 2:
            raise InvalidValueError("the flight's streams do not overlap in time; cannot resample")
        t = t0 + np.arange(n) / fs
        out = {}
        for name, s in streams.items():
            lp = low_pass(name, s.nominal_rate_hz, fs, top_hz)
            out[name] = Stream(t, (s if lp is None else Stream(s.t, lp(s.values))).interp(t))
        return replace(self, **out)

    def signal_matrix(self, signals: tuple[str, ...] | list[str] = SIGNALS) -> np.ndarray:
        """(N, channels) float64 of ``signals`` in canonical channel order; needs a uniform grid
        shared by those streams (see :meth:`resample`)."""
        self.require(signals)
        streams = [getattr(self, s) for s in signals]
        t = streams[0].t
        if any(s.t.shape != t.shape or not np.array_equal(s.t, t) for s in streams[1:]):
            raise InvalidValueError("signal_matrix needs streams on one grid: call resample(fs) first")
        return np.concatenate([s.values for s in streams], axis=1).astype(np.float64, copy=False)

    @property
    def absent_channels(self) -> tuple[str, ...]:
        """Channels of the present signal streams that the log lacks (``acc_x`` of a partial IMU)."""
        return tuple(c for name in SIGNALS if (s := getattr(self, name)) is not None for c in missing_axes(name, s))

    def describe(self) -> dict[str, Any]:
        """A JSON-ready summary: duration, streams with counts, nominal rates and gaps, vehicle, label,
        source, and the spans no feature window overlaps (ground time, take-offs and landings)."""
        from propwatch.hops import ground_intervals  # hops builds on this module
        return {
            "duration_s": round(self.duration, 6),
            "start_time": self.start_time,
            "streams": {
                name: {
                    "samples": len(s),
                    "columns": int(s.values.shape[1]),
                    **({"absent": missing_axes(name, s)} if name in SIGNAL_CHANNELS and not s.logged.all() else {}),
                    "rate_hz": round(s.nominal_rate_hz, 3),  # the logging rate: drops and gaps do not lower it
                    **({"gaps": int(g.shape[0])} if (g := s.gaps()).shape[0] else {}),
                    "t_start_s": round(float(s.t[0]), 6),
                    "t_end_s": round(float(s.t[-1]), 6),
                }
                for name, s in self.streams().items()
            },
            "vehicle": self.vehicle.name,
            "rotors": self.vehicle.n_rotors,
            "label": str(self.label) if self.label is not None else None,
            "source": self.source.to_dict(),
            "warnings": list(self.warnings),
            "metadata": self.metadata,
            "ground_s": ground_intervals(self).round(3).tolist(),
        }
