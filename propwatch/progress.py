"""Progress reporting: one callback type for every long step of the library.

A :data:`Progress` is called as ``progress(step, fraction)``: ``step`` names what runs
(``"simulate"``, ``"features"``, ``"train"``, ``"predict"``, ``"convert"``, ``"scan"``, ...) and
``fraction`` is its share done, 0 to 1. The command line shows one bar a step.
"""

from __future__ import annotations

from collections.abc import Callable

Progress = Callable[[str, float], None]


def notify(progress: Progress | None, step: str, done: float, total: float) -> None:
    """``progress(step, done / total)`` if there is a progress callback."""
    if progress is not None:
        progress(step, done / total if total else 1.0)
