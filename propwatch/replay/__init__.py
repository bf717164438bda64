"""Streaming replay of a flight through the detector: source -> clock -> window buffer ->
detector -> decision layer -> sinks. ``Replayer(flight, model).run()`` gives a Summary."""

from propwatch.replay.clock import FakeClock, RealClock
from propwatch.replay.decision import DecisionConfig, DecisionLayer
from propwatch.replay.engine import Replayer
from propwatch.replay.events import Estimate, Event, Summary
from propwatch.replay.sinks import ConsoleSink, JsonlSink, McapSink, Sink

__all__ = [
    "ConsoleSink",
    "DecisionConfig",
    "DecisionLayer",
    "Estimate",
    "Event",
    "FakeClock",
    "JsonlSink",
    "McapSink",
    "RealClock",
    "Replayer",
    "Sink",
    "Summary",
]
