"""The replay engine: source -> clock -> window buffer -> detector -> decision layer -> sinks."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from threadpoolctl import threadpool_limits

from propwatch.errors import InvalidValueError
from propwatch.flight import Flight, spans_gap
from propwatch.models.trim import FlightHistory
from propwatch.replay.buffer import WindowBuffer
from propwatch.replay.clock import Clock, Pacer, RealClock, parse_speed
from propwatch.replay.decision import DecisionConfig, DecisionLayer
from propwatch.replay.events import Estimate, Summary
from propwatch.replay.sinks import SampleSink, Sink
from propwatch.replay.source import FlightSource

if TYPE_CHECKING:
    from propwatch.models.cascade import Cascade, Predictions

log = logging.getLogger(__name__)

class Replayer:
    """Replays ``flight`` (a Flight, a propwatch .mcap flight file or any log a converter reads)
    through ``model`` at ``speed`` times the log's rate (None or ``"max"``: as fast as possible),
    between ``start`` and ``end`` seconds, feeding every sink.

    An .mcap flight file is streamed block by block (bounded memory) when every sink has
    ``needs_samples = False``; then ``Sink.open`` gets a Flight holding only the file's first
    block (with the whole file's vehicle, label, source and warnings), and a
    :class:`~propwatch.replay.sinks.SampleSink` is opened with ``open_blocks`` and gets every
    block. Otherwise the flight is read whole and sinks get all of it.
    """

    def __init__(
        self,
        flight: Flight | str | Path,
        model: Cascade,
        clock: Clock | None = None,
        speed: float | str | None = 1.0,
        sinks: Iterable[Sink] = (),
        start: float | None = None,
        end: float | None = None,
        decision: DecisionConfig | None = None,
    ) -> None:
        self.model = model
        self.clock = clock or RealClock()
        self.speed = parse_speed(speed)
        self.sinks = list(sinks)
        self.decision_config = decision or DecisionConfig()
        stream = not any(s.needs_samples for s in self.sinks)
        self.source = FlightSource(flight, start, end, stream_file=stream)
        self._check()

    @property
    def flight(self) -> Flight:
        """The flight handed to the sinks (see the class docstring)."""
        return self.source.info.flight

    def _check(self) -> None:
        """Refuse a model the flight cannot feed (the model's one compatibility check) or a range
        shorter than one window, before any sink opens."""
        cfg = self.model.feature_config
        info = self.source.info
        name = self.flight.source.path or (str(self.source.path) if self.source.path else "(in memory)")
        rates = {s: info.rates_hz[s] for s in info.streams}
        self.model.check_streams(self.flight.vehicle, rates, name, self.flight.absent_channels)
        lo = max(self.source.start, info.t_start)
        hi = min(self.source.end, info.t_end)
        n = int(math.floor(max(hi - lo, 0.0) * cfg.fs)) + 1 if hi > lo else 0
        if n < cfg.window:
            raise InvalidValueError(
                f"flight {name} has {max(hi - lo, 0.0):.2f} s to replay"
                f"{' between --start and --end' if math.isfinite(self.source.start) or math.isfinite(self.source.end) else ''}"
                f"; the model needs at least one window of {cfg.window} samples "
                f"({cfg.window / cfg.fs:.2f} s at {cfg.fs:g} Hz)"
            )

    def run(self) -> Summary:
        """Replay the whole range; return the summary (also given to every sink's ``close``)."""
        # One window is a tiny problem: BLAS/OpenMP thread pools only add hand-over latency.
        with threadpool_limits(limits=1):
            return self._run()

    def _run(self) -> Summary:
        cfg = self.model.feature_config
        buffer = WindowBuffer(cfg.window, cfg.stride, len(cfg.channels))
        decision = DecisionLayer(self.model.n_rotors_out(self.flight.vehicle), self.decision_config, self.model.trained_max_sum_mm)
        # the feature extractor builds its filter tables on first use: not a window's latency
        self.model.predict_windows(np.zeros((1, cfg.window, len(cfg.channels))))
        history = self.model.history()  # the flight's trim and novelty histories, window after window
        ground = self.source.ground()  # no window overlaps the ground or a take-off or landing
        opened: list[Sink] = []
        fed: list[SampleSink] = []  # sinks that take a streamed file's blocks
        try:
            for s in self.sinks:
                if self.source.streamed and isinstance(s, SampleSink):
                    s.open_blocks(self.source.info, self.model)
                    fed.append(s)
                else:
                    s.open(self.flight, self.model)
                opened.append(s)

            def tap(block: dict) -> None:
                for s in fed:
                    s.samples(block)

            pacer: Pacer | None = None
            t0 = 0.0
            index = cut = 0  # windows estimated; windows cut from the grid (those over a gap too)
            for t, x, gaps in self.source.grid(cfg.streams, cfg.fs, cfg.top_hz, tap if fed else None):
                x = cfg.columns_of(x)
                if pacer is None:
                    t0 = float(t[0])
                    pacer = Pacer(self.clock, self.speed, t0)
                for t_end, window in buffer.push(t, x):
                    start = t0 + (cut * cfg.stride) / cfg.fs  # the batch grid's arithmetic (Flight.resample)
                    cut += 1
                    span = (np.array([start]), np.array([t_end]))
                    if spans_gap(*span, gaps)[0] or spans_gap(*span, ground)[0]:
                        continue  # as FeatureConfig.gap_free: no window spans a gap or ground time
                    pacer.wait(t_end)
                    est = self._estimate(t_end, index, window, history)
                    index += 1
                    events = decision.update(est)
                    for s in opened:
                        s.estimate(est)
                    for ev in events:
                        for s in opened:
                            s.event(ev)
            if index == 0:
                raise InvalidValueError(
                    f"no complete {cfg.window}-sample window in the replayed range "
                    f"({buffer.total} samples at {cfg.fs:g} Hz"
                    + (f"; all {cut} windows span a gap in the signals or ground time)" if cut else ")")
                )
            summary = decision.summary()
        except BaseException:
            _abort(opened)
            raise
        for i, s in enumerate(opened):
            try:
                s.close(summary)
            except BaseException:
                _abort(opened[i + 1 :])
                raise
        return summary

    def _estimate(self, t_end: float, index: int, window: np.ndarray, history: FlightHistory) -> Estimate:
        """Run the model on one window; the latency is real wall time whatever the clock."""
        t0 = time.perf_counter()
        p = self.model.predict_windows(window[None], history=history, vehicle=self.flight.vehicle)
        (est,) = estimates_from_predictions(p, np.array([t_end]), index)
        return replace(est, latency_ms=(time.perf_counter() - t0) * 1e3)


def _abort(sinks: list[Sink]) -> None:
    """Let sinks that can discard their partial output do so; keep the original error."""
    for s in sinks:
        try:
            s.abort()
        except Exception:  # noqa: BLE001 - the replay's own error is the one to report
            log.exception("sink %r failed to abort", s)


def summarise(
    p: Predictions, decision: DecisionConfig | None = None, trained_max_sum_mm: dict[str, float] | None = None
) -> Summary:
    """The decision layer's summary of one flight's batch predictions (its rotor count is the
    predictions', none for a healthy-only model's)."""
    layer = DecisionLayer(p.rotor_probs.shape[1], decision, trained_max_sum_mm)
    for e in estimates_from_predictions(p, p.t_end):
        layer.update(e)
    return layer.summary()


def estimates_from_predictions(
    p: Predictions, t_end: np.ndarray, first_index: int = 0, latency_ms: float = 0.0
) -> list[Estimate]:
    """One Estimate per row of a cascade's Predictions, window ``i`` ending at ``t_end[i]``."""
    out = []
    for i in range(p.type_probs.shape[0]):
        out.append(
            Estimate(
                t=float(t_end[i]),
                index=first_index + i,
                type_probs={f: float(p.type_probs[i, k]) for k, f in enumerate(p.classes)},
                cut_sum_mm=float(p.cut_sum_mm[i]),
                cut_diff_mm=float(p.cut_diff_mm[i]),
                rotor_probs=[float(v) for v in p.rotor_probs[i]],
                latency_ms=latency_ms,
                features=p.features[i],
                trim=None if p.trim is None else (float(p.trim[i, 0]), float(p.trim[i, 1]), float(p.trim[i, 2])),
                unfamiliar=bool(p.unfamiliar is not None and p.unfamiliar[i]),
                change=p.change[i] if p.change is not None and p.change[i] else None,
            )
        )
    return out
