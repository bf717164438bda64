"""``propwatch demo``: the whole method on built-in simulated flights, no data, no network.

It gets the default model (trained on a simulated F450 campaign, or loaded from the cache),
simulates one damaged and one healthy F450 flight (or loads them from the cache), replays both
as fast as possible through the detector, and writes both recordings into one .rrd.

The cache (:func:`propwatch.cache.cache_dir`) holds the default model
(``default-f450-*.pwm``) and the demo flights (``demo-*.mcap``); delete the folder to start
over. Progress steps: ``simulate``, ``features``, ``train`` (the default model, first run only),
``flights``, ``replay damaged``, ``replay healthy``, ``write``.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from propwatch import __version__
from propwatch.atomic import AtomicFile
from propwatch.cache import cache_dir, cache_key
from propwatch.errors import InvalidValueError, PropwatchError
from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.paths import check_outputs
from propwatch.progress import Progress
from propwatch.sim_version import SIM_VERSION

if TYPE_CHECKING:
    from propwatch.replay.events import Estimate, Event, Summary

log = logging.getLogger(__name__)

#: The demo's two flights: (name, label, simulator seed). Seeds differ from the training
#: campaign's, so the model has not seen these flights.
DEMO_FLIGHTS: tuple[tuple[str, str, int], ...] = (
    ("damaged", "asymmetric:0:15@1", 101),
    ("healthy", "none", 102),
)
DEMO_DURATION_S = 60.0


@dataclass(frozen=True)
class DemoFlight:
    """One replayed demo flight: its name, true label and the detector's summary."""

    name: str
    label: DamageLabel
    summary: Summary


def demo_flight_path(name: str, label: str, seed: int) -> Path:
    """The cached .mcap of one demo flight (keyed by propwatch and simulator versions and the recipe)."""
    return cache_dir() / f"demo-{cache_key([__version__, SIM_VERSION, label, seed, DEMO_DURATION_S])}-{name}.mcap"


def demo_flights(progress: Progress | None = None) -> list[tuple[str, Flight]]:
    """The demo flights, from the cache or simulated (and cached)."""
    from propwatch.flightfile import read_flight, write_flight
    from propwatch.sim import simulate

    out = []
    for i, (name, label, seed) in enumerate(DEMO_FLIGHTS):
        path = demo_flight_path(name, label, seed)
        flight = None
        if path.is_file():
            try:
                flight = read_flight(path)
            except PropwatchError as exc:
                log.warning("cached demo flight %s is unusable (%s); simulating again", path, exc)
        if flight is None:
            flight = simulate("f450", label, duration=DEMO_DURATION_S, seed=seed)
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                write_flight(flight, path)
            except OSError as exc:
                log.warning("could not cache the demo flight at %s: %s", path, exc)
        out.append((name, flight))
        if progress:
            progress("flights", (i + 1) / len(DEMO_FLIGHTS))
    return out


class _ReplayProgress:
    """A sink that reports how far through the flight the replay is."""

    needs_samples = False

    def __init__(self, stage: str, progress: Progress) -> None:
        self.stage, self.progress, self.t0, self.t1 = stage, progress, 0.0, 1.0

    def open(self, flight: Flight, model: object) -> None:
        self.t0, self.t1 = flight.t_start, max(flight.t_end, flight.t_start + 1e-9)

    def estimate(self, e: Estimate) -> None:
        if e.index % 16 == 0:
            self.progress(self.stage, (e.t - self.t0) / (self.t1 - self.t0))

    def event(self, e: Event) -> None:
        pass

    def close(self, summary: Summary) -> None:
        self.progress(self.stage, 1.0)

    def abort(self) -> None:
        pass


def merge_rrds(parts: list[Path], out: Path) -> None:
    """Write ``out`` holding every recording of ``parts`` (``rerun rrd optimize``: merged, and the
    chunks of each entity compacted, which saves each small chunk's schema; concatenated .rrd
    files do not read back) via a temporary file renamed into place."""
    merged = AtomicFile(out)
    try:
        cmd = [sys.executable, "-m", "rerun_cli", "rrd", "optimize", *map(str, parts), "-o", str(merged.tmp)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise PropwatchError(f"rerun rrd optimize failed writing {out}: {done.stderr.strip()[-400:]}")
        merged.commit()
    finally:
        merged.discard()


def run_demo(out: str | os.PathLike[str] = "demo.rrd", progress: Progress | None = None) -> list[DemoFlight]:
    """Run the demo and write ``out``; return each flight's true label and verdict."""
    from propwatch.models.default import default_model, default_model_path
    from propwatch.replay.engine import Replayer
    from propwatch.viz import RerunSink

    out = Path(out)
    if out.suffix.lower() != ".rrd":
        raise InvalidValueError(f"the demo writes a Rerun recording: {out} should end in .rrd")
    check_outputs([out])
    if progress and not default_model_path().is_file():
        progress("simulate", 0.0)  # the bar starts now; the campaign reports per finished batch
    model = default_model(progress)
    if progress:
        progress("flights", 0.0)
    flights = demo_flights(progress)
    results = []
    with tempfile.TemporaryDirectory(prefix="propwatch-demo-", dir=out.parent) as tmp:
        parts = []
        for name, flight in flights:
            part = Path(tmp) / f"{name}.rrd"
            truth = flight.label or DamageLabel.none()
            # one application per flight: each opens at its own moment (Rerun keeps one active
            # blueprint per application)
            sinks: list = [RerunSink(part, name=f"{name} flight (truth: {truth})", application_id=f"propwatch {name}")]
            if progress:
                progress(f"replay {name}", 0.0)
                sinks.append(_ReplayProgress(f"replay {name}", progress))
            summary = Replayer(flight, model, speed="max", sinks=sinks).run()
            results.append(DemoFlight(name, truth, summary))
            parts.append(part)
        if progress:
            progress("write", 0.0)
        merge_rrds(parts, out)
    if progress:
        progress("write", 1.0)
    return results
