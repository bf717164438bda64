"""Class balancing by K-means centroids, as the paper does.

A class with more samples than the target is replaced by the centroids of that many clusters
(representative samples); smaller classes are kept as they are. MiniBatchKMeans keeps this
fast enough for tens of thousands of windows.
"""

from __future__ import annotations

import numpy as np


def kmeans_balance(
    x: np.ndarray, y: np.ndarray, max_per_class: int | None = None, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Balanced (x, y): every class cut to min(smallest class, max_per_class) samples.

    ``y`` is any label array (a class, or a group id whose targets are constant); classes at or
    below the target keep their samples, larger ones become K-means centroids.
    """
    classes, counts = np.unique(y, return_counts=True)
    target = int(counts.min()) if max_per_class is None else min(int(counts.min()), max_per_class)
    return kmeans_cap(x, y, max(target, 1), seed)


def kmeans_cap(x: np.ndarray, y: np.ndarray, cap: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) with every class of more than ``cap`` samples replaced by ``cap`` centroids."""
    from sklearn.cluster import MiniBatchKMeans  # training only: keeps scikit-learn out of inference

    xs, ys = [], []
    for i, c in enumerate(np.unique(y)):
        xc = x[y == c]
        if xc.shape[0] > cap:
            # random init and no final labelling pass: k-means++ and the labels dominate the
            # cost and the centroids are all that is kept
            km = MiniBatchKMeans(
                n_clusters=cap,
                init="random",
                random_state=seed + i,
                n_init=1,
                batch_size=max(1024, 3 * cap),
                max_iter=10,
                compute_labels=False,
            )
            xc = km.fit(xc).cluster_centers_
        xs.append(xc)
        ys.append(np.full(xc.shape[0], c, dtype=y.dtype))
    return np.concatenate(xs), np.concatenate(ys)
