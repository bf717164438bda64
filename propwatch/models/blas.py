"""One-thread BLAS for the detector's matrix products.

The products here are small or medium (a flight's windows against a few hundred columns), and
on a machine shared with other work OpenBLAS's worker threads spin and wait for cores, so one
thread is faster. ``single_thread()`` limits BLAS to one thread for a block (a few
microseconds per call, so it also suits replay's one-window predictions).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

import numpy as np
from threadpoolctl import ThreadpoolController


@lru_cache(maxsize=1)
def _controller() -> ThreadpoolController:
    np.ones(2) @ np.ones(2)  # make sure numpy's BLAS is loaded before it is looked up
    return ThreadpoolController()


@contextmanager
def single_thread() -> Iterator[None]:
    """Run the block with BLAS limited to one thread."""
    with _controller().limit(limits=1, user_api="blas"):
        yield
