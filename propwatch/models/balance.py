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
    """Balanced (x, y): every class cut to the smallest class's size by K-means centroids.

    The smallest class keeps its samples, as in the paper. ``max_per_class`` only bounds the
    cost: when even the smallest class is larger, every class is first subsampled at random to
    that many samples (real windows, which classify new windows better than centroids).
    """
    classes, counts = np.unique(y, return_counts=True)
    if max_per_class is not None and counts.min() > max_per_class:
        rng = np.random.default_rng(seed)
        idx = np.concatenate([rng.permutation(np.flatnonzero(y == c))[:max_per_class] for c in classes])
        return x[np.sort(idx)], y[np.sort(idx)]
    return kmeans_cap(x, y, max(int(counts.min()), 1), seed)


def kmeans_cap(
    x: np.ndarray, y: np.ndarray, cap: int, seed: int = 0, dims: int = 32
) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) with every class of more than ``cap`` samples replaced by ``cap`` centroids.

    Clusters are found in the class's leading ``dims`` principal components (K-means cost grows
    with the dimension; 32 of 222 keep nearly all the spread), with a few passes of
    MiniBatchKMeans; each centroid is then the mean of its members in the full feature space,
    so it is a true cluster centroid. Empty clusters are dropped.
    """
    import scipy.sparse
    from sklearn.cluster import MiniBatchKMeans  # training only: keeps scikit-learn and scipy out of inference

    xs, ys = [], []
    for i, c in enumerate(np.unique(y)):
        xc = x[y == c]
        if xc.shape[0] > cap:
            z = xc - xc.mean(axis=0)
            if xc.shape[1] > dims:
                rng = np.random.default_rng(seed + i)
                sample = z[rng.choice(z.shape[0], min(z.shape[0], 4000), replace=False)]
                z = z @ np.linalg.svd(sample, full_matrices=False)[2][:dims].T
            km = MiniBatchKMeans(
                n_clusters=cap,
                init="random",
                random_state=seed + i,
                n_init=1,
                batch_size=max(1024, 3 * cap),
                max_iter=3,
            )
            labels = km.fit(z).labels_
            counts = np.bincount(labels, minlength=cap)
            members = scipy.sparse.csr_matrix(
                (np.ones(labels.size), (labels, np.arange(labels.size))), shape=(cap, labels.size)
            )
            xc = np.asarray(members @ xc)[counts > 0] / counts[counts > 0, None]
        xs.append(xc)
        ys.append(np.full(xc.shape[0], c, dtype=y.dtype))
    return np.concatenate(xs), np.concatenate(ys)
