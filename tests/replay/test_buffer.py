import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.replay.buffer import WindowBuffer


@pytest.mark.parametrize("spare", [32, 100, 4096])
def test_windows_equal_batch_split_for_any_chunking(spare):
    rng = np.random.default_rng(1)
    n, window, stride = 3000, 256, 32
    x = rng.normal(size=(n, 4))
    t = np.arange(n) / 222.0
    buf = WindowBuffer(window, stride, 4, spare=spare)
    got = []
    i = 0
    while i < n:
        k = int(rng.integers(1, 700))
        got += list(buf.push(t[i : i + k], x[i : i + k]))
        i += k
    starts = range(0, n - window + 1, stride)
    assert len(got) == len(starts) == (n - window) // stride + 1
    for (t_end, w), s in zip(got, starts):
        assert t_end == t[s + window - 1]
        np.testing.assert_array_equal(w, x[s : s + window])
    assert buf.total == n


def test_window_is_a_copy_not_a_view_of_the_ring():
    buf = WindowBuffer(4, 2, 1, spare=2)
    out = list(buf.push(np.arange(20.0), np.arange(20.0)[:, None]))
    np.testing.assert_array_equal(out[0][1][:, 0], [0, 1, 2, 3])  # not overwritten by later samples
    np.testing.assert_array_equal(out[-1][1][:, 0], [16, 17, 18, 19])


def test_memory_is_bounded():
    buf = WindowBuffer(256, 32, 10, spare=1024)
    for k in range(50):
        for _ in buf.push(np.arange(5000.0) + k * 5000, np.zeros((5000, 10))):
            pass
    assert buf._x.shape[0] == 256 + 1024


def test_fewer_samples_than_a_window_give_nothing():
    buf = WindowBuffer(256, 32, 2)
    assert list(buf.push(np.arange(255.0), np.zeros((255, 2)))) == []


def test_bad_shapes_are_refused():
    buf = WindowBuffer(8, 2, 3)
    with pytest.raises(InvalidValueError, match="3"):
        list(buf.push(np.arange(5.0), np.zeros((5, 2))))
    with pytest.raises(InvalidValueError):
        WindowBuffer(0, 1, 1)
