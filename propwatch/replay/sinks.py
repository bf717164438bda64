"""Where replay output goes. Every sink gets the same estimates, events and summary.

A sink implements :class:`Sink`. The engine calls ``open`` once before the first window,
``estimate`` for each window in order, ``event`` for each decision (right after the estimate
that triggered it) and ``close`` with the summary at the end. If the replay fails after
``open``, the engine calls ``abort()`` on sinks that define it (file sinks delete their
temporary file there, so a failed run leaves no partial output) and never calls ``close``.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from pathlib import Path
from typing import IO, TYPE_CHECKING, Protocol, runtime_checkable

from propwatch.errors import InvalidValueError
from propwatch.replay.events import Estimate, Event, Summary

if TYPE_CHECKING:
    from propwatch.flight import Flight
    from propwatch.models.cascade import Cascade

log = logging.getLogger(__name__)


@runtime_checkable
class Sink(Protocol):
    """Consumer of a replay's estimates, events and summary."""

    def open(self, flight: Flight, model: Cascade) -> None:
        """Called once before the first estimate with the flight being replayed and the model."""

    def estimate(self, e: Estimate) -> None:
        """One window's estimate, in replay order."""

    def event(self, e: Event) -> None:
        """A damage declared or cleared."""

    def close(self, summary: Summary) -> None:
        """The replay finished; write what is left and release resources."""


class _AtomicFile:
    """A text file written under a temporary name next to ``path`` and renamed on commit."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise InvalidValueError(f"cannot write {self.path}: folder {self.path.parent} does not exist")
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        self.tmp = Path(tmp)
        self.fh: IO[str] = os.fdopen(fd, "w", encoding="utf-8")

    def commit(self) -> None:
        self.fh.close()
        os.replace(self.tmp, self.path)

    def discard(self) -> None:
        self.fh.close()
        self.tmp.unlink(missing_ok=True)


class JsonlSink:
    """JSON lines file: one object per estimate and event, the summary last (see README)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._file: _AtomicFile | None = None

    def open(self, flight: Flight, model: Cascade) -> None:
        self._file = _AtomicFile(self.path)

    def _write(self, obj: dict) -> None:
        assert self._file is not None, "JsonlSink used before open()"
        self._file.fh.write(json.dumps(obj, allow_nan=False) + "\n")

    def estimate(self, e: Estimate) -> None:
        self._write(e.to_dict())

    def event(self, e: Event) -> None:
        self._write(e.to_dict())

    def close(self, summary: Summary) -> None:
        self._write(summary.to_dict())
        assert self._file is not None
        self._file.commit()
        self._file = None
        log.info("wrote %s", self.path)

    def abort(self) -> None:
        if self._file is not None:
            self._file.discard()
            self._file = None
