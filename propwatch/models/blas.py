"""One-thread BLAS for the detector's matrix products, and how many threads the detector may use.

The products here are small or medium (a flight's windows against a few hundred columns), and
on a machine shared with other work OpenBLAS's worker threads spin and wait for cores, so one
thread is faster. ``single_thread()`` limits BLAS to one thread for a block (a few
microseconds per call, so it also suits replay's one-window predictions). The fast feature
extractor runs a thread per usable core; ``limit_threads(n)`` and ``threads_at_most(n)`` cap that
(a scan's workers each take their share of the cores, so they do not fight).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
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


#: The most threads the detector may use in this thread's context (None: a thread per usable core).
_MAX_THREADS: ContextVar[int | None] = ContextVar("propwatch_max_threads", default=None)


def limit_threads(n: int | None) -> None:
    """Let the detector use at most ``n`` threads from now on in this thread (a pool worker's
    initialiser calls it in the thread that runs the tasks); None: a thread per usable core."""
    _MAX_THREADS.set(None if n is None else max(1, int(n)))


@contextmanager
def threads_at_most(n: int) -> Iterator[None]:
    """Run the block with the detector on at most ``n`` threads (this thread only)."""
    token = _MAX_THREADS.set(max(1, int(n)))
    try:
        yield
    finally:
        _MAX_THREADS.reset(token)


def threads() -> int:
    """Threads the detector may use: the usable cores, at most the cap set here."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    cap = _MAX_THREADS.get()
    return cores if cap is None else min(cores, cap)
