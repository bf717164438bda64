"""Shared simulated flights for the simulator's tests (simulated once per session, short)."""

from __future__ import annotations

import pytest

from propwatch.labels import DamageLabel
from propwatch.sim import FlightSpec, simulate_batch

EFFECT_LABELS = (
    "none",
    "symmetric:10:10@1",
    "symmetric:15:15@1",
    "symmetric:20:20@1",
    "symmetric:25:25@1",
    "symmetric:40:40@1",
    "symmetric:20:20@2",
    "symmetric:20:20@3",
    "symmetric:20:20@4",
    "asymmetric:0:5@1",
    "asymmetric:0:10@1",
    "asymmetric:0:15@1",
    "asymmetric:10:15@1",
    "longitudinal:10:10@1",
    "longitudinal:40:40@1",
)


@pytest.fixture(scope="session")
def effect_flights() -> dict:
    """One 24 s F450 flight per label of EFFECT_LABELS, simulated in one batch, by label text."""
    specs = [FlightSpec(DamageLabel.parse(t), 7, {}) for t in EFFECT_LABELS]
    return dict(zip(EFFECT_LABELS, simulate_batch("f450", specs, 24.0)))
