"""A replay of a flight file writes its recording block by block: the same contents as a replay
of the flight in memory, and memory that does not grow with the flight's length."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from propwatch.flightfile import write_flight
from propwatch.replay.engine import Replayer
from propwatch.viz import RerunSink

from . import rrd
from .conftest import tone_flight


def _replay(source, model, out) -> None:
    Replayer(source, model, speed="max", sinks=[RerunSink(out)]).run()


@pytest.fixture(scope="module")
def both(tiny_model, tmp_path_factory):
    """One 25 s flight replayed from its file (streamed) and from memory (whole)."""
    d = tmp_path_factory.mktemp("stream")
    flight = tone_flight("asymmetric:0:15@1", seed=3, duration=25.0)
    path = write_flight(flight, d / "f.mcap")
    _replay(path, tiny_model, d / "file.rrd")
    _replay(flight, tiny_model, d / "memory.rrd")
    return rrd.read(d / "file.rrd"), rrd.read(d / "memory.rrd"), flight


def test_streamed_recording_holds_the_whole_flight(both):
    streamed, whole, flight = both
    assert set(streamed) == set(whole)
    for path in streamed:
        assert streamed[path].static.keys() == whole[path].static.keys(), path
        np.testing.assert_allclose(streamed[path].t, whole[path].t, atol=1e-6, err_msg=path)
    signals = [p for p in streamed if p.startswith("/signals/")]
    assert signals
    for path in signals:  # every sample of every raw signal, the last block's included
        a, b = streamed[path], whole[path]
        comp = next(iter(a.columns))
        np.testing.assert_allclose(np.array(a.column(comp), float), np.array(b.column(comp), float), rtol=1e-6)
    assert streamed[signals[0]].t[-1] == pytest.approx(flight.t_end, abs=1e-6)
    att_a = np.array(streamed["/world/vehicle"].column(next(iter(streamed["/world/vehicle"].columns))), float)
    att_b = np.array(whole["/world/vehicle"].column(next(iter(whole["/world/vehicle"].columns))), float)
    np.testing.assert_allclose(att_a, att_b, atol=1e-6)
    # the flight panel (with the rotor frequency found over the whole flight) and the spectrogram
    assert streamed["/flight"].static == whole["/flight"].static
    for path in ("/spectra/rotor", "/spectrogram/image", "/spectrogram/rotor"):
        assert streamed[path].static == whole[path].static, path


def _peak(source, model, out) -> int:
    tracemalloc.start()
    try:
        _replay(source, model, out)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_memory_does_not_grow_with_the_flight(tiny_model, tmp_path, monkeypatch):
    # estimates wait for a batch of FILE_BATCH windows: a smaller batch than either flight's
    # windows leaves only what grows with the flight
    monkeypatch.setattr("propwatch.viz.sink.FILE_BATCH", 32)
    short, long = (write_flight(tone_flight("none", seed=1, duration=d), tmp_path / f"{d:g}.mcap") for d in (15.0, 60.0))
    _replay(short, tiny_model, tmp_path / "warm.rrd")  # imports and caches
    peaks = [_peak(p, tiny_model, tmp_path / f"{p.stem}.rrd") for p in (short, long)]
    # a flight read whole (or sent whole) takes memory in proportion to its length: a flight 4x
    # as long must not take even 1.6x the memory
    assert peaks[1] < 1.6 * peaks[0], peaks
