"""Input blocks: each block's values from what it is made of, its column names, when it exists."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.features import FeatureConfig, sliding_windows
from propwatch.models.inputs import BLOCKS, StageInputs, available, column_names


@pytest.fixture(scope="module")
def windows(synth_campaign):
    """A damaged tone flight's features, its raw windows and a made-up trim deviation."""
    cfg = FeatureConfig()
    matrix, _ = cfg.signal_matrix(synth_campaign[5])
    raw = sliding_windows(matrix, cfg.window, cfg.stride)
    features = cfg.matrix_features(matrix)
    trim = np.random.default_rng(0).normal(scale=0.01, size=(features.shape[0], 3))
    return cfg, raw, StageInputs(cfg, features, trim)


def test_torque_blocks_are_the_window_statistics(windows) -> None:
    """trim_size is |window mean| of roll and pitch, log_torque_spread the log of variance and
    fourth central moment, computed here from the raw windows."""
    cfg, raw, x = windows
    torque = raw[:, :, cfg.channels.index("torque_roll") : cfg.channels.index("torque_yaw") + 1]
    mean = torque.mean(axis=1)
    d = torque - mean[:, None]
    np.testing.assert_allclose(x["trim_size"], np.abs(mean[:, :2]), rtol=1e-9, atol=1e-12)
    spread = np.stack([(d**2).mean(axis=1), (d**4).mean(axis=1)], axis=2).reshape(-1, 6)  # roll m2, m4, pitch ...
    np.testing.assert_allclose(np.exp(x["log_torque_spread"]), spread + 1e-12, rtol=1e-6)
    np.testing.assert_allclose(np.exp(x["log_trim_size"]), np.abs(mean[:, :2]) + 1e-3, rtol=1e-9)
    assert np.any(x["trim_size"] > 1e-4)  # the damaged flight has a trim


def test_band_blocks_and_the_trim_history(windows) -> None:
    cfg, _, x = windows
    nb = cfg.n_bands * len(cfg.channels)
    assert x["bands"].shape[1] == nb and np.all(x["bands"] <= 1.0)
    np.testing.assert_allclose(np.exp(x["log_bands"]) - 1e-3, x["bands"], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(x["trim_history"], x.trim)
    np.testing.assert_array_equal(x["trim_history_size"], np.abs(x.trim))
    stacked = x.stack(("trim_size", "trim_history"))
    np.testing.assert_array_equal(stacked, np.column_stack([x["trim_size"], x.trim]))
    rows = np.array([3, 1])
    np.testing.assert_array_equal(x.stack(("bands", "trim_history"), rows), x.stack(("bands", "trim_history"))[rows])


def test_averaged_blocks_are_the_given_running_means(synth_campaign) -> None:
    """``cross_history`` is the running mean handed in for block ``cross``, named ``mean(...)``."""
    cfg = FeatureConfig(cross=True)
    x = StageInputs(cfg, cfg.matrix_features(cfg.signal_matrix(synth_campaign[5])[0]))
    mean = np.cumsum(x["cross"], axis=0) / np.arange(1, x.n + 1)[:, None]
    y = StageInputs(cfg, x.features, None, {"cross": mean})
    np.testing.assert_array_equal(y["cross_history"], mean)
    assert column_names(["cross_history"], cfg)[0] == "mean(acc_x*gyro_z@1-6Hz)"
    with pytest.raises(AssertionError, match="without its running mean"):
        x["cross_history"]


def test_every_block_has_one_name_a_column() -> None:
    for cfg in (FeatureConfig(), FeatureConfig(cross=True), FeatureConfig(signals=("acc", "gyro"), cross=True)):
        f = np.random.default_rng(1).random((4, cfg.n_features))
        plain = StageInputs(cfg, f)
        means = {"log_bands": plain["log_bands"], **({"cross": plain["cross"]} if cfg.cross else {})}
        x = StageInputs(cfg, f, np.zeros((4, 3)), means)
        for name in BLOCKS:
            if available(name, cfg, trim_history=True):
                names = column_names([name], cfg)
                assert x[name].shape == (4, len(names)) and len(set(names)) == len(names), name
    assert column_names(["trim_size"], FeatureConfig()) == ("|torque_roll:mean|", "|torque_pitch:mean|")
    assert column_names(["bands"], FeatureConfig())[:2] == ("acc_x@1-6Hz", "acc_y@1-6Hz")


def test_availability() -> None:
    imu = FeatureConfig(signals=("acc", "gyro"))
    assert not available("torque_moments", imu, trim_history=True)
    assert not available("cross", FeatureConfig(), trim_history=False)
    assert available("cross", FeatureConfig(cross=True), trim_history=False)
    assert not available("trim_history", FeatureConfig(), trim_history=False)
    assert available("trim_history", FeatureConfig(), trim_history=True)
    assert not available("trim_history", imu, trim_history=True)
    assert not available("cross_history", FeatureConfig(), trim_history=True)
    assert available("cross_history", FeatureConfig(cross=True), trim_history=True)
    assert not available("cross_history", FeatureConfig(cross=True), trim_history=False)
    assert not available("cross_history", FeatureConfig(signals=("acc", "gyro"), cross=True), trim_history=True)
    assert available("log_bands_history", FeatureConfig(), trim_history=True)
    assert not available("log_bands_history", FeatureConfig(), trim_history=False)
    assert not available("log_bands_history", imu, trim_history=True)
    with pytest.raises(InvalidValueError, match="unknown input block 'spectrum'"):
        column_names(["spectrum"], imu)
