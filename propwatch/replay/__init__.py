"""Streaming replay of a flight through the detector: source -> clock -> window buffer ->
detector -> decision layer -> sinks."""

from propwatch.replay.events import Estimate, Event, Summary
from propwatch.replay.sinks import JsonlSink, Sink

__all__ = ["Estimate", "Event", "JsonlSink", "Sink", "Summary"]
