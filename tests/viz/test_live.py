"""--live: the viewer gets each signal up to the replay's clock and a spectrogram that grows."""

from __future__ import annotations

import struct

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from propwatch.viz import FlightRecording, RerunSink, recording, sink
from propwatch.viz import entities as ent

from .conftest import tone_flight
from .rrd import TIMELINE, read


@pytest.fixture(scope="module")
def live(tiny_model, tmp_path_factory):
    """A replay streamed as to a live viewer, the stream caught in a file in the order it is sent."""
    from propwatch.replay.engine import Replayer

    out = tmp_path_factory.mktemp("live") / "live.rrd"
    flight = tone_flight("asymmetric:0:15@1", seed=2, duration=6.0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(FlightRecording, "_live_sink", staticmethod(lambda rec: rr.FileSink(out)))
        mp.setattr(recording, "LIVE_SPECTROGRAM_S", 0.0)
        mp.setattr(sink, "LIVE_FLUSH_S", 0.0)  # a send per window, as from a slow replay
        Replayer(flight, tiny_model, speed="max", sinks=[RerunSink(live=True)]).run()
    return flight, out


def _times(chunk) -> np.ndarray:
    return np.array([td.total_seconds() for td in chunk.to_record_batch().to_pydict()[TIMELINE]])


def test_signals_are_sent_up_to_the_replay_clock_not_the_whole_flight_first(live):
    flight, out = live
    signals = ent.signal_slots(flight.streams())["acc"].entity
    sent, checked = 0, 0
    for chunk in RrdReader(out).stream():
        if chunk.is_static:
            continue
        if chunk.entity_path == signals:
            sent += chunk.num_rows
        elif chunk.entity_path == ent.TYPE_PROBS:
            t = _times(chunk).max()
            # every sample up to this estimate has been sent, none after it
            assert sent == np.searchsorted(flight.acc.t, t + 1e-6, side="right")  # times stored in ns
            checked += 1
    assert checked > 10
    assert sent == len(flight.acc.t)


def test_the_spectrogram_grows_with_the_flight(live):
    _, out = live
    widths = []
    for chunk in RrdReader(out).stream():
        if chunk.entity_path != ent.SPECTROGRAM_IMAGE or chunk.is_static:
            continue
        blobs = chunk.to_record_batch().to_pydict().get("EncodedImage:blob", [])
        widths += [struct.unpack(">I", bytes(b[0][16:20]))[0] for b in blobs if b]
    assert len(widths) > 5
    # one size throughout (a viewer refuses a stream of images whose size changes): the flight's
    assert len(set(widths)) == 1
    final = read(out)[ent.SPECTROGRAM_IMAGE].static["EncodedImage:blob"][0]
    assert struct.unpack(">I", bytes(final[16:20]))[0] == widths[0]
    # and the columns filled grow: count the columns past the gap colour in each image
    filled = [_filled_columns(b) for b in _blobs(out)]
    assert filled == sorted(filled) and filled[0] < filled[-1] <= widths[0]


def _blobs(out) -> list[bytes]:
    blobs = []
    for chunk in RrdReader(out).stream():
        if chunk.entity_path == ent.SPECTROGRAM_IMAGE and not chunk.is_static:
            blobs += [bytes(b[0]) for b in chunk.to_record_batch().to_pydict().get("EncodedImage:blob", []) if b]
    return blobs


def _filled_columns(png: bytes) -> int:
    """Columns of the spectrogram's first pixel row that are not the gap colour (index 255)."""
    import zlib

    w = struct.unpack(">I", png[16:20])[0]
    pos, data = 8, b""
    while pos < len(png):
        n = struct.unpack(">I", png[pos : pos + 4])[0]
        if png[pos + 4 : pos + 8] == b"IDAT":
            data += png[pos + 8 : pos + 8 + n]
        pos += 12 + n
    first_row = np.frombuffer(zlib.decompress(data)[1 : 1 + w], np.uint8)
    return int((first_row != 255).sum())


def test_nothing_reaches_past_the_window_being_sent(live):
    """A viewer following the newest data stays at the replay's clock: no entity sends rows
    beyond the next window's estimate (the flight's end would drag the time cursor there)."""
    _, out = live
    chunks = [(c.entity_path, _times(c).max()) for c in RrdReader(out).stream() if not c.is_static and c.num_rows]
    estimates = [t for path, t in chunks if path == ent.TYPE_PROBS]
    bound, seen = estimates[0], 0
    for path, t in chunks:
        if path == ent.TYPE_PROBS:
            seen += 1
            bound = estimates[seen] if seen < len(estimates) else np.inf  # the flight's tail at the end
            continue
        assert t <= bound + 1e-6, path


def test_a_live_viewer_gets_the_windows_of_each_half_second_in_one_send(monkeypatch):
    """Each send costs a chunk per view: windows are grouped by wall-clock time, not sent one
    by one, and none waits longer than LIVE_FLUSH_S for the next window to send it."""
    clock = {"t": 0.0}
    monkeypatch.setattr(sink.time, "monotonic", lambda: clock["t"])
    sent: list[int] = []

    class Recording:
        def add_estimates(self, batch):
            sent.append(len(batch))

    s = RerunSink(live=True)
    s._recording = Recording()
    s._flushed = 0.0
    for i in range(20):
        clock["t"] = 0.144 * (i + 1)  # windows of the paper's stride at speed 1
        s.estimate(object())
    assert sent == [4, 4, 4, 4, 4]  # 0.576 s of windows each: the first window past 0.5 s sends them
    assert max(sent) * 0.144 <= sink.LIVE_FLUSH_S + 0.144
