"""The optional cross block: in-band correlations of acc/gyro pairs (FeatureConfig(cross=True))."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.augment import augment
from propwatch.models.features import CHUNK_WINDOWS, CROSS_PAIRS, FeatureConfig, sliding_windows
from propwatch.sim import simulate
from conftest import data_file

FS = 222.0


def _tone_windows(phase: float, f0: float = 43.5, n_windows: int = 3) -> np.ndarray:
    """Windows of acc+gyro where acc_x and gyro_z are tones of one frequency, gyro_z lagging by
    ``phase``; the other channels are weak independent noise."""
    rng = np.random.default_rng(7)
    t = np.arange(256) / FS
    w = rng.normal(scale=1e-3, size=(n_windows, 256, 6))
    for k in range(n_windows):
        start = rng.uniform(0, 2 * np.pi)
        w[k, :, 0] += np.sin(2 * np.pi * f0 * t + start)
        w[k, :, 5] += 0.3 * np.sin(2 * np.pi * f0 * t + start - phase) + 0.2  # an offset: demeaned away
    return w


def _corr(cfg: FeatureConfig, features: np.ndarray, a: str, b: str, band: int) -> np.ndarray:
    name = f"{a}*{b}@{cfg.bands[band][0]:g}-{cfg.bands[band][1]:g}Hz"
    return features[:, cfg.names.index(name)]


@pytest.mark.parametrize("extractor", ["reference", "fast"])
@pytest.mark.parametrize(("phase", "lo", "hi"), [(0.0, 0.95, 1.0), (np.pi, -1.0, -0.95), (np.pi / 2, -0.2, 0.2)])
def test_tone_correlation_follows_phase(extractor, phase, lo, hi) -> None:
    """Two tones in one band correlate +1 in phase, -1 in antiphase and near 0 in quadrature
    (a window holds about 50 cycles, so quadrature leaves a little)."""
    cfg = FeatureConfig(extractor, signals=("acc", "gyro"), cross=True)
    c = _corr(cfg, cfg.extract(_tone_windows(phase)), "acc_x", "gyro_z", 8)  # 43.5 Hz is in [41, 46)
    assert np.all((c >= lo) & (c <= hi)), c


def test_layout() -> None:
    plain, cross = FeatureConfig(), FeatureConfig(cross=True)
    assert len(cross.cross_pairs) == len(CROSS_PAIRS) == 8
    assert cross.n_features == 21 * (10 + 8) + 12 == len(cross.names) == len(set(cross.names))
    assert cross.names[:210] == plain.names[:210] and cross.names[-12:] == plain.names[-12:]
    assert cross.names[210] == "acc_x*gyro_z@1-6Hz" and cross.names[218] == "acc_x*gyro_z@6-11Hz"
    # pairs need both channels: acc alone keeps acc_z*acc_x and acc_z*acc_y, gyro alone its two
    # with gyro_z, torque and thrust none (refused: the block would be empty)
    assert FeatureConfig(signals=("acc",), cross=True).n_features == 21 * (3 + 2)
    assert FeatureConfig(signals=("gyro",), cross=True).n_features == 21 * (3 + 2)
    with pytest.raises(InvalidValueError, match="none of its pairs"):
        FeatureConfig(signals=("torque", "thrust"), cross=True)
    assert not plain.cross_pairs


def test_cross_leaves_the_paper_features_alone() -> None:
    """Bands and torque statistics are the same with or without the block; the block lies between them."""
    rng = np.random.default_rng(5)
    matrix = rng.normal(size=(32 * 40 + 256, 10)) + np.r_[0, 0, -9.8, np.zeros(7)]
    for ext in ("fast", "reference"):
        a = FeatureConfig(ext).matrix_features(matrix)
        b = FeatureConfig(ext, cross=True).matrix_features(matrix)
        np.testing.assert_array_equal(b[:, :210], a[:, :210])
        np.testing.assert_array_equal(b[:, -12:], a[:, -12:])
        assert np.all(np.abs(b[:, 210:-12]) <= 1.0)
    cfg = FeatureConfig(cross=True)
    f = cfg.matrix_features(matrix)
    corr = cfg.correlations(f)
    assert corr.shape == (f.shape[0], 21, 8) and FeatureConfig().correlations(f) is None
    np.testing.assert_array_equal(corr[:, 16, 2], _corr(cfg, f, "gyro_x", "gyro_z", 16))
    np.testing.assert_array_equal(corr[:, 3, 7], _corr(cfg, f, "acc_z", "acc_y", 3))


def test_fast_cross_matches_reference_on_real_windows() -> None:
    vector = np.load(data_file("reference_features_f450_prop13.npz"))
    fast = FeatureConfig("fast", cross=True).extract(vector["windows"])
    ref = FeatureConfig("reference", cross=True).extract(vector["windows"])
    block = slice(210, -12)
    assert np.abs(fast[:, block] - ref[:, block]).max() < 0.05
    assert np.median(np.abs(fast[:, block] - ref[:, block])) < 1e-3
    np.testing.assert_allclose(fast[:, -12:], ref[:, -12:], rtol=1e-9)


def test_matrix_features_equal_extract_with_cross() -> None:
    rng = np.random.default_rng(3)
    n = 32 * (CHUNK_WINDOWS + 20) + 256  # more than one chunk
    matrix = np.cumsum(rng.normal(size=(n, 10)), axis=0) * 0.01 + rng.normal(size=(n, 10)) + np.r_[0, 0, -9.8, np.zeros(7)]
    cfg = FeatureConfig("fast", cross=True)
    a = cfg.matrix_features(matrix)
    b = cfg.extract(sliding_windows(matrix, cfg.window, cfg.stride))
    np.testing.assert_allclose(a[:, :-12], b[:, :-12], rtol=0, atol=1e-4)


def test_config_round_trip_and_old_models() -> None:
    cfg = FeatureConfig(cross=True)
    assert FeatureConfig.from_dict(cfg.to_dict()) == cfg
    old = FeatureConfig().to_dict()
    del old["cross"]  # models of 0.2.0 have no such key: the paper's features
    assert FeatureConfig.from_dict(old) == FeatureConfig()


@pytest.fixture(scope="module")
def opposite_rotor_flights():
    """The same small cut on rotor 1 and on rotor 3 (same seed: same pilot and air)."""
    return {r: simulate("f450", f"asymmetric:0:10@{r}", duration=20.0, seed=11) for r in (1, 3)}


def _one_rev(cfg: FeatureConfig, features: np.ndarray, a: str, b: str) -> np.ndarray:
    """The correlation in the two bands around the 1/rev peak (about 83-88 Hz in hover)."""
    return np.mean([_corr(cfg, features, a, b, band) for band in (16, 17)], axis=0)


def test_opposite_rotors_flip_the_yaw_correlations(opposite_rotor_flights) -> None:
    """Opposite rotors of one spin see the same 1/rev force, but its yaw torque r x F changes
    sign with r: correlations with gyro z flip, those of acc x with gyro x do not. Band energies
    cannot see this."""
    cfg = FeatureConfig(cross=True)
    f1 = cfg.flight_features(opposite_rotor_flights[1])[1]
    f3 = cfg.flight_features(opposite_rotor_flights[3])[1]
    for pair in (("gyro_x", "gyro_z"), ("gyro_y", "gyro_z"), ("acc_x", "gyro_z")):
        c1, c3 = _one_rev(cfg, f1, *pair), _one_rev(cfg, f3, *pair)
        assert np.sign(np.median(c1)) == -np.sign(np.median(c3)), pair
        assert min(abs(np.median(c1)), abs(np.median(c3))) > 0.3, pair
    same1, same3 = _one_rev(cfg, f1, "acc_x", "gyro_x"), _one_rev(cfg, f3, "acc_x", "gyro_x")
    assert np.sign(np.median(same1)) == np.sign(np.median(same3))


def test_symmetry_copy_carries_the_sign(opposite_rotor_flights) -> None:
    """The symmetry-augmented copy of the rotor-1 flight on rotor 3 has the rotor-3 flight's
    sign of the gyro x/z correlation (so the rotor stage learns it from rotor-1 data alone)."""
    cfg = FeatureConfig(cross=True)
    on1 = opposite_rotor_flights[1]
    copies = {str(lab): m for m, lab in augment(cfg.signal_matrix(on1)[0], cfg.signals, on1.vehicle, on1.label, "symmetry", None)}
    copy = cfg.matrix_features(copies["asymmetric:0:10@3"])
    real3 = cfg.flight_features(opposite_rotor_flights[3])[1]
    c_copy, c_real = _one_rev(cfg, copy, "gyro_x", "gyro_z"), _one_rev(cfg, real3, "gyro_x", "gyro_z")
    assert np.sign(np.median(c_copy)) == np.sign(np.median(c_real))
    assert abs(np.median(c_copy) - np.median(c_real)) < 0.3
