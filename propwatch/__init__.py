"""propwatch: find damaged propellers in multirotor flight logs."""

from propwatch.errors import PropwatchError
from propwatch.flight import Flight, Source, Stream
from propwatch.labels import DamageLabel
from propwatch.vehicle import PRESETS, Vehicle, load_vehicle

__version__ = "0.10.0"

__all__ = [
    "PRESETS",
    "DamageLabel",
    "Flight",
    "PropwatchError",
    "Source",
    "Stream",
    "Vehicle",
    "__version__",
    "load_vehicle",
]
