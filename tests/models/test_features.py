"""Feature extractors: the published test vector, the fast extractor's agreement, layout, errors."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_file

from propwatch.errors import IncompatibleFlightError, InvalidValueError, ModelError
from propwatch.flight import Flight, Stream
from propwatch.models.features import (
    CHUNK_WINDOWS,
    FeatureConfig,
    _compute_fast_tables,
    _fast_tables,
    _moments,
    _running_moments,
    sliding_windows,
    window_times,
)


@pytest.fixture(scope="module")
def vector() -> np.lib.npyio.NpzFile:
    return np.load(data_file("reference_features_f450_prop13.npz"))


def test_reference_reproduces_published_vector(vector) -> None:
    cfg = FeatureConfig("reference")
    assert tuple(map(tuple, np.column_stack([vector["band_low_hz"], vector["band_high_hz"]]))) == cfg.bands
    got = cfg.extract(vector["windows"])
    want = vector["features"]
    assert got.shape == want.shape == (20, 222)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)


def test_fast_matches_reference_on_real_windows(vector) -> None:
    fast = FeatureConfig("fast").extract(vector["windows"])
    want = vector["features"]
    corr = [np.corrcoef(fast[:, i], want[:, i])[0, 1] for i in range(want.shape[1])]
    assert np.nanmedian(corr) > 0.99999
    assert np.nanmin(corr) > 0.999
    assert np.abs(fast[:, :210] - want[:, :210]).max() < 0.01
    # torque statistics: the same float64 moments as the reference
    np.testing.assert_allclose(fast[:, 210:], want[:, 210:], rtol=1e-9)


def test_fast_error_falls_with_rank(vector) -> None:
    """Fewer eigenvectors per band than the filters' effective rank (about 12) lose accuracy."""
    want = vector["features"][:, :210]
    errors = [np.abs(FeatureConfig("fast", rank=r).extract(vector["windows"])[:, :210] - want).max() for r in (4, 8, 12)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] > 10 * errors[2]


def test_fast_tables_are_cached_and_a_foreign_file_is_not_used(monkeypatch, tmp_path) -> None:
    """The tables come from the cache folder once written; a file of other shapes under their
    name (a stale or foreign file) gives way to the computed tables."""
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path))
    args = (((1.0, 6.0), (6.0, 11.0)), 222.0, 64, 8)
    want = _compute_fast_tables(*args)
    _fast_tables.cache_clear()
    first = _fast_tables(*args)
    (path,) = tmp_path.glob("features-*.npz")
    _fast_tables.cache_clear()
    for got in (first, _fast_tables(*args)):  # computed, then read back
        for name, arr in zip(("proj", "floors", "step"), got):
            np.testing.assert_array_equal(arr, want[name])
    np.savez(path, proj=np.zeros((3, 3)), floors=np.zeros(2), step=np.zeros(2))
    _fast_tables.cache_clear()
    np.testing.assert_array_equal(_fast_tables(*args)[0], want["proj"])
    with np.load(path) as z:  # and replaced by them
        np.testing.assert_array_equal(z["proj"], want["proj"])
    _fast_tables.cache_clear()


def test_matrix_features_equal_extract_of_windows() -> None:
    """The flight path (rows less the chunk's mean, running-sum torque moments, chunks on
    threads) gives the values of the window path (rows less their first sample, direct
    moments), also across chunk borders: the same to float32 rounding (features are 0 to 1),
    the torque statistics to float64 rounding."""
    rng = np.random.default_rng(3)
    n = 32 * (CHUNK_WINDOWS + 40) + 256  # more than one chunk
    matrix = np.cumsum(rng.normal(size=(n, 10)), axis=0) * 0.01 + rng.normal(size=(n, 10)) + np.r_[0, 0, -9.8, np.zeros(7)]
    cfg = FeatureConfig("fast")
    a = cfg.matrix_features(matrix)
    b = cfg.extract(sliding_windows(matrix, cfg.window, cfg.stride))
    assert a.shape == b.shape == ((n - 256) // 32 + 1, 222)
    np.testing.assert_allclose(a[:, :210], b[:, :210], rtol=0, atol=2e-5)
    np.testing.assert_allclose(a[:, 210:], b[:, 210:], rtol=1e-9, atol=1e-12)


def test_running_moments_match_direct_moments() -> None:
    rng = np.random.default_rng(4)
    matrix = rng.normal(size=(2000, 3)) * [0.01, 1.0, 50.0] + [0.3, -9.8, 1e3]
    for window, stride in ((256, 32), (100, 30), (64, 64)):
        direct = _moments(sliding_windows(matrix, window, stride))
        running = _running_moments(matrix, window, stride)
        np.testing.assert_allclose(running, direct, rtol=1e-8, atol=1e-10 * np.abs(direct).max())


def test_pure_tone_lands_in_its_band() -> None:
    cfg = FeatureConfig("fast", signals=("acc",))
    t = np.arange(256) / 222.0
    w = np.zeros((1, 256, 3))
    w[0, :, 1] = np.sin(2 * np.pi * 43.5 * t)  # band [41, 46) is index 8
    e = cfg.band_energies(cfg.extract(w))
    assert e.shape == (1, 21, 3)
    assert int(np.argmax(e[0, :, 1])) == 8
    assert e[0, 8, 1] > 0.99  # the largest band, normalised to 1 (minus the +0.001)
    assert e[0, 4, 1] < 0.01 and e[0, 12, 1] < 0.01


def test_layout_names_and_torque_stats(vector) -> None:
    cfg = FeatureConfig("reference")
    f = cfg.extract(vector["windows"][:2])
    assert cfg.n_features == 222 and len(cfg.names) == 222
    assert cfg.names[0] == "acc_x@1-6Hz" and cfg.names[10] == "acc_x@6-11Hz"
    assert cfg.names[210] == "torque_roll:mean" and cfg.names[-1] == "torque_yaw:m4"
    stats = cfg.torque_stats(f)
    assert stats.shape == (2, 3, 4)
    np.testing.assert_allclose(stats[:, 0, 0], vector["windows"][:2, :, 6].mean(axis=1), rtol=1e-12)
    assert FeatureConfig(signals=("acc", "gyro")).torque_stats(f[:, :126]) is None


def test_signal_subset_layout() -> None:
    cfg = FeatureConfig(signals=("gyro", "acc"))
    assert cfg.signals == ("acc", "gyro")
    assert cfg.n_features == 21 * 6
    assert cfg.channels == ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")


def test_config_round_trip() -> None:
    cfg = FeatureConfig("reference", stride=16, signals=("acc", "torque"), rank=4)
    assert FeatureConfig.from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize(
    "kwargs",
    [{"extractor": "wavelet"}, {"signals": ("acc", "baro")}, {"signals": ()}, {"bands": ((100.0, 120.0),)}],
)
def test_bad_config(kwargs) -> None:
    with pytest.raises(InvalidValueError):
        FeatureConfig(**kwargs)


def test_sliding_windows_and_times() -> None:
    m = np.arange(20.0)[:, None]
    w = sliding_windows(m, 8, 4)
    assert w.shape == (4, 8, 1)
    assert w[1, 0, 0] == 4 and w[-1, -1, 0] == 19
    np.testing.assert_array_equal(window_times(np.arange(20.0), 8, 4), [7, 11, 15, 19])


def _flight(fs: float, seconds: float, torque: bool = True) -> Flight:
    t = np.arange(int(fs * seconds)) / fs
    rng = np.random.default_rng(0)
    s = Stream(t, rng.normal(size=(t.size, 3)))
    return Flight(acc=s, gyro=s, torque=s if torque else None, thrust=Stream(t, np.full(t.size, 0.5)))


def test_flight_windows_count_and_extract() -> None:
    cfg = FeatureConfig()
    t_end, f = cfg.flight_features(_flight(222.0, 5.0))
    assert f.shape == ((1110 - 256) // 32 + 1, 222)
    assert np.all(np.diff(t_end) == pytest.approx(32 / 222))


def test_flight_errors() -> None:
    cfg = FeatureConfig()
    with pytest.raises(IncompatibleFlightError, match="lacks torque"):
        cfg.windows(_flight(222.0, 5.0, torque=False))
    with pytest.raises(IncompatibleFlightError, match="50.0 Hz, too low for features at 222 Hz"):
        cfg.windows(_flight(50.0, 20.0))
    with pytest.raises(InvalidValueError, match="window needs"):
        cfg.windows(_flight(222.0, 0.5))
    with pytest.raises(ModelError, match="do not fit"):
        cfg.extract(np.zeros((3, 128, 10)))
