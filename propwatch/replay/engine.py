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

from propwatch.errors import InvalidValueError, MissingSignalError, ModelError
from propwatch.flight import Flight
from propwatch.labels import FAMILIES
from propwatch.models.features import MIN_RATE_FRACTION
from propwatch.models.trim import TrimHistory
from propwatch.replay.buffer import WindowBuffer
from propwatch.replay.clock import Clock, Pacer, RealClock, parse_speed
from propwatch.replay.decision import DecisionConfig, DecisionLayer
from propwatch.replay.events import Estimate, Summary
from propwatch.replay.sinks import Sink
from propwatch.replay.source import FlightSource

if TYPE_CHECKING:
    from propwatch.models.cascade import Cascade, Predictions
    from propwatch.vehicle import Vehicle

log = logging.getLogger(__name__)

class Replayer:
    """Replays ``flight`` (a Flight, a propwatch .mcap flight file or any log a converter reads)
    through ``model`` at ``speed`` times the log's rate (None or ``"max"``: as fast as possible),
    between ``start`` and ``end`` seconds, feeding every sink.

    An .mcap flight file is streamed block by block (bounded memory) when every sink has
    ``needs_samples = False``; then ``Sink.open`` gets a Flight holding only the file's first
    block (with the whole file's vehicle, label, source and warnings). Otherwise the flight is
    read whole and sinks get all of it.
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
        stream = all(getattr(s, "needs_samples", True) is False for s in self.sinks)
        self.source = FlightSource(flight, start, end, stream_file=stream)
        self._check()

    @property
    def flight(self) -> Flight:
        """The flight handed to the sinks (see the class docstring)."""
        return self.source.info.flight

    def _check(self) -> None:
        """Refuse a model the flight cannot feed, before any sink opens."""
        cfg = self.model.feature_config
        info = self.source.info
        name = self.flight.source.path or (str(self.source.path) if self.source.path else "(in memory)")
        missing = [s for s in cfg.signals if s not in info.streams]
        if missing:
            raise MissingSignalError(
                f"flight {name} lacks {', '.join(missing)}, which the model needs "
                f"(model signals {','.join(cfg.signals)}; flight has {','.join(info.streams)})"
            )
        self.rotor_map = rotor_map(self.model.vehicle, self.flight.vehicle, name)
        rate = min(info.rates_hz[s] for s in cfg.signals)  # the rule of batch feature extraction
        if rate < MIN_RATE_FRACTION * cfg.fs:
            raise ModelError(
                f"flight {name} logs its signals at {rate:.1f} Hz but the model was trained at "
                f"{cfg.fs:g} Hz (needs at least {MIN_RATE_FRACTION * cfg.fs:.0f} Hz); use a model "
                "trained at this log's rate"
            )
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
        # One window is a tiny problem: BLAS/OpenMP thread pools only add hand-over latency
        # (measured 20 ms p50 with the default pools vs 0.35 ms with one thread on 2 busy cores).
        with threadpool_limits(limits=1):
            return self._run()

    def _run(self) -> Summary:
        cfg = self.model.feature_config
        buffer = WindowBuffer(cfg.window, cfg.stride, len(cfg.channels))
        decision = DecisionLayer(self.flight.vehicle.n_rotors, self.decision_config, self.model.trained_max_sum_mm)
        # the feature extractor builds its filter tables on first use: not a window's latency
        self.model.predict_windows(np.zeros((1, cfg.window, len(cfg.channels))))
        history = self.model.trim_history()  # the flight's torque commands, window after window
        opened: list[Sink] = []
        try:
            for s in self.sinks:
                s.open(self.flight, self.model)
                opened.append(s)
            pacer: Pacer | None = None
            index = 0
            for t, x in self.source.grid(cfg.signals, cfg.fs):
                if pacer is None:
                    pacer = Pacer(self.clock, self.speed, float(t[0]))
                for t_end, window in buffer.push(t, x):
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
                    f"({buffer.total} samples at {cfg.fs:g} Hz)"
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

    def _estimate(self, t_end: float, index: int, window: np.ndarray, history: TrimHistory | None) -> Estimate:
        """Run the model on one window; the latency is real wall time whatever the clock."""
        t0 = time.perf_counter()
        p = self.model.predict_windows(window[None], history=history)
        (est,) = estimates_from_predictions(p, np.array([t_end]), index, 0.0, self.rotor_map)
        return replace(est, latency_ms=(time.perf_counter() - t0) * 1e3)


#: Largest azimuth difference (degrees) at which a model's rotor and a flight's rotor match.
MAX_AZIMUTH_ERROR_DEG = 15.0


def rotor_map(model_vehicle: Vehicle, flight_vehicle: Vehicle, name: str = "the flight") -> np.ndarray:
    """``perm`` with flight rotor ``perm[k] + 1`` at the place of the model's rotor ``k + 1``.

    A model trained on one numbering (say the paper's quad) reports rotors in the flight's own
    numbering (say PX4 quad-x): rotors are matched by azimuth, and must spin the same way.
    """
    n_model, n_flight = model_vehicle.n_rotors, flight_vehicle.n_rotors
    if n_model != n_flight:
        raise ModelError(f"the model is for a {n_model}-rotor vehicle; flight {name} has {n_flight} rotors")
    az_m = np.degrees(np.arctan2(model_vehicle.rotor_xy[:, 1], model_vehicle.rotor_xy[:, 0]))
    az_f = np.degrees(np.arctan2(flight_vehicle.rotor_xy[:, 1], flight_vehicle.rotor_xy[:, 0]))
    diff = np.abs((az_m[:, None] - az_f[None, :] + 180.0) % 360.0 - 180.0)
    perm = np.argmin(diff, axis=1)
    ok = (
        np.unique(perm).size == n_model
        and diff[np.arange(n_model), perm].max() <= MAX_AZIMUTH_ERROR_DEG
        and np.array_equal(model_vehicle.spin, flight_vehicle.spin[perm])
    )
    if not ok:
        raise ModelError(
            f"the model's vehicle {model_vehicle.name!r} does not match flight {name}'s vehicle "
            f"{flight_vehicle.name!r} (rotor positions or spin directions differ); use a model "
            "trained for this vehicle"
        )
    return perm


def _abort(sinks: list[Sink]) -> None:
    """Let sinks that can discard their partial output do so; keep the original error."""
    for s in sinks:
        abort = getattr(s, "abort", None)
        if abort is not None:
            try:
                abort()
            except Exception:  # noqa: BLE001 - the replay's own error is the one to report
                log.exception("sink %r failed to abort", s)


def estimates_from_predictions(
    p: Predictions,
    t_end: np.ndarray,
    first_index: int = 0,
    latency_ms: float = 0.0,
    perm: np.ndarray | None = None,
) -> list[Estimate]:
    """One Estimate per row of a cascade's Predictions, window ``i`` ending at ``t_end[i]``;
    rotor probabilities renumbered by ``perm`` (see :func:`rotor_map`) when given."""
    rotor_probs = p.rotor_probs
    if perm is not None:
        rotor_probs = np.empty_like(p.rotor_probs)
        rotor_probs[:, perm] = p.rotor_probs
    out = []
    for i in range(p.type_probs.shape[0]):
        out.append(
            Estimate(
                t=float(t_end[i]),
                index=first_index + i,
                type_probs={f: float(p.type_probs[i, k]) for k, f in enumerate(FAMILIES)},
                cut_sum_mm=float(p.cut_sum_mm[i]),
                cut_diff_mm=float(p.cut_diff_mm[i]),
                rotor_probs=[float(v) for v in rotor_probs[i]],
                latency_ms=latency_ms,
                features=p.features[i],
                trim=None if p.trim is None else (float(p.trim[i, 0]), float(p.trim[i, 1]), float(p.trim[i, 2])),
            )
        )
    return out
