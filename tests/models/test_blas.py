import multiprocessing
import os
import threading

import numpy as np
import pytest

from propwatch.models import blas, features
from propwatch.models.features import FeatureConfig
from propwatch.pool import process_pool
from propwatch.replay.scan import _limit_threads


def _usable() -> int:
    return len(os.sched_getaffinity(0))


def test_threads_default_to_the_usable_cores_and_caps_are_scoped():
    assert blas.threads() == _usable()
    with blas.threads_at_most(1):
        assert blas.threads() == 1
        seen = []
        t = threading.Thread(target=lambda: seen.append(blas.threads()))
        t.start()
        t.join()
        assert seen == [_usable()]  # another thread keeps its own setting
    assert blas.threads() == _usable()
    with blas.threads_at_most(10_000):
        assert blas.threads() == _usable()  # never more than the cores


def test_limit_threads_lasts_in_its_thread():
    seen = []

    def worker() -> None:
        blas.limit_threads(1)
        seen.append(blas.threads())
        blas.limit_threads(None)
        seen.append(blas.threads())

    t = threading.Thread(target=worker)
    t.start()
    t.join()
    assert seen == [1, _usable()]
    assert blas.threads() == _usable()


def test_capped_features_start_no_thread_pool_and_equal_the_threaded_ones(monkeypatch):
    cfg = FeatureConfig("fast")
    x = np.random.default_rng(0).standard_normal((cfg.window + 40 * features.CHUNK_WINDOWS * cfg.stride // 8, 10))
    threaded = cfg.matrix_features(x)

    class NoPool:
        def __init__(self, *a, **k) -> None:
            raise AssertionError("a thread pool was started")

    monkeypatch.setattr(features, "ThreadPoolExecutor", NoPool)
    with blas.threads_at_most(1):
        single = cfg.matrix_features(x)
    np.testing.assert_array_equal(single, threaded)


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork")
def test_scan_pool_workers_run_the_detector_on_their_share():
    with process_pool(2, multiprocessing.get_context("fork"), initializer=_limit_threads, initargs=(1,)) as pool:
        assert pool.submit(blas.threads).result() == 1
