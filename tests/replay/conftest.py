"""A small real cascade, fitted once per session on tone flights (fast settings)."""

from __future__ import annotations

import pytest

from .helpers import tone_flight

TRAIN = ("none", "none", "asymmetric:0:15@1", "asymmetric:0:10@2", "symmetric:10:10@3", "asymmetric:5:20@4")


@pytest.fixture(scope="session")
def tiny_model():
    from propwatch.models.cascade import Cascade

    flights = [tone_flight(lab, seed=i, duration=15.0) for i, lab in enumerate(TRAIN)]
    return Cascade(augment="none", epochs=30, max_per_class=150, max_per_cut=40).fit(flights)
