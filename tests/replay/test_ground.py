"""No feature window overlaps the ground or the seconds around a take-off or landing, found from
the thrust or (an IMU-only log) from the IMU's vibration, in batch prediction and a replay alike."""

import json
from dataclasses import replace

import numpy as np
import pytest
from cli_helpers import assert_one_error_line, propwatch
from tone_flights import tone_flight

from propwatch import flightfile
from propwatch.errors import InvalidValueError
from propwatch.flight import Flight, Stream
from propwatch.flightfile import read_flight, write_flight
from propwatch.hops import EDGE_S, GROUND_KEY, ground_intervals, hops
from propwatch.replay import FakeClock, Replayer

from .test_engine import Recorder

TAKE_OFF, LANDING = 3.0, 16.0


def landed(flight: Flight, take_off: float = TAKE_OFF, landing: float = LANDING, thrust: bool = True) -> Flight:
    """``flight`` standing before ``take_off`` and after ``landing``: the IMU's vibration a few
    hundredths of the air's, rising and falling over half a second, the thrust command at zero
    (or no thrust command: an IMU-only log)."""

    def quiet(s: Stream) -> Stream:
        gain = np.clip(np.minimum(s.t - take_off, landing - s.t) / 0.5 + 1.0, 0.03, 1.0)[:, None]
        mean = s.values.mean(axis=0)
        return replace(s, values=mean + (s.values - mean) * gain)

    th = None
    if thrust:
        th = replace(flight.thrust, values=np.where(((flight.thrust.t > take_off) & (flight.thrust.t < landing))[:, None],
                                                    flight.thrust.values, 0.0))
    return replace(flight, acc=quiet(flight.acc), gyro=quiet(flight.gyro), thrust=th,
                   torque=flight.torque if thrust else None)


@pytest.fixture(scope="module")
def flight():
    return landed(tone_flight("asymmetric:0:15@1", seed=51, duration=20.0))


@pytest.mark.parametrize("thrust", [True, False])
def test_hops_and_ground_from_thrust_or_from_the_imu_alone(thrust):
    f = landed(tone_flight("none", seed=52, duration=20.0), thrust=thrust)
    ((a, b),) = hops(f)
    assert abs(a - TAKE_OFF) < 0.4 and abs(b - LANDING) < 0.4
    g = ground_intervals(f)
    np.testing.assert_allclose(g, [[f.t_start, a + EDGE_S], [b - EDGE_S, f.t_end]])


def test_a_flight_in_the_air_throughout_loses_nothing():
    f = tone_flight("none", seed=53, duration=10.0)
    assert ground_intervals(f).shape == (0, 2)
    assert ground_intervals(replace(f, thrust=None, torque=None)).shape == (0, 2)


def test_batch_windows_keep_off_the_ground_and_its_edges(tiny_model, flight):
    batch = tiny_model.predict(flight)
    cfg = tiny_model.feature_config
    starts = batch.t_end - (cfg.window - 1) / cfg.fs
    assert starts.min() >= TAKE_OFF + EDGE_S - 0.4 and batch.t_end.max() <= LANDING - EDGE_S + 0.4
    everything = tiny_model.predict(replace(flight, metadata={GROUND_KEY: []}))  # nothing left out
    assert len(everything) > len(batch) + 2 * (TAKE_OFF + EDGE_S) * cfg.fs / cfg.stride - 2


def test_replay_skips_the_same_windows_as_batch(tiny_model, flight, tmp_path, monkeypatch):
    batch = tiny_model.predict(flight)
    path = write_flight(flight, tmp_path / "landed.mcap")
    assert read_flight(path).metadata[GROUND_KEY] == ground_intervals(flight).tolist()
    monkeypatch.setattr(flightfile, "with_ground_intervals", lambda f: f)  # as a file written before
    old = write_flight(flight, tmp_path / "old.mcap")
    assert GROUND_KEY not in read_flight(old).metadata
    for source in (flight, path, old):  # in memory, streamed with the key, streamed found in a pass
        rec = Recorder()
        Replayer(source, tiny_model, clock=FakeClock(), speed="max", sinks=[rec]).run()
        np.testing.assert_array_equal([e.t for e in rec.estimates], batch.t_end)


def test_a_flight_too_short_in_the_air_for_a_window(tiny_model, tiny_model_file, tmp_path):
    f = landed(tone_flight("none", seed=54, duration=9.0), take_off=2.0, landing=5.5)  # 3.5 s up, 0.5 s kept
    with pytest.raises(InvalidValueError, match="in the air"):
        tiny_model.predict(f)
    with pytest.raises(InvalidValueError, match="ground time"):
        Replayer(f, tiny_model, clock=FakeClock(), speed="max", sinks=[Recorder()]).run()
    path = write_flight(f, tmp_path / "short.mcap")
    r = propwatch("scan", path, "--model", tiny_model_file, "--csv", tmp_path / "out.csv")
    assert r.returncode == 2 and "in the air" in (tmp_path / "out.csv").read_text()  # the failed row says why
    r = propwatch("replay", path, "--model", tiny_model_file, "--speed", "max", "--jsonl", tmp_path / "out.jsonl")
    assert_one_error_line(r, "ground time")
    assert not (tmp_path / "out.jsonl").exists()


def test_info_says_where_no_window_goes(flight, tmp_path):
    path = write_flight(flight, tmp_path / "landed.mcap")
    r = propwatch("info", path, "--json")
    assert r.returncode == 0, r.stderr
    (a0, b0), (a1, b1) = json.loads(r.stdout)["ground_s"]
    assert a0 == pytest.approx(flight.t_start, abs=1e-3) and b0 == pytest.approx(TAKE_OFF + EDGE_S, abs=0.4)
    assert a1 == pytest.approx(LANDING - EDGE_S, abs=0.4) and b1 == pytest.approx(flight.t_end, abs=1e-3)
    r = propwatch("info", path)
    assert r.returncode == 0 and f"(no window): {a0:.2f}-{b0:.2f} s, {a1:.2f}-{b1:.2f} s" in r.stdout
