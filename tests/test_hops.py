"""Hops of a recording: found from the thrust, split into flights, or the ground time left out."""

from dataclasses import replace

import numpy as np
import pytest
from cli_helpers import assert_one_error_line, propwatch
from tone_flights import tone_flight

from propwatch.errors import MissingSignalError
from propwatch.flightfile import read_flight, write_flight
from propwatch.hops import EDGE_S, GROUND_KEY, ground_intervals, hops, split, without_ground_time

FS = 222.0
#: (seconds, thrust): ground, hop, ground, hop, ground as in a CrazyPAD recording
PHASES = ((2.0, 0.0), (8.0, 0.45), (5.0, 0.0), (8.0, 0.45), (2.0, 0.0))


def two_hop_flight():
    f = tone_flight("none", seed=7, duration=sum(d for d, _ in PHASES))
    level = np.concatenate([np.full(int(round(d * FS)), v) for d, v in PHASES])[: len(f.thrust)]
    level[int(5 * FS)] = 0.0  # a single low sample in the air does not end the hop
    return replace(f, thrust=replace(f.thrust, values=level[:, None] + 0.01 * np.sin(f.thrust.t)[:, None]))


def test_hops_are_found_from_the_thrust():
    found = hops(two_hop_flight())
    assert len(found) == 2
    np.testing.assert_allclose(found, [[2.0, 10.0], [15.0, 23.0]], atol=2 / FS)


def test_split_gives_one_flight_per_hop():
    parts = split(two_hop_flight())
    assert [p.metadata["hop"]["index"] for p in parts] == [1, 2]
    assert all(7.9 < p.duration < 8.1 for p in parts)
    assert all(np.sum(p.thrust.values < 0.3) <= 1 for p in parts)  # the one low sample in the air


def test_without_ground_time_leaves_a_gap_no_window_spans(tiny_model):
    f = without_ground_time(two_hop_flight())
    assert np.sum(f.thrust.values < 0.3) <= 1
    assert f.acc.gaps().shape == (1, 2) and f.acc.gaps()[0, 1] - f.acc.gaps()[0, 0] > 4.9
    assert any("on the ground" in w for w in f.warnings)
    # found on the whole recording: the take-offs and landings, though its ground samples are gone
    np.testing.assert_allclose(f.metadata[GROUND_KEY],
                               [[0, 2 + EDGE_S], [10 - EDGE_S, 15 + EDGE_S], [23 - EDGE_S, 25]], atol=0.02)
    t = tiny_model.predict(f).t_end
    span = (tiny_model.feature_config.window - 1) / FS
    assert not np.any((t - span < 15.0) & (t > 10.0))


def test_a_flight_without_thrust_motors_or_imu_has_no_hops():
    f = replace(tone_flight("none", seed=8, duration=3.0), thrust=None, acc=None, gyro=None)
    with pytest.raises(MissingSignalError, match="no thrust command, motor outputs or IMU"):
        hops(f)
    assert ground_intervals(f).shape == (0, 2)


def test_convert_split_flights(tmp_path):
    src = write_flight(two_hop_flight(), tmp_path / "rec.mcap")
    r = propwatch("convert", src, "-o", tmp_path / "out" / "rec.mcap", "--split-flights")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["rec_hop1.mcap", "rec_hop2.mcap"]
    assert read_flight(tmp_path / "out" / "rec_hop2.mcap").metadata["hop"]["of"] == 2
    ground = write_flight(replace(two_hop_flight(), thrust=replace(two_hop_flight().thrust, values=np.zeros((len(two_hop_flight().thrust), 1)))), tmp_path / "g.mcap")
    r = propwatch("convert", ground, "-o", tmp_path / "none" / "g.mcap", "--split-flights")
    assert_one_error_line(r, "no hop of at least 2 s")
    assert not (tmp_path / "none").exists() or not any((tmp_path / "none").iterdir())


def test_hops_of_a_flight_without_its_ground_time_are_the_same_hops():
    f = two_hop_flight()
    np.testing.assert_allclose(hops(without_ground_time(f)), hops(f))
    assert len(split(without_ground_time(f))) == 2
