"""RerunSink: the replay Sink that writes a Rerun recording (.rrd file and/or live viewer)."""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from propwatch.labels import DETECTION, FAMILIES
from propwatch.viz.entities import APPLICATION_ID
from propwatch.viz.recording import FlightRecording

if TYPE_CHECKING:
    from propwatch.flight import Flight, Stream
    from propwatch.models.cascade import Cascade
    from propwatch.replay.events import Estimate, Event, Summary
    from propwatch.replay.source import SourceInfo

#: Estimates are sent in batches of this many windows to a file (bounded memory, bulk sends; a
#: 75 s flight's ~500 windows in one chunk per view, each chunk carrying its own schema)...
FILE_BATCH = 1024
#: ... and to a live viewer every this many wall-clock seconds: each send is a chunk per view
#: with its own schema, which a viewer decodes one by one, so one window per send would make
#: the stream many times the file's size and leave a slow viewer behind.
LIVE_FLUSH_S = 0.5


class RerunSink:
    """Writes the replay to ``path`` (.rrd, atomically: nothing is left if the replay fails) and,
    with ``live``, streams it to a Rerun viewer (spawned, or the one already running).

    ``name`` is the recording's name in the viewer (default: the flight's file name);
    ``application_id`` its Rerun application (see :class:`FlightRecording`).

    A file alone takes a streamed flight block by block (:meth:`open_blocks`, :meth:`samples`),
    so a replay with a recording keeps the replay's bounded memory.
    """

    def __init__(
        self, path: str | os.PathLike[str] | None = None, live: bool = False, name: str | None = None,
        application_id: str = APPLICATION_ID,
    ) -> None:
        self.path = Path(path) if path is not None else None
        self.live = live
        self.name = name
        self.application_id = application_id
        self._recording: FlightRecording | None = None
        self._pending: list[Estimate] = []
        self._flushed = time.monotonic()

    @property
    def needs_samples(self) -> bool:
        """A live viewer is shown the flight's rotor frequency from the start, which takes the
        whole flight; a file gets it at the end."""
        return self.live

    def open(self, flight: Flight, model: Cascade) -> None:
        self._open(flight, model, None)

    def open_blocks(self, info: SourceInfo, model: Cascade) -> None:
        self._open(info.flight, model, (info.t_start, info.t_end))

    def samples(self, block: Mapping[str, Stream]) -> None:
        self._rec().add_samples(block)

    def _open(self, flight: Flight, model: Cascade, span: tuple[float, float] | None) -> None:
        name = self.name or (Path(flight.source.path).name if flight.source.path else None)
        self._recording = FlightRecording(self.path, live=self.live, name=name, application_id=self.application_id)
        self._recording.start(
            flight, model.feature_config, trim_history=model.uses_trim_history and not model.detection_only,
            cut_max_mm=max(model.trained_max_sum_mm.values(), default=None),
            classes=DETECTION if model.detection_only else FAMILIES, span=span,
        )

    def estimate(self, e: Estimate) -> None:
        self._pending.append(e)
        if len(self._pending) >= FILE_BATCH or (self.live and time.monotonic() - self._flushed >= LIVE_FLUSH_S):
            self._flush()

    def event(self, e: Event) -> None:
        self._flush()
        self._rec().add_event(e)

    def close(self, summary: Summary) -> None:
        self._flush()
        self._rec().finish(summary)
        self._recording = None

    def abort(self) -> None:
        self._pending = []
        if self._recording is not None:
            self._recording.abort()
            self._recording = None

    def _flush(self) -> None:
        if self._pending:
            self._rec().add_estimates(self._pending)
            self._pending = []
        self._flushed = time.monotonic()

    def _rec(self) -> FlightRecording:
        assert self._recording is not None, "RerunSink used before open()"
        return self._recording
