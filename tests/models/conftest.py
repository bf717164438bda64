"""Labelled flights for the models tests: the shared tone flights (tests/tone_flights.py) and
short simulated campaigns."""

from __future__ import annotations

import pytest

from tone_flights import tone_flight

from propwatch.flight import Flight

CAMPAIGN = (
    "none",
    "none",
    "symmetric:10:10@1",
    "symmetric:20:20@2",
    "symmetric:30:30@3",
    "asymmetric:0:10@4",
    "asymmetric:10:20@1",
    "longitudinal:20:20@2",
    "longitudinal:40:40@3",
)


@pytest.fixture(scope="session")
def synth():
    return tone_flight


@pytest.fixture(scope="session")
def synth_campaign() -> list[Flight]:
    return [tone_flight(lab, seed=i, duration=12.0) for i, lab in enumerate(CAMPAIGN)]


@pytest.fixture(scope="session")
def sim():
    """propwatch.sim.simulate for F450 flights of 20 s, memoised per (label, seed)."""
    from functools import lru_cache

    from propwatch.sim import simulate

    @lru_cache(maxsize=None)
    def fly(label: str, seed: int = 0) -> Flight:
        return simulate("f450", label, duration=20.0, seed=seed)

    return fly


@pytest.fixture(scope="session")
def training_flights() -> list[Flight]:
    """A short simulated paper campaign (rotor 1) with six extra healthy flights, so that 'none'
    is not one flight's quirks."""
    from propwatch.sim import campaign

    return campaign("paper", rotors="1", duration=20.0, seed=0, extra_healthy=6)


@pytest.fixture(scope="session")
def fitted(training_flights):
    """A cascade fitted on ``training_flights`` (symmetry augmentation; few epochs, few windows
    per cut: behaviour and coarse accuracy, not the paper's numbers)."""
    from propwatch.models.cascade import Cascade

    return Cascade(epochs=30, max_per_cut=200).fit(training_flights)


@pytest.fixture(scope="session")
def fitted_cross(training_flights):
    """The same cascade with the cross block (FeatureConfig(cross=True))."""
    from propwatch.models.cascade import Cascade
    from propwatch.models.features import FeatureConfig

    return Cascade(FeatureConfig(cross=True), epochs=30, max_per_cut=200).fit(training_flights)
