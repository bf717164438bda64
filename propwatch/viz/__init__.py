"""Rerun recordings of flights and replays: time series, spectra, the 3D vehicle, a blueprint."""

from propwatch.viz.recording import FlightRecording
from propwatch.viz.sink import RerunSink

__all__ = ["FlightRecording", "RerunSink"]
