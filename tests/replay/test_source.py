import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.replay.source import FlightSource, OnlineResampler

from .helpers import irregular_flight

SIGNALS = ("acc", "gyro", "torque", "thrust")


def collect(source, signals=SIGNALS, fs=222.0):
    parts = list(source.grid(signals, fs))
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]), len(parts)


@pytest.mark.parametrize("block_s", [10.0, 0.37, 3.0])
def test_online_resampling_equals_batch_resample_bit_for_bit(block_s):
    flight = irregular_flight(25.0)
    t, x, n_parts = collect(FlightSource(flight, block_s=block_s))
    grid = flight.resample(222.0)
    assert n_parts > 1
    np.testing.assert_array_equal(t, grid.acc.t)
    np.testing.assert_array_equal(x, grid.signal_matrix(SIGNALS))


def test_seek_equals_batch_slice():
    flight = irregular_flight(25.0, seed=3)
    t, x, _ = collect(FlightSource(flight, start=4.2, end=17.9, block_s=2.0), ("gyro", "thrust"), 200.0)
    grid = flight.slice(4.2, 17.9).resample(200.0)
    np.testing.assert_array_equal(t, grid.acc.t)
    np.testing.assert_array_equal(x, grid.signal_matrix(("gyro", "thrust")))
    assert t[0] >= 4.2 and t[-1] < 17.9


def test_resampler_keeps_only_the_samples_it_needs():
    flight = irregular_flight(60.0)
    rs = OnlineResampler(flight.streams(), SIGNALS, 222.0)
    src = FlightSource(flight, block_s=1.0)
    held = []
    for block in src.blocks():
        rs.push(block)
        held.append(max(len(v) for v in rs._t.values()))
    assert max(held) < 2 * 310  # about one block of the fastest stream, not the whole flight


def test_grid_waits_for_every_stream():
    flight = irregular_flight(5.0)
    rs = OnlineResampler(flight.streams(), SIGNALS, 222.0)
    assert rs.push({"acc": flight.acc, "gyro": flight.gyro}) is None
    assert rs.push({"torque": flight.torque, "thrust": flight.thrust}) is None  # attitude still missing
    t, x = rs.push({"attitude": flight.attitude})
    np.testing.assert_array_equal(x, flight.resample(222.0).signal_matrix(SIGNALS)[: len(t)])


def test_end_before_start_is_refused():
    with pytest.raises(InvalidValueError, match="must be after --start"):
        FlightSource(irregular_flight(2.0), start=5.0, end=3.0)
