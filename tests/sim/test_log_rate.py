"""The simulated logger at any rate: means over each logging interval, the 1/rev line where a
logger at that rate puts it (aliased below Nyquist), the 222 Hz log as before."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import welch

from propwatch.errors import InvalidValueError
from propwatch.sim import simulate
from propwatch.sim.sensors import PHYS_HZ, IntervalMeans, px4_average


def test_interval_means_are_the_loggers_block_means_fed_in_any_chunks() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(9 * 400, 2))
    at_222 = IntervalMeans(PHYS_HZ / 9, x.shape[0], 2)
    for lo in range(0, x.shape[0], 1000):  # chunks that cut logging intervals
        at_222.feed(x[lo : lo + 1000])
    np.testing.assert_allclose(at_222.means(), px4_average(x), rtol=0, atol=1e-12)
    other = IntervalMeans(100.0, x.shape[0], 2)
    other.feed(x[:1234])
    other.feed(x[1234:])
    edges = other.edges
    want = np.stack([x[a:b].mean(axis=0) for a, b in zip(edges[:-1], edges[1:])])
    np.testing.assert_allclose(other.means(), want, rtol=0, atol=1e-12)


def _acc_x_peak(flight, lo: float, hi: float) -> float:
    """The strongest acc-x frequency in [lo, hi] Hz over the hover (the flight's first third)."""
    fs = flight.acc.nominal_rate_hz
    hover = flight.acc.values[: len(flight.acc) // 3, 0]
    f, p = welch(hover, fs=fs, nperseg=int(fs))
    band = (f >= lo) & (f <= hi)
    return float(f[band][np.argmax(p[band])])


def test_the_rotor_line_is_where_a_logger_at_that_rate_puts_it() -> None:
    """The rotors' 1/rev lines (80-92 Hz at hover) are seen at their frequency at 1 kHz and
    aliased to 100 - f at 100 Hz; the log rate is the one asked for."""
    fast = simulate("f450", "asymmetric:0:15@1", duration=20.0, seed=3, log_rate=1000.0)
    slow = simulate("f450", "asymmetric:0:15@1", duration=20.0, seed=3, log_rate=100.0)
    assert abs(fast.acc.nominal_rate_hz - 1000.0) < 0.5 and abs(slow.acc.nominal_rate_hz - 100.0) < 0.5
    line = _acc_x_peak(fast, 70.0, 100.0)
    assert 80.0 < line < 92.0
    assert 8.0 <= _acc_x_peak(slow, 5.0, 30.0) <= 20.0
    assert fast.metadata["simulator"]["log_hz"] == 1000.0


def test_the_222_hz_log_is_unchanged_and_bad_rates_are_refused() -> None:
    a = simulate("f450", "symmetric:10:10@2", duration=5.0, seed=4)
    b = simulate("f450", "symmetric:10:10@2", duration=5.0, seed=4, log_rate=222.0)
    assert np.array_equal(a.acc.values, b.acc.values) and np.array_equal(a.acc.t, b.acc.t)
    for bad in (5.0, 5000.0, float("nan")):
        with pytest.raises(InvalidValueError, match="the simulator logs at 20 to 1998 Hz"):
            simulate("f450", None, duration=5.0, log_rate=bad)
