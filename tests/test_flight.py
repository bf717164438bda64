import numpy as np
import pytest

from propwatch.errors import InvalidValueError, MissingSignalError
from propwatch.flight import Flight, Stream, _median


def _flight(n=500, fs=250.0, **kw):
    t = np.arange(n) / fs
    return Flight(acc=Stream(t, np.column_stack([t, 2 * t, 3 * t])), gyro=Stream(t, np.ones((n, 3))), **kw)


def test_resample_interpolates_linearly_on_the_common_span():
    t_cmd = np.arange(0.1, 1.9, 1 / 50)
    f = _flight(torque=Stream(t_cmd, np.column_stack([t_cmd, -t_cmd, 0 * t_cmd])))
    r = f.resample(222.0)
    assert r.acc.t[0] == pytest.approx(0.1) and r.acc.t[-1] <= t_cmd[-1] + 1e-12
    np.testing.assert_allclose(np.diff(r.acc.t), 1 / 222.0, rtol=1e-9)
    np.testing.assert_allclose(r.acc.values[:, 1], 2 * r.acc.t, atol=1e-12)
    np.testing.assert_allclose(r.torque.values[:, 1], -r.torque.t, atol=1e-12)
    m = r.signal_matrix(["acc", "torque"])
    assert m.shape == (len(r.acc), 6)


def test_signal_matrix_needs_a_common_grid_and_the_signals():
    f = _flight(torque=Stream(np.arange(10) / 50.0, np.zeros((10, 3))))
    with pytest.raises(InvalidValueError, match="resample"):
        f.signal_matrix(["acc", "torque"])
    with pytest.raises(MissingSignalError, match="thrust"):
        f.signal_matrix(["acc", "thrust"])


def test_slice_cuts_every_stream_by_time():
    f = _flight(thrust=Stream(np.arange(0, 2, 0.01), np.full(200, 0.4)))
    s = f.slice(0.5, 1.0)
    assert s.acc.t[0] >= 0.5 and s.acc.t[-1] < 1.0
    assert s.thrust.t[0] >= 0.5 and s.thrust.t[-1] < 1.0
    with pytest.raises(InvalidValueError, match="no acc samples"):
        f.slice(50, 60)
    with pytest.raises(InvalidValueError, match="empty time range"):
        f.slice(1.0, 1.0)


def test_an_axis_the_log_lacks_is_a_column_of_nan() -> None:
    t = np.arange(3.0)
    partial = Stream(t, np.array([[np.nan, np.nan, -9.8]] * 3))
    f = Flight(acc=partial, gyro=Stream(t, np.zeros((3, 3))))
    assert f.absent_channels == ("acc_x", "acc_y") and f.describe()["streams"]["acc"]["absent"] == ["acc_x", "acc_y"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"acc": Stream(np.array([0.0, 1.0, 0.5]), np.zeros((3, 3)))}, "not increasing"),
        ({"acc": Stream(np.arange(3.0), np.zeros((3, 2)))}, "expected 3 columns"),
        ({"acc": Stream(np.arange(3.0), np.array([[0, 0, np.nan], [0, 0, 1.0], [0, 0, 2.0]]))}, "non-finite"),
        ({"acc": Stream(np.arange(3.0), np.full((3, 3), np.nan))}, "non-finite"),  # no axis at all
        ({"acc": Stream(np.arange(3.0), np.zeros((4, 3)))}, "timestamps for values"),
        ({"motors": Stream(np.arange(3.0), np.zeros((3, 6)))}, "expected 4 columns"),
    ],
)
def test_validation_on_construction(kwargs, message):
    t = np.arange(3.0)
    base = {"acc": Stream(t, np.zeros((3, 3))), "gyro": Stream(t, np.zeros((3, 3)))}
    with pytest.raises(InvalidValueError, match=message):
        Flight(**{**base, **kwargs})


def test_a_flight_needs_a_stream_and_one_without_an_imu_cannot_feed_features():
    with pytest.raises(MissingSignalError, match="at least one stream"):
        Flight()
    t = np.arange(300) / 100.0
    motors_only = Flight(motors=Stream(t, np.full((300, 4), 0.5)), thrust=Stream(t, np.full(300, 0.5)))
    assert motors_only.signals == ("thrust",) and motors_only.slice(1.0, 2.0).duration == pytest.approx(0.99)
    with pytest.raises(MissingSignalError, match="lacks acc, gyro"):
        motors_only.require(("acc", "gyro"))


def test_describe_reports_rates():
    d = _flight(n=1001, fs=200.0).describe()
    assert d["duration_s"] == pytest.approx(5.0)
    assert d["streams"]["acc"]["rate_hz"] == pytest.approx(200.0)
    assert d["streams"]["acc"]["samples"] == 1001


def test_median_by_partition_equals_numpy_median() -> None:
    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 8, 101):
        x = rng.normal(size=n)
        assert _median(x) == float(np.median(x))
