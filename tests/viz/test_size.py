"""Recording sizes against issue 21's targets: the real 75 s prop-13 log at most 4 MB, each of
the demo's two 60 s simulated flights at most half of 5 MB."""

from __future__ import annotations

import dataclasses

import numpy as np

from propwatch.flight import Stream

from .conftest import tone_flight

MB = 1_000_000


def _replay(flight, model, path) -> int:
    from propwatch.replay.engine import Replayer
    from propwatch.viz import RerunSink

    Replayer(flight, model, speed="max", sinks=[RerunSink(path)]).run()
    return path.stat().st_size


def test_the_real_prop13_logs_recording_is_at_most_4_mb(tiny_model, tmp_path):
    from conftest import data_file

    from propwatch.converters import read_log

    flight = read_log(data_file("ulog/f450_prop13_asym_0_15mm.ulg"))
    assert flight.duration > 70
    size = _replay(flight, tiny_model, tmp_path / "p13.rrd")
    assert size <= 4 * MB


def test_a_demo_like_60_s_flight_records_in_at_most_2_5_mb(tiny_model, tmp_path):
    """The demo's simulated flights: IMU at 222 Hz, commands and motor outputs at 333 Hz."""
    flight = tone_flight("asymmetric:0:15@1", seed=3, duration=60.0)
    t = np.arange(round(flight.duration * 333.0)) / 333.0
    commands = {
        k: Stream(t, np.column_stack([np.interp(t, s.t, v) for v in s.values.reshape(len(s.t), -1).T]).reshape(
            (len(t), *s.values.shape[1:])))
        for k, s in flight.streams().items() if k in ("torque", "thrust", "motors")
    }
    flight = dataclasses.replace(flight, **commands)
    size = _replay(flight, tiny_model, tmp_path / "demo-like.rrd")
    assert size <= 2.5 * MB
    assert size > 1.0 * MB, "the flight is not the demo's size: the check would prove nothing"


def test_raw_signals_cost_four_bytes_a_value_and_one_row_an_instant(tmp_path):
    """float32 values, and the signals logged at the same instants in one row (one row id and
    timestamp, about 15 bytes after compression, for all of them)."""
    from propwatch.viz import FlightRecording

    flight = tone_flight("none", duration=30.0)  # every signal at the same 222 Hz instants
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight)
    rec.finish()
    values = sum(s.values.size for k, s in flight.streams().items() if k != "attitude")  # 14 an instant
    rows = len(flight.acc.t)
    size = (tmp_path / "f.rrd").stat().st_size
    budget = 4 * values + 20 * rows + 200_000  # the vehicle, attitude and blueprint: < 200 kB
    assert size < budget < min(8 * values, 4 * values + 5 * 15 * rows)  # float64, or a row per signal, would not fit
