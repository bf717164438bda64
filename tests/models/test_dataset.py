"""Dataset building, splits by flight, K-means balancing."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.balance import kmeans_balance, kmeans_cap
from propwatch.models.dataset import build_dataset
from propwatch.models.features import FeatureConfig


@pytest.fixture(scope="module")
def flights(synth):
    labels = ["none", "none", "symmetric:20:20@1", "symmetric:20:20@2", "asymmetric:0:10@1", "longitudinal:20:20@3"]
    return [synth(lab, seed=i, duration=4.0) for i, lab in enumerate(labels)]


def test_build_with_augmentation_labels_every_copy(flights) -> None:
    cfg = FeatureConfig(signals=("acc", "gyro"))
    ds = build_dataset(flights, cfg, "symmetry")
    per = (int(4 * 222) - 256) // 32 + 1
    # healthy: 4 copies each; sym 20@1 and 20@2 recorded -> their copies onto 1/2 skipped
    # (2 + 2 copies: 3 and 4 each); asym@1 and long@3 -> 4 each
    assert len(ds) == per * (4 + 4 + 3 + 3 + 4 + 4)
    assert ds.features.shape[1] == 126
    sym = (ds.family == 1) & (ds.cut_diff == 0)
    assert sorted(np.unique(ds.rotor[sym]).tolist()) == [1, 2, 3, 4]
    assert np.all(ds.rotor[ds.family == 0] == 0)
    assert np.all(ds.cut_sum[ds.family == 0] == 0)
    copies = ds.flight == 4
    assert sorted(np.unique(ds.rotor[copies]).tolist()) == [1, 2, 3, 4]


def test_kmeans_balance_cuts_big_classes_to_centroids() -> None:
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0, 1, (500, 3)), rng.normal(10, 1, (60, 3))])
    y = np.array([0] * 500 + [1] * 60)
    xb, yb = kmeans_balance(x, y)
    n0, n1 = np.bincount(yb).tolist()
    assert n1 == 60 and 50 <= n0 <= 60  # empty clusters are dropped
    np.testing.assert_array_equal(xb[yb == 1], x[y == 1])  # the smallest class is kept as it is
    assert abs(xb[yb == 0].mean()) < 0.5  # centroids stay in their class's cloud
    xs, ys = kmeans_balance(x, y, max_per_class=40)  # both classes larger: random windows
    assert np.bincount(ys).tolist() == [40, 40]
    assert all(any(np.array_equal(r, q) for q in x) for r in xs[:5])
    xc, yc = kmeans_cap(x, y, 30, dims=2)
    assert 25 <= np.bincount(yc)[0] <= 30 and np.bincount(yc)[1] == 30


def test_unlabelled_or_mixed_vehicles_are_refused(flights) -> None:
    import dataclasses

    from propwatch.vehicle import PRESETS

    with pytest.raises(InvalidValueError, match="vehicle"):
        build_dataset([flights[0], dataclasses.replace(flights[1], vehicle=PRESETS["hexa-x"], motors=None)], FeatureConfig())
    with pytest.raises(InvalidValueError, match="no flights"):
        build_dataset([], FeatureConfig())
