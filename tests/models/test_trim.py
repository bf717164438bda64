"""The trim history: a causal running mean of the torque commands, the same in a batch or streamed."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.trim import RunningMean


def _direct(means: np.ndarray, windows: int) -> np.ndarray:
    return np.stack([means[max(0, i - windows + 1) : i + 1].mean(axis=0) for i in range(len(means))])


@pytest.mark.parametrize("windows", [1, 5, 50])
def test_batch_and_streamed_means_equal_the_direct_mean(windows: int) -> None:
    means = np.random.default_rng(3).normal(size=(137, 3))
    want = _direct(means, windows)
    np.testing.assert_allclose(RunningMean(windows).update(means), want, rtol=1e-12, atol=1e-15)
    one = RunningMean(windows)
    np.testing.assert_allclose(np.concatenate([one.update(m[None]) for m in means]), want, rtol=1e-12, atol=1e-15)
    uneven = RunningMean(windows)
    parts = np.split(means, [3, 4, 60, 61, 100])
    np.testing.assert_allclose(np.concatenate([uneven.update(p) for p in parts]), want, rtol=1e-12, atol=1e-15)


def test_a_steady_trim_survives_and_noise_shrinks() -> None:
    rng = np.random.default_rng(0)
    trim = np.array([0.01, -0.02, 0.005])
    means = trim + rng.normal(scale=0.05, size=(4000, 3))
    out = RunningMean(50).update(means)[50:]
    np.testing.assert_allclose(out.mean(axis=0), trim, atol=0.003)
    assert np.all(out.std(axis=0) < 0.05 / np.sqrt(50) * 1.2)


def test_no_windows_and_bad_length() -> None:
    assert RunningMean(4).update(np.empty((0, 3))).shape == (0, 3)
    with pytest.raises(InvalidValueError, match="at least one window"):
        RunningMean(0)


def test_run_means_start_each_run_afresh() -> None:
    """Each run's rows get their own running mean, whatever runs lie between them."""
    from propwatch.models.trim import run_means

    rows = np.arange(20, dtype=float).reshape(10, 2) ** 2
    runs = np.array([0, 0, 0, 1, 1, 1, 1, 0, 2, 2])
    out = run_means(rows, runs, 3)
    for r in (0, 1, 2):
        idx = np.flatnonzero(runs == r)
        np.testing.assert_array_equal(out[idx], RunningMean(3, 2).update(rows[idx]))
    np.testing.assert_array_equal(out[3], rows[3])  # the first row of run 1 is its own mean
