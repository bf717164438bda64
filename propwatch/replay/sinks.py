"""Where replay output goes. Every sink gets the same estimates, events and summary.

A sink implements :class:`Sink`. The engine calls ``open`` once before the first window,
``estimate`` for each window in order, ``event`` for each decision (right after the estimate
that triggered it) and ``close`` with the summary at the end. If the replay fails after
``open``, the engine calls ``abort()`` (file sinks delete their temporary file there, so a
failed run leaves no partial output) and never calls ``close``.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import IO, TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from propwatch.atomic import AtomicFile, atomic_write
from propwatch.errors import CorruptFileError, PropwatchError
from propwatch.replay.events import Estimate, Event, Summary

if TYPE_CHECKING:
    from rich.console import Console
    from rich.live import Live
    from rich.table import Table

    from propwatch.flight import Flight, Stream
    from propwatch.models.cascade import Cascade
    from propwatch.replay.source import SourceInfo

log = logging.getLogger(__name__)


@runtime_checkable
class Sink(Protocol):
    """Consumer of a replay's estimates, events and summary."""

    #: True when the sink needs the flight's samples (then a flight file is read whole; else it
    #: is streamed block by block and ``open`` gets only its first block).
    needs_samples: bool

    def open(self, flight: Flight, model: Cascade) -> None:
        """Called once before the first estimate with the flight being replayed and the model."""

    def estimate(self, e: Estimate) -> None:
        """One window's estimate, in replay order."""

    def event(self, e: Event) -> None:
        """A damage declared or cleared."""

    def close(self, summary: Summary) -> None:
        """The replay finished; write what is left and release resources."""

    def abort(self) -> None:
        """The replay failed after ``open``: discard partial output (``close`` is not called)."""


@runtime_checkable
class SampleSink(Sink, Protocol):
    """A sink that shows the samples of a streamed flight file without it being read whole
    (``needs_samples = False``): the engine opens it with :meth:`open_blocks` instead of ``open``
    and hands it every block as it reads them."""

    def open_blocks(self, info: SourceInfo, model: Cascade) -> None:
        """Instead of ``open`` for a streamed file: ``info.flight`` is its first block only,
        ``info.t_start`` / ``t_end`` the whole file's span."""

    def samples(self, block: Mapping[str, Stream]) -> None:
        """One block of samples (stream name -> Stream, the replayed range), in log-time order,
        the first one included, before the windows it completes."""


class JsonlSink:
    """JSON lines file: one object per estimate and event, the summary last (see README)."""

    needs_samples = False

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._file: AtomicFile | None = None
        self._fh: IO[str] | None = None

    def open(self, flight: Flight, model: Cascade) -> None:
        self._file = AtomicFile(self.path)
        self._fh = open(self._file.tmp, "w", encoding="utf-8")

    def _write(self, obj: dict) -> None:
        assert self._fh is not None, "JsonlSink used before open()"
        self._fh.write(json.dumps(obj, allow_nan=False) + "\n")

    def estimate(self, e: Estimate) -> None:
        self._write(e.to_dict())

    def event(self, e: Event) -> None:
        self._write(e.to_dict())

    def close(self, summary: Summary) -> None:
        self._write(summary.to_dict())
        assert self._file is not None and self._fh is not None
        self._fh.close()
        self._file.commit()
        self._file = self._fh = None
        log.info("wrote %s", self.path)

    def abort(self) -> None:
        if self._fh is not None:
            self._fh.close()
        if self._file is not None:
            self._file.discard()
        self._file = self._fh = None


# ---- console ----------------------------------------------------------------------------------


class ConsoleSink:
    """A rich live view (type and rotor probabilities, cut estimates, events) refreshed at most
    ``refresh_hz`` times a wall second, and a summary table with the verdict at the end."""

    needs_samples = False

    def __init__(self, console: Console | None = None, live: bool = True, refresh_hz: float = 8.0) -> None:
        from rich.console import Console as _Console

        self.console = console or _Console()
        self.live = live
        self.min_interval = 1.0 / refresh_hz
        self._live: Live | None = None
        self._last_draw = -math.inf
        self._latest: Estimate | None = None
        self._events: list[Event] = []
        self._latency: list[float] = []
        self._name = ""
        self._first_t: float | None = None
        self._stride_s: float | None = None

    def open(self, flight: Flight, model: Cascade) -> None:
        from rich.live import Live as _Live

        self._name = flight.source.path or "flight"
        self._stride_s = model.feature_config.stride / model.feature_config.fs
        self._first_t = None
        if self.live:
            self._live = _Live(console=self.console, auto_refresh=False, transient=True)
            self._live.start()

    def _view(self) -> Table:
        from rich.table import Table as _Table

        e = self._latest
        table = _Table(title=f"replay of {self._name}", show_header=False, box=None)
        table.add_column(justify="right", style="bold")
        table.add_column()
        if e is None:
            return table
        table.add_row("t", f"{e.t:8.2f} s   window {e.index}   latency {e.latency_ms:.2f} ms")
        for f, p in e.type_probs.items():
            table.add_row(f, f"{'#' * round(20 * p):<20} {p:5.2f}")
        if e.rotor_probs:
            table.add_row("rotors", "  ".join(f"{i + 1}:{p:.2f}" for i, p in enumerate(e.rotor_probs)))
            table.add_row("cut", f"sum {_fmt(e.cut_sum_mm)} mm, difference {_fmt(e.cut_diff_mm)} mm")
        if e.unfamiliar or e.change:
            table.add_row("unfamiliar" if e.unfamiliar else "change", e.change or "")
        for ev in self._events[-3:]:
            table.add_row("event", _event_text(ev))
        return table

    def estimate(self, e: Estimate) -> None:
        if self._first_t is None:
            self._first_t = e.t
        self._latest = e
        self._latency.append(e.latency_ms)
        if self._live is None:
            return
        now = time.perf_counter()
        if now - self._last_draw >= self.min_interval:
            self._live.update(self._view(), refresh=True)
            self._last_draw = now

    def event(self, e: Event) -> None:
        self._events.append(e)
        self.console.print(_event_text(e), markup=False, highlight=False)

    def close(self, summary: Summary) -> None:
        from rich.table import Table as _Table

        self._stop()
        table = _Table(title="replay summary")
        table.add_column("quantity")
        table.add_column("value", justify="right")
        lat = np.asarray(self._latency) if self._latency else np.zeros(1)
        rows = [
            ("verdict", summary.verdict),
            ("rotor", "-" if summary.rotor is None else str(summary.rotor)),
            ("family", summary.family or "-"),
            ("cut sum", f"{_fmt(summary.cut_sum_mm)} mm (std {_fmt(summary.cut_sum_std)})"
             + (f", {summary.beyond_training}" if summary.extrapolated else "")),
            ("cut difference", f"{_fmt(summary.cut_diff_mm)} mm (std {_fmt(summary.cut_diff_std)})"),
            ("first detected", "-" if summary.first_detected_s is None else f"{summary.first_detected_s:.2f} s"),
            ("detection delay", self._delay(summary)),
            ("windows", str(summary.n_windows)),
            ("damaged windows", f"{100 * summary.damaged_fraction:.1f} %"),
            ("unfamiliar windows", f"{100 * summary.unfamiliar_fraction:.1f} %"),
            ("largest change", summary.change or "-"),
            ("events", str(len(self._events))),
            ("latency p50 / p99", f"{np.percentile(lat, 50):.2f} / {np.percentile(lat, 99):.2f} ms"),
        ]
        for k, v in rows:
            table.add_row(k, v)
        self.console.print(table)
        self.console.print(summary.sentence(), markup=False, highlight=False)

    def _delay(self, summary: Summary) -> str:
        """First declaration after the first window's end (the earliest a detection can be)."""
        if summary.first_detected_s is None or self._first_t is None:
            return "-"
        delay = summary.first_detected_s - self._first_t
        return f"{delay:.2f} s after the first window (stride {1e3 * (self._stride_s or 0.0):.0f} ms)"

    def abort(self) -> None:
        self._stop()

    def _stop(self) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None


def _fmt(x: float | None) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.1f}"


def _event_text(e: Event) -> str:
    what = "damage declared" if e.event == "damage_declared" else "damage cleared"
    if e.rotor is None and e.family is None:
        return f"{e.t:8.2f} s  {what} (healthy-only model: no type, size or rotor)"
    return (
        f"{e.t:8.2f} s  {what}: rotor {e.rotor}, {e.family}, cut sum {_fmt(e.cut_sum_mm)} mm, "
        f"difference {_fmt(e.cut_diff_mm)} mm"
    )


# ---- MCAP -------------------------------------------------------------------------------------

_NO_FEATURES = np.empty(0)
ESTIMATE_TOPIC = "/propwatch/estimate"
EVENT_TOPIC = "/propwatch/event"
_STD = (
    "=" * 80 + "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    + "=" * 80 + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
)
ESTIMATE_SCHEMA = (
    "propwatch_msgs/msg/DamageEstimate",
    "# One detector window (stamp = window end). Probabilities of no damage, symmetric or\n"
    "# asymmetric cut, longitudinal cut; cut estimates in mm (NaN when none); rotor 1 first.\n"
    "std_msgs/Header header\nuint32 index\nfloat64 p_none\nfloat64 p_sym_asym\nfloat64 p_longitudinal\n"
    "float64 cut_sum_mm\nfloat64 cut_diff_mm\nfloat64[] rotor_probs\nfloat64 latency_ms\n" + _STD,
)
EVENT_SCHEMA = (
    "propwatch_msgs/msg/DamageEvent",
    "# A decision of the replay: event is damage_declared or damage_cleared; rotor 0 = unknown.\n"
    "std_msgs/Header header\nstring event\nuint8 rotor\nstring family\n"
    "float64 cut_sum_mm\nfloat64 cut_diff_mm\n" + _STD,
)


class McapSink:
    """A copy of the flight file with the estimates (``/propwatch/estimate``) and events
    (``/propwatch/event``) added as ROS 2 messages on the flight's own time base.

    ``flight_file`` is the input being replayed: a propwatch .mcap flight file is copied byte for
    byte with the new channels appended (:mod:`propwatch.replay.mcap_append`); for other inputs
    (or none) the flight is first written with :func:`propwatch.flightfile.write_flight`.
    """

    def __init__(self, path: str | os.PathLike[str], flight_file: str | os.PathLike[str] | None = None) -> None:
        self.path = Path(path)
        self.flight_file = Path(flight_file) if flight_file is not None and _is_flight_file(Path(flight_file)) else None
        self._flight: Flight | None = None
        self._estimates: list[Estimate] = []
        self._events: list[Event] = []

    @property
    def needs_samples(self) -> bool:
        """A propwatch flight file is copied as it is; anything else is written from the samples."""
        return self.flight_file is None

    def open(self, flight: Flight, model: Cascade) -> None:
        self._flight = flight
        self._estimates, self._events = [], []

    def estimate(self, e: Estimate) -> None:
        self._estimates.append(replace(e, features=_NO_FEATURES))  # ~300 bytes kept per window

    def event(self, e: Event) -> None:
        self._events.append(e)

    def close(self, summary: Summary) -> None:
        assert self._flight is not None, "McapSink used before open()"
        base = self.flight_file
        written: AtomicFile | None = None
        try:
            if base is None:  # written first, then copied with the results; never published
                from propwatch.flightfile import write_flight_to

                written = AtomicFile(self.path)
                with open(written.tmp, "wb") as f:
                    write_flight_to(self._flight, f)
                base = written.tmp
            with atomic_write(self.path, "wb") as out:
                self._copy_with_results(base, out, summary)
        finally:
            if written is not None:
                written.discard()
        log.info("wrote %s", self.path)

    def abort(self) -> None:
        self._estimates, self._events = [], []

    def _copy_with_results(self, base: Path, out: IO[bytes], summary: Summary) -> None:
        # mcap_ros2's own Writer uses this encoder factory; it is not re-exported publicly.
        from mcap_ros2._dynamic import serialize_dynamic

        from propwatch.flightfile import METADATA_NAME
        from propwatch.replay.mcap_append import NewChannel, append_channels

        t0_ns = _flight_t0_ns(base)
        enc_est = serialize_dynamic(*ESTIMATE_SCHEMA)[ESTIMATE_SCHEMA[0]]
        enc_ev = serialize_dynamic(*EVENT_SCHEMA)[EVENT_SCHEMA[0]]
        estimates = NewChannel(ESTIMATE_TOPIC, *ESTIMATE_SCHEMA)
        events = NewChannel(EVENT_TOPIC, *EVENT_SCHEMA)
        for e in self._estimates:
            ns = t0_ns + int(round(e.t * 1e9))
            msg = {
                "header": {"stamp": _stamp(ns), "frame_id": "base_link_frd"},
                "index": e.index,
                "p_none": e.type_probs["none"],
                "p_sym_asym": e.type_probs.get("sym_asym", math.nan),  # NaN: a healthy-only model has no type
                "p_longitudinal": e.type_probs.get("longitudinal", math.nan),
                "cut_sum_mm": e.cut_sum_mm,
                "cut_diff_mm": e.cut_diff_mm,
                "rotor_probs": list(e.rotor_probs),
                "latency_ms": e.latency_ms,
            }
            estimates.messages.append((ns, enc_est(msg)))
        for e in self._events:
            ns = t0_ns + int(round(e.t * 1e9))
            msg = {
                "header": {"stamp": _stamp(ns), "frame_id": "base_link_frd"},
                "event": e.event,
                "rotor": e.rotor or 0,
                "family": e.family or "",
                "cut_sum_mm": math.nan if e.cut_sum_mm is None else e.cut_sum_mm,
                "cut_diff_mm": math.nan if e.cut_diff_mm is None else e.cut_diff_mm,
            }
            events.messages.append((ns, enc_ev(msg)))
        meta = {f"{METADATA_NAME}_replay": {"summary": json.dumps(summary.to_dict()), "verdict": summary.sentence()}}
        append_channels(base, out, [estimates, events], meta)


def _is_flight_file(path: Path) -> bool:
    from propwatch.converters import detect_format

    try:
        return detect_format(path) == "mcap"
    except PropwatchError:  # not readable: the replay itself reports why
        return False


def _flight_t0_ns(path: Path) -> int:
    """The log time (ns) of flight time 0 in a propwatch flight file."""
    from mcap.reader import make_reader

    from propwatch.flightfile import METADATA_NAME

    with path.open("rb") as f:
        meta = next((m.metadata for m in make_reader(f).iter_metadata() if m.name == METADATA_NAME), None)
    if meta is None or "t0_ns" not in meta:
        raise CorruptFileError(f"{path} is not a propwatch flight file (no '{METADATA_NAME}' metadata with t0_ns)")
    return int(meta["t0_ns"])


def _stamp(ns: int) -> dict[str, int]:
    sec, nsec = divmod(ns, 1_000_000_000)
    return {"sec": sec, "nanosec": nsec}
