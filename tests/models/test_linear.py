"""The SVM stages' numpy inference against scikit-learn's own prediction of the same fit."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.models.linear import fit_linear_svm


@pytest.mark.parametrize("n_classes", [2, 3, 4])
def test_numpy_probabilities_equal_scikit_learn(n_classes: int) -> None:
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import LinearSVC

    rng = np.random.default_rng(n_classes)
    y = rng.integers(0, n_classes, size=600) + 1
    x = rng.normal(size=(600, 9)) * rng.uniform(0.01, 30, size=9) + rng.normal(size=9) * 5
    x[:, :3] += y[:, None] * rng.uniform(0.5, 2.0, size=3)  # separable enough to matter
    model = fit_linear_svm(x, y, seed=4, c=0.03)
    scaler = StandardScaler().fit(x)
    svm = LinearSVC(C=0.03, dual=False, max_iter=5000, random_state=4)
    cal = CalibratedClassifierCV(svm, cv=3, method="sigmoid").fit(scaler.transform(x), y)
    x_new = rng.normal(size=(200, 9)) * 10
    expected = cal.predict_proba(scaler.transform(x_new))
    np.testing.assert_allclose(model.predict_proba(x_new), expected, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(model.classes, np.arange(1, n_classes + 1))
    assert np.all(np.argmax(expected, axis=1) == np.argmax(model.predict_proba(x_new), axis=1))
