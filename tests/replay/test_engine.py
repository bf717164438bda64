import copy
import json

import numpy as np
import pytest
from conftest import data_file
from tone_flights import tone_flight

from propwatch.converters import read_log
from propwatch.errors import IncompatibleFlightError, InvalidValueError
from propwatch.flight import Flight
from propwatch.flightfile import write_flight
from propwatch.models.features import FeatureConfig
from propwatch.replay import FakeClock, JsonlSink, Replayer
from propwatch.replay.clock import Clock


class Recorder:
    """A sink that keeps what it is given and the clock's time at each estimate."""

    needs_samples = False

    def __init__(self, clock: Clock | None = None) -> None:
        self.clock = clock
        self.estimates, self.events, self.walls, self.summary, self.opened = [], [], [], None, None

    def open(self, flight, model):
        self.opened = flight

    def estimate(self, e):
        self.estimates.append(e)
        if self.clock is not None:
            self.walls.append(self.clock.now())

    def event(self, e):
        self.events.append(e)

    def close(self, summary):
        self.summary = summary

    def abort(self):
        pass


@pytest.fixture(scope="module")
def damaged():
    return tone_flight("asymmetric:0:15@1", seed=40, duration=12.0)


def test_replay_equals_batch_prediction(tiny_model, damaged):
    rec = Recorder()
    Replayer(damaged, tiny_model, clock=FakeClock(), speed="max", sinks=[rec]).run()
    batch = tiny_model.predict(damaged)
    assert len(rec.estimates) == len(batch) > 50
    np.testing.assert_array_equal([e.t for e in rec.estimates], batch.t_end)
    assert [e.index for e in rec.estimates] == list(range(len(batch)))
    # one window at a time vs all at once: the same numbers up to float32 BLAS summation order
    np.testing.assert_allclose([list(e.type_probs.values()) for e in rec.estimates], batch.type_probs, rtol=0, atol=1e-6)
    np.testing.assert_allclose([e.rotor_probs for e in rec.estimates], batch.rotor_probs, rtol=0, atol=1e-6)
    np.testing.assert_allclose([e.cut_sum_mm for e in rec.estimates], batch.cut_sum_mm, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(np.stack([e.features for e in rec.estimates]), batch.features, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("speed", [1.0, 4.0, 0.5])
def test_estimates_follow_log_time_at_speed(tiny_model, damaged, speed):
    clock = FakeClock(1000.0)
    rec = Recorder(clock)
    Replayer(damaged, tiny_model, clock=clock, speed=speed, sinks=[rec], end=6.0).run()
    t = np.array([e.t for e in rec.estimates])
    walls = np.array(rec.walls)
    grid_start = damaged.t_start  # the first grid sample: log time of wall 1000
    assert np.all(np.abs((walls - 1000.0) - (t - grid_start) / speed) < 1e-3)
    assert clock.waits == len(t)


def test_speed_max_never_waits(tiny_model, damaged):
    clock = FakeClock()
    rec = Recorder(clock)
    Replayer(damaged, tiny_model, clock=clock, speed="max", sinks=[rec]).run()
    assert clock.waits == 0 and set(rec.walls) == {0.0} and len(rec.walls) > 50


def test_seek_replays_only_the_range(tiny_model, damaged):
    rec = Recorder()
    Replayer(damaged, tiny_model, speed=None, sinks=[rec], start=3.0, end=8.0).run()
    batch = tiny_model.predict(damaged.slice(3.0, 8.0))
    np.testing.assert_array_equal([e.t for e in rec.estimates], batch.t_end)
    assert rec.estimates[0].t >= 3.0 + 255 / 222 - 1e-9 and rec.estimates[-1].t < 8.0


def test_damaged_flight_is_declared_and_healthy_is_not(tiny_model, damaged):
    rec = Recorder()
    s = Replayer(damaged, tiny_model, speed=None, sinks=[rec]).run()
    assert s.verdict == "damaged" and s.family == "sym_asym" and s.first_detected_s is not None
    assert rec.events[0].event == "damage_declared" and rec.summary == s
    healthy = Replayer(tone_flight("none", seed=41, duration=12.0), tiny_model, speed=None).run()
    assert healthy.verdict == "healthy" and healthy.rotor is None


def test_streamed_file_equals_flight_in_memory(tiny_model, damaged, tmp_path):
    from propwatch.flightfile import read_flight

    path = write_flight(damaged, tmp_path / "f.mcap")
    from_file, in_memory = Recorder(), Recorder()
    Replayer(path, tiny_model, speed=None, sinks=[from_file]).run()
    Replayer(read_flight(path), tiny_model, speed=None, sinks=[in_memory]).run()
    assert from_file.opened.duration < 10.5  # streamed: sinks got the first block only
    assert [e.t for e in from_file.estimates] == [e.t for e in in_memory.estimates]
    assert [e.type_probs for e in from_file.estimates] == [e.type_probs for e in in_memory.estimates]


def test_failed_replay_leaves_no_output(tiny_model, damaged, tmp_path):
    class Broken(Recorder):
        def estimate(self, e):
            if e.index == 5:
                raise RuntimeError("disk full")

    out = tmp_path / "r.jsonl"
    with pytest.raises(RuntimeError, match="disk full"):
        Replayer(damaged, tiny_model, speed=None, sinks=[JsonlSink(out), Broken()]).run()
    assert list(tmp_path.iterdir()) == []


def test_jsonl_from_a_replay(tiny_model, damaged, tmp_path):
    out = tmp_path / "r.jsonl"
    Replayer(damaged, tiny_model, speed=None, sinks=[JsonlSink(out)]).run()
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert lines[-1]["kind"] == "summary" and lines[-1]["verdict"] == "damaged"
    est = [d for d in lines if d["kind"] == "estimate"]
    assert len(est) == len(tiny_model.predict(damaged)) and all(d["latency_ms"] > 0 for d in est)


# ---- bad input ---------------------------------------------------------------------------------


def test_flight_without_the_models_signals(tiny_model, damaged):
    no_torque = Flight(acc=damaged.acc, gyro=damaged.gyro, thrust=damaged.thrust, vehicle=damaged.vehicle)
    with pytest.raises(IncompatibleFlightError, match="lacks torque") as exc:
        Replayer(no_torque, tiny_model)
    assert "acc,gyro,torque,thrust" in str(exc.value)


def test_flight_shorter_than_a_window(tiny_model, damaged):
    with pytest.raises(InvalidValueError, match="at least one window of 256 samples"):
        Replayer(damaged.slice(0.0, 1.0), tiny_model)
    with pytest.raises(InvalidValueError, match="between --start and --end"):
        Replayer(damaged, tiny_model, start=2.0, end=2.5)


def test_flight_logged_below_the_models_rate(tiny_model):
    slow = tone_flight("none", seed=1, duration=10.0, fs=100.0)
    with pytest.raises(IncompatibleFlightError, match="100.0 Hz, too low for features at 222 Hz"):
        Replayer(slow, tiny_model)


def test_model_trained_at_another_rate(tiny_model, damaged):
    other = copy.copy(tiny_model)
    other.feature_config = FeatureConfig(fs=500.0)
    with pytest.raises(IncompatibleFlightError, match="too low for features at 500 Hz"):
        Replayer(damaged, other)


def test_model_for_another_rotor_count(tiny_model, damaged):
    from dataclasses import replace

    from propwatch.vehicle import PRESETS

    hexa = replace(damaged, vehicle=PRESETS["hexa-x"])
    with pytest.raises(IncompatibleFlightError, match="4-rotor vehicle"):
        Replayer(hexa, tiny_model)


def test_a_sink_failing_to_close_leaves_the_other_outputs_discarded(tiny_model, damaged, tmp_path):
    class FailsOnClose(Recorder):
        def close(self, summary):
            raise OSError("no space left")

    out = tmp_path / "r.jsonl"
    with pytest.raises(OSError, match="no space"):
        Replayer(damaged, tiny_model, speed=None, sinks=[FailsOnClose(), JsonlSink(out)], end=3.0).run()
    assert list(tmp_path.iterdir()) == []


def test_rotors_are_reported_in_the_flights_numbering(tiny_model, damaged):
    from dataclasses import replace

    from propwatch.vehicle import PRESETS, rotor_map

    # paper-quad: 1 FR, 2 FL, 3 RL, 4 RR; px4-quad-x: 1 FR, 2 RL, 3 FL, 4 RR
    assert list(rotor_map(PRESETS["paper-quad"], PRESETS["px4-quad-x"]) + 1) == [1, 3, 2, 4]
    px4 = replace(damaged, vehicle=PRESETS["px4-quad-x"])
    paper, renumbered = Recorder(), Recorder()
    Replayer(damaged, tiny_model, speed=None, sinks=[paper], end=4.0).run()
    Replayer(px4, tiny_model, speed=None, sinks=[renumbered], end=4.0).run()
    for a, b in zip(paper.estimates, renumbered.estimates):
        assert b.rotor_probs == [a.rotor_probs[0], a.rotor_probs[2], a.rotor_probs[1], a.rotor_probs[3]]


def test_model_for_another_geometry_is_refused(tiny_model, damaged):
    from dataclasses import replace

    import numpy as np

    from propwatch.vehicle import Vehicle

    plus = Vehicle("plus-quad", np.array([[0.2, 0.0], [0.0, -0.2], [-0.2, 0.0], [0.0, 0.2]]), np.array([-1, 1, -1, 1]))
    with pytest.raises(IncompatibleFlightError, match="does not match"):
        Replayer(replace(damaged, vehicle=plus), tiny_model)


def test_real_ulog_is_converted_on_the_fly_and_replays_like_batch(tiny_model):
    path = data_file("ulog/f450_prop13_asym_0_15mm.ulg")
    rec = Recorder()
    Replayer(path, tiny_model, speed=None, sinks=[rec], start=20.0, end=30.0).run()
    batch = tiny_model.predict(read_log(path).slice(20.0, 30.0))
    np.testing.assert_array_equal([e.t for e in rec.estimates], batch.t_end)
    np.testing.assert_allclose([list(e.type_probs.values()) for e in rec.estimates], batch.type_probs, atol=1e-6)


def test_mcap_out_of_a_converted_log_is_the_flight_plus_results(tiny_model, tmp_path):
    from mcap.reader import make_reader

    from propwatch.flightfile import read_flight
    from propwatch.replay import McapSink

    path = data_file("ulog/f450_prop13_asym_0_15mm.ulg")
    out = tmp_path / "out.mcap"
    sink = McapSink(out, flight_file=path)
    assert sink.needs_samples  # a ULog cannot be copied as it is: the flight is written first
    Replayer(path, tiny_model, speed=None, sinks=[sink], start=10.0, end=14.0).run()
    back, original = read_flight(out), read_log(path)
    np.testing.assert_array_equal(back.acc.values, original.acc.values)
    with out.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["/propwatch/estimate"] == len(tiny_model.predict(original.slice(10.0, 14.0)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.mcap"]
