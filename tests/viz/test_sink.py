"""RerunSink and FlightRecording failure paths: nothing partial is ever left behind."""

from __future__ import annotations

import pytest

from propwatch.errors import InvalidValueError
from propwatch.viz import FlightRecording, RerunSink

from .conftest import tone_flight


class Boom(Exception):
    pass


class FailingSink:
    """Raises on the n-th estimate."""

    needs_samples = False

    def __init__(self, n: int) -> None:
        self.n = n

    def open(self, flight, model) -> None:
        pass

    def estimate(self, e) -> None:
        if e.index == self.n:
            raise Boom("sink failed")

    def event(self, e) -> None:
        pass

    def close(self, summary) -> None:
        pass

    def abort(self) -> None:
        pass


def test_a_failed_replay_leaves_no_rrd_and_no_temporary_file(tmp_path, tiny_model):
    from propwatch.replay.engine import Replayer

    out = tmp_path / "x.rrd"
    flight = tone_flight("none", duration=4.0)
    with pytest.raises(Boom):
        Replayer(flight, tiny_model, speed="max", sinks=[RerunSink(out), FailingSink(3)]).run()
    assert list(tmp_path.iterdir()) == []


def test_an_output_under_a_file_is_one_clear_error(tmp_path, tiny_model):
    (tmp_path / "nope").write_text("x")
    with pytest.raises(InvalidValueError, match="nope is a file, not a folder"):
        RerunSink(tmp_path / "nope" / "x.rrd").open(tone_flight("none", duration=2.0), tiny_model)
    assert [p.name for p in tmp_path.iterdir()] == ["nope"]


def test_a_recording_needs_somewhere_to_go():
    with pytest.raises(InvalidValueError, match="file path or live"):
        FlightRecording()


def test_finish_before_start_is_an_error(tmp_path):
    with pytest.raises(Exception, match="not started"):
        FlightRecording(tmp_path / "x.rrd").finish()


def test_a_flight_alone_records_signals_and_vehicle_without_estimate_views(tmp_path):
    from propwatch.viz import entities as ent

    from .rrd import blueprint_texts, read, signal

    out = tmp_path / "f.rrd"
    flight = tone_flight("none", duration=3.0, motors=False)
    rec = FlightRecording(out)
    rec.start(flight)
    assert rec.finish() == out
    got = read(out)
    assert len(signal(got, flight, "acc")[0]) == len(flight.acc) and ent.VEHICLE in got and ent.ROTORS in got
    assert not any("motors" in e for e in got) and ent.TYPE_PROBS not in got
    assert len(signal(got, flight, "gyro")[0]) == len(flight.gyro)
    texts = blueprint_texts(out)
    assert "Gyro rad/s: x red y green z blue" in texts and "Flight" in texts
    assert not any(t.startswith("Type: ") for t in texts)


def test_live_without_a_viewer_or_display_is_one_clear_error_and_leaves_nothing(tmp_path, tiny_model, monkeypatch):
    from propwatch.errors import PropwatchError
    from propwatch.viz.recording import VIEWER_PORT, viewer_listening

    if viewer_listening(VIEWER_PORT):
        pytest.skip(f"a Rerun viewer is listening on port {VIEWER_PORT}; --live would connect to it")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    sink = RerunSink(tmp_path / "x.rrd", live=True)
    with pytest.raises(PropwatchError, match="no Rerun viewer is listening .*`rerun --web-viewer`"):
        sink.open(tone_flight("none", duration=2.0), tiny_model)
    assert list(tmp_path.iterdir()) == []


def test_view_records_a_flight_file_with_signals_and_vehicle(tmp_path):
    from propwatch.flightfile import write_flight
    from propwatch.viz import entities as ent
    from propwatch.viz.viewer import flight_rrd

    from .rrd import read, signal

    flight = tone_flight("asymmetric:0:15@1", duration=3.0)
    src = write_flight(flight, tmp_path / "f.mcap")
    got = read(flight_rrd(src, tmp_path / "f.rrd"))
    assert len(signal(got, flight, "acc")[0]) == len(flight.acc)
    assert ent.ROTORS in got and ent.TYPE_PROBS not in got


def test_a_real_px4_log_records_with_its_own_attitude(tmp_path):
    from conftest import data_file

    from propwatch.converters import read_log
    from propwatch.viz import entities as ent
    from propwatch.viz.viewer import flight_rrd

    from .rrd import read, signal

    path = data_file("ulog/f450_prop13_asym_0_15mm.ulg")
    got = read(flight_rrd(path, tmp_path / "f450.rrd"))
    flight = read_log(path)
    n_acc = len(signal(got, flight, "acc")[0])
    assert n_acc > 10_000 and len(signal(got, flight, "torque")[0]) > 10_000
    q = got[ent.VEHICLE].column("Transform3D:quaternion")
    assert len(q) > 1000 and len({tuple(row[0]) for row in q[:: len(q) // 10]}) > 5  # it moves
