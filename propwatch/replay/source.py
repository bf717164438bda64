"""The replay source: a flight's samples in log-time order, resampled online to the model's rate.

The online resampler gives bit for bit the grid and values of ``flight.slice(start, end)
.resample(fs, top_hz)``: the grid starts at the latest first sample of all streams, points are
``t0 + k / fs``, and each value is ``np.interp`` between the same two neighbouring samples, of
samples low-passed by the same causal filter (:mod:`propwatch.antialias`) with its state carried
from block to block. It only keeps the samples it still needs, so memory is bounded by the block
size, not the log.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from propwatch.antialias import low_pass
from propwatch.errors import InvalidValueError
from propwatch.flight import Flight, Stream, gaps_in, merge_gaps
from propwatch.hops import ACTIVITY_STREAMS, GROUND_KEY, ground_intervals

log = logging.getLogger(__name__)

#: Seconds of samples handed over at a time when streaming a Flight held in memory.
BLOCK_S = 10.0


class OnlineResampler:
    """Feed blocks of streams in time order; get uniform-grid ``(t, x)`` chunks of ``signals``.

    ``grid_streams`` are all the streams whose overlap defines the grid (as in
    :meth:`Flight.resample`); ``signals`` the ones interpolated, in output column order;
    ``top_hz`` and ``rates_hz`` (nominal rate of each signal) choose their low-pass filters.
    """

    def __init__(
        self,
        grid_streams: Iterable[str],
        signals: Iterable[str],
        fs: float,
        top_hz: float | None = None,
        rates_hz: Mapping[str, float] | None = None,
    ) -> None:
        if not fs > 0:
            raise InvalidValueError(f"sample rate must be positive, got {fs}")
        self.fs = float(fs)
        self.signals = tuple(signals)
        self.rates = dict(rates_hz or {})
        self._filters = {n: low_pass(n, self.rates[n], self.fs, top_hz) for n in self.signals if n in self.rates}
        self._gaps: list[np.ndarray] = []
        self.grid_streams = tuple(dict.fromkeys((*grid_streams, *self.signals)))
        self._t: dict[str, np.ndarray] = {}
        self._v: dict[str, np.ndarray] = {}
        self._first: dict[str, float] = {}
        self._last: dict[str, float] = {}
        self.t0: float | None = None
        self._k = 0  # next grid index

    def push(self, block: dict[str, Stream]) -> tuple[np.ndarray, np.ndarray] | None:
        """Add one block; return the grid points now computable (or None)."""
        for name in self.grid_streams:
            s = block.get(name)
            if s is None or len(s) == 0:
                continue
            if name in self.signals:
                # a gap may lie between the last sample of the previous block and this block's first
                times = s.t if name not in self._last else np.concatenate([[self._last[name]], s.t])
                found = gaps_in(times, self.rates.get(name, s.nominal_rate_hz))
                if found.shape[0]:
                    self._gaps.append(found)
                lp = self._filters.get(name)
                values = s.values if lp is None else lp(s.values)
                if name in self._t:
                    self._t[name] = np.concatenate([self._t[name], s.t])
                    self._v[name] = np.concatenate([self._v[name], values])
                else:
                    self._t[name], self._v[name] = s.t, values
            self._first.setdefault(name, float(s.t[0]))
            self._last[name] = float(s.t[-1])
        if self.t0 is None:
            if len(self._first) < len(self.grid_streams):
                return None
            self.t0 = max(self._first.values())
        ready = min(self._last.values())
        # the last grid index k with t0 + k / fs <= ready (checked with the grid's own arithmetic)
        k1 = int(math.floor((ready - self.t0) * self.fs)) + 1
        while k1 > self._k and self.t0 + (k1 - 1) / self.fs > ready:
            k1 -= 1
        while self.t0 + k1 / self.fs <= ready:
            k1 += 1
        return self._emit(k1)

    @property
    def gaps(self) -> np.ndarray:
        """The gaps (sorted, merged; see :func:`propwatch.flight.merge_gaps`) in the signals so
        far: every gap before the last grid point returned is in it."""
        return merge_gaps(*self._gaps)

    def finish(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The grid points left at the end of the stream (Flight.resample's end rule)."""
        if self.t0 is None:
            return None
        t1 = min(self._last.values())
        n = int(np.floor((t1 - self.t0) * self.fs + 1e-9)) + 1
        return self._emit(n)

    def _emit(self, k1: int) -> tuple[np.ndarray, np.ndarray] | None:
        if k1 <= self._k:
            return None
        assert self.t0 is not None
        t = self.t0 + np.arange(self._k, k1) / self.fs
        cols = []
        for name in self.signals:
            st, sv = self._t[name], self._v[name]
            for c in range(sv.shape[1]):
                cols.append(np.interp(t, st, sv[:, c]))
            # keep from the left neighbour of the next grid point on
            keep = max(0, int(np.searchsorted(st, self.t0 + k1 / self.fs, side="right")) - 1)
            self._t[name], self._v[name] = st[keep:], sv[keep:]
        self._k = k1
        return t, np.column_stack(cols)


@dataclass(frozen=True)
class SourceInfo:
    """What the replay knows about its input before reading the samples."""

    flight: Flight  # the whole flight, or (when streaming a file) only its first block
    streams: tuple[str, ...]
    rates_hz: dict[str, float]  # nominal rate of each stream (Stream.nominal_rate_hz)
    t_start: float
    t_end: float


def _flight_blocks(flight: Flight, start: float, end: float, block_s: float) -> Iterator[dict[str, Stream]]:
    t_start, t_end = max(start, flight.t_start), min(end, flight.t_end + 1.0)
    edges = np.append(np.arange(t_start, t_end, block_s), t_end)
    streams = flight.streams()
    for a, b in zip(edges[:-1], edges[1:]):
        last = b >= t_end
        yield {n: s.slice(a, end if last else b) for n, s in streams.items()}


def _file_blocks(path: Path, start: float, end: float) -> Iterator[dict[str, Stream]]:
    from propwatch.flightfile import iter_blocks

    for _, block in iter_blocks(path):
        yield {n: s.slice(start, end) for n, s in block.items()}


class FlightSource:
    """A flight (in memory, a propwatch .mcap flight file, or any log a converter reads) as
    blocks of samples in log-time order, between ``start`` and ``end`` (seconds, end excluded).

    ``stream_file=True`` streams an .mcap flight file block by block (bounded memory) instead of
    reading it whole; other formats are always converted in memory first. A Flight in memory is
    handed over in blocks of ``block_s`` seconds.
    """

    def __init__(
        self,
        flight: Flight | str | Path,
        start: float | None = None,
        end: float | None = None,
        stream_file: bool = False,
        block_s: float = BLOCK_S,
    ) -> None:
        self.block_s = float(block_s)
        self.start = -math.inf if start is None else float(start)
        self.end = math.inf if end is None else float(end)
        if not self.end > self.start:
            raise InvalidValueError(f"--end ({end} s) must be after --start ({start} s)")
        self.path: Path | None = None
        self._flight: Flight | None = None
        if isinstance(flight, Flight):
            self._flight = flight
            self.info = self._info_from_flight(flight)
            return
        from propwatch.converters import detect_format, read_log

        self.path = Path(flight)
        if stream_file and detect_format(self.path) == "mcap":
            self.info = self._info_from_file(self.path)
        else:
            self._flight = read_log(self.path)
            self.info = self._info_from_flight(self._flight)

    @staticmethod
    def _info_from_flight(flight: Flight) -> SourceInfo:
        streams = flight.streams()
        return SourceInfo(
            flight=flight,
            streams=tuple(streams),
            rates_hz={n: s.nominal_rate_hz for n, s in streams.items()},
            t_start=flight.t_start,
            t_end=flight.t_end,
        )

    @staticmethod
    def _info_from_file(path: Path) -> SourceInfo:
        from propwatch.flightfile import iter_blocks

        header, first = next(iter_blocks(path))
        flight = header.flight(first)
        rates = {n: s.nominal_rate_hz for n, s in first.items()}
        return SourceInfo(flight, tuple(header.streams), rates, header.t_start, header.t_end)

    def ground(self) -> np.ndarray:
        """The flight's :func:`~propwatch.hops.ground_intervals`: of the flight in memory, else
        those the file keeps, else found in one pass over the file's activity stream (a file
        written before flight files kept them)."""
        if self._flight is not None:
            return ground_intervals(self._flight)
        header_flight = self.info.flight
        if GROUND_KEY in header_flight.metadata:
            return ground_intervals(header_flight)
        name = next((n for n in ACTIVITY_STREAMS if n in self.info.streams), None)
        if name is None:
            return np.empty((0, 2))
        from propwatch.flightfile import iter_blocks

        assert self.path is not None
        parts = [b[name] for _, b in iter_blocks(self.path) if name in b]
        whole = Stream(np.concatenate([p.t for p in parts]), np.concatenate([p.values for p in parts]))
        return ground_intervals(replace(header_flight, **{**dict.fromkeys(header_flight.streams()), name: whole}))

    @property
    def streamed(self) -> bool:
        """True when a flight file is streamed block by block (``info.flight`` is its first block)."""
        return self._flight is None

    def blocks(self) -> Iterator[dict[str, Stream]]:
        """The samples between start and end, block by block, in log-time order."""
        if self._flight is not None:
            return _flight_blocks(self._flight, self.start, self.end, self.block_s)
        assert self.path is not None
        return _file_blocks(self.path, self.start, self.end)

    def grid(
        self, signals: tuple[str, ...], fs: float, top_hz: float | None = None,
        tap: Callable[[dict[str, Stream]], None] | None = None,
    ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """``(t, x, gaps)`` chunks of ``signals`` on the uniform ``fs`` grid, in order (IMU streams
        low-passed for bands up to ``top_hz``, as :meth:`Flight.resample`), with the gaps in the
        signals up to the chunk's end (:attr:`OnlineResampler.gaps`). ``tap`` gets every block
        before the chunks it completes."""
        rs = OnlineResampler(self.info.streams, signals, fs, top_hz, self.info.rates_hz)
        for block in self.blocks():
            if tap is not None:
                tap(block)
            out = rs.push(block)
            if out is not None:
                yield (*out, rs.gaps)
        out = rs.finish()
        if out is not None:
            yield (*out, rs.gaps)
