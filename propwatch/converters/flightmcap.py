"""propwatch's own MCAP flight files (see :mod:`propwatch.flightfile`), so every reader takes them."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from propwatch.converters.common import resolve_label
from propwatch.flight import Flight
from propwatch.flightfile import read_flight
from propwatch.labels import DamageLabel
from propwatch.vehicle import Vehicle, load_vehicle


def read(path: str | Path, *, vehicle: Vehicle | str | None = None, label: DamageLabel | str | None = None) -> Flight:
    """Read a flight file; ``vehicle`` and ``label`` replace the stored ones when given."""
    flight = read_flight(path)
    if vehicle is not None:
        flight = replace(flight, vehicle=vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle))
    if label is not None:
        flight = replace(flight, label=resolve_label(label))
    return flight
