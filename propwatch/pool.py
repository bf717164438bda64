"""Worker processes that end with their parent's run: one process pool for every parallel job.

Workers ignore SIGINT (the parent decides what an interrupt means); if the parent's work fails
or is interrupted, the workers are terminated at once instead of finishing their tasks, so no
process outlives an interrupted command.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from multiprocessing.context import BaseContext
from typing import Any


def _start(initializer: Callable[..., None] | None, initargs: tuple[Any, ...]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if initializer is not None:
        initializer(*initargs)


@contextmanager
def process_pool(
    workers: int,
    mp_context: BaseContext | None = None,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
) -> Iterator[ProcessPoolExecutor]:
    """A ProcessPoolExecutor of ``workers`` processes, terminated when the block raises."""
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp_context, initializer=_start, initargs=(initializer, initargs))
    try:
        yield pool
    except BaseException:
        for process in list(getattr(pool, "_processes", {}).values()):  # no public way to stop a busy worker
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
