"""The size stage's MLP trainer: members trained together equal members trained alone, and learn."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.mlp import train_mlps


def _data(n: int = 600, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 12)) * rng.uniform(0.1, 5.0, size=12) + rng.normal(size=12)
    y = np.column_stack([10 + 4 * x[:, 0] - 2 * x[:, 3], np.abs(x[:, 1]) * 3])  # mm-like targets
    return x, y


def test_batched_members_equal_members_trained_alone() -> None:
    """Each seed's split, initial weights and batch order are its own: training seeds (3, 7)
    together gives the MLPs that seed 3 and seed 7 give alone, to float32 rounding."""
    x, y = _data()
    together = train_mlps(x, y, seeds=(3, 7), epochs=15)
    for (mlp, info), seed in zip(together, (3, 7)):
        alone, alone_info = train_mlps(x, y, seeds=(seed,), epochs=15)[0]
        np.testing.assert_allclose(mlp.predict(x), alone.predict(x), atol=1e-4)
        assert info["best_epoch"] == alone_info["best_epoch"]
        assert info["val_mse_mm2"] == pytest.approx(alone_info["val_mse_mm2"], rel=1e-5)
    assert not np.allclose(together[0][0].predict(x), together[1][0].predict(x), atol=1e-2)


def test_trainer_learns_and_keeps_the_best_validation_epoch() -> None:
    x_all, y_all = _data(2500)
    x, y, x2, y2 = x_all[:2000], y_all[:2000], x_all[2000:], y_all[2000:]
    ((mlp, info),) = train_mlps(x, y, seeds=(0,), epochs=200)
    baseline = float(np.mean((y - y.mean(axis=0)) ** 2))  # predicting the mean
    assert info["val_mse_mm2"] < 0.1 * baseline
    assert 1 <= info["best_epoch"] <= 200 and info["n_train"] + info["n_val"] == 2000
    assert info["n_val"] == 600  # the validation fraction, 0.3
    assert info["best_epoch"] > 20  # still improving long after the first epochs
    assert float(np.mean((mlp.predict(x2) - y2) ** 2)) < 0.1 * baseline  # unseen samples of the same function


def test_trainer_refuses_too_few_samples_or_no_seed() -> None:
    x, y = _data(3)
    with pytest.raises(InvalidValueError, match="at least 4 samples"):
        train_mlps(x, y)
    x, y = _data(50)
    with pytest.raises(InvalidValueError, match="at least one seed"):
        train_mlps(x, y, seeds=())
