"""The cascade's classifiers: a linear SVM with sigmoid-calibrated probabilities.

Fitted with scikit-learn (StandardScaler, then CalibratedClassifierCV of a LinearSVC), then
kept as plain arrays: prediction is a few numpy products, and the arrays go into the model
file's npz. Storing arrays instead of skops files is deliberate: ``skops.io`` imports every
scikit-learn module when it loads (about 6 s here, and it pulls in torch through scikit-learn's
array-API shims), which would break "inference does not import torch" and slow every replay.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from propwatch.errors import ModelError


@dataclass(frozen=True)
class LinearProb:
    """Calibrated one-vs-rest linear SVMs averaged over the calibration folds.

    ``coef`` (K, c, F) and ``intercept`` (K, c) per fold k and decision column c (c = 1 for two
    classes), ``a``/``b`` the sigmoid calibration p = 1 / (1 + exp(a d + b)).
    """

    classes: np.ndarray  # (n_classes,) int
    mean: np.ndarray  # (F,)
    scale: np.ndarray  # (F,)
    coef: np.ndarray
    intercept: np.ndarray
    a: np.ndarray
    b: np.ndarray

    @property
    def n_features(self) -> int:
        return int(self.mean.shape[0])

    @cached_property
    def _folded(self) -> tuple[np.ndarray, np.ndarray]:
        """Every fold's decision columns as one (F, K * c) matrix and (K * c,) offset, with the
        standardisation folded in: one product per prediction instead of a standardised copy of
        the inputs and a product per fold."""
        w = self.coef / self.scale  # (K, c, F)
        b = self.intercept - np.einsum("kcf,f->kc", w, self.mean)
        return np.ascontiguousarray(w.reshape(-1, w.shape[-1]).T), b.reshape(-1)

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        """(W, n_classes) probabilities, columns in ``classes`` order (as scikit-learn's)."""
        w, b = self._folded
        k, folds = len(self.classes), self.coef.shape[0]
        d = (np.asarray(x, dtype=np.float64) @ w + b).reshape(-1, folds, w.shape[1] // folds)  # (W, K, c)
        p = 1.0 / (1.0 + np.exp(np.clip(self.a * d + self.b, -500, 500)))
        if k == 2:
            return np.stack([1.0 - p[:, :, 0], p[:, :, 0]], axis=1).mean(axis=2)
        s = p.sum(axis=2, keepdims=True)
        return np.divide(p, s, out=np.full_like(p, 1.0 / k), where=s != 0).mean(axis=1)

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {f"{prefix}{k}": getattr(self, k) for k in ("classes", "mean", "scale", "coef", "intercept", "a", "b")}

    @classmethod
    def from_arrays(cls, arrays: Any, prefix: str) -> LinearProb:
        try:
            m = cls(*(np.asarray(arrays[f"{prefix}{k}"]) for k in ("classes", "mean", "scale", "coef", "intercept", "a", "b")))
        except KeyError as exc:
            raise ModelError(f"model file lacks classifier array {exc}") from None
        f, c = m.mean.shape[0], 1 if len(m.classes) == 2 else len(m.classes)
        k = m.coef.shape[0] if m.coef.ndim == 3 else -1
        if m.coef.shape != (k, c, f) or m.intercept.shape != (k, c) or m.a.shape != (k, c) or m.b.shape != (k, c):
            raise ModelError(f"model file has inconsistent classifier arrays under {prefix!r}")
        return m


def fit_linear_svm(x: np.ndarray, y: np.ndarray, seed: int = 0, c: float = 0.1) -> LinearProb:
    """Fit the standardised, calibrated linear SVM (3-fold sigmoid calibration) on (x, y)."""
    from sklearn.calibration import CalibratedClassifierCV
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import LinearSVC

    scaler = StandardScaler().fit(x)
    svm = LinearSVC(C=c, dual=False, max_iter=5000, random_state=seed)
    cal = CalibratedClassifierCV(svm, cv=3, method="sigmoid").fit(scaler.transform(x), y)
    coef, icpt, a, b = [], [], [], []
    for cc in cal.calibrated_classifiers_:
        est = cc.estimator
        coef.append(np.atleast_2d(est.coef_))
        icpt.append(np.atleast_1d(est.intercept_))
        a.append([cal_.a_ for cal_ in cc.calibrators])
        b.append([cal_.b_ for cal_ in cc.calibrators])
        if not np.array_equal(est.classes_, cal.classes_):
            raise ModelError("a calibration fold lacked a class; give every class more windows")
    scale = scaler.scale_.copy()
    return LinearProb(
        np.asarray(cal.classes_).astype(np.int64),
        scaler.mean_.copy(),
        scale,
        np.array(coef, dtype=np.float64),
        np.array(icpt, dtype=np.float64),
        np.array(a, dtype=np.float64),
        np.array(b, dtype=np.float64),
    )
