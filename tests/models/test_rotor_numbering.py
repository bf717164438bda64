"""Rotors in the flight's numbering everywhere: a model trained on the paper's quad numbering,
a flight labelled in PX4 quad-x numbering, damaged on the same physical rotor (front-left:
paper rotor 2, PX4 rotor 3). Batch prediction, evaluate, scan and replay all say rotor 3."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from propwatch.errors import IncompatibleFlightError
from propwatch.flight import Stream
from propwatch.labels import DamageLabel
from propwatch.models.evaluate import evaluate
from propwatch.replay import Replayer
from propwatch.replay.scan import analyse_flight
from propwatch.vehicle import PRESETS, rotor_map


@pytest.fixture(scope="module")
def px4_flight(sim):
    """The simulated F450 flight damaged on paper rotor 2, relabelled in PX4 quad-x numbering."""
    paper = sim("asymmetric:10:20@2", 303)
    px4 = PRESETS["px4-quad-x"]
    perm = rotor_map(PRESETS["paper-quad"], px4)
    assert list(perm + 1) == [1, 3, 2, 4]  # paper rotor 2 (front-left) is PX4 rotor 3
    motors = np.empty_like(paper.motors.values)
    motors[:, perm] = paper.motors.values
    return dataclasses.replace(
        paper,
        vehicle=px4,
        label=DamageLabel("asymmetric", (10.0, 20.0), 3),
        motors=Stream(paper.motors.t, motors),
    )


def test_every_api_names_the_flights_own_rotor(fitted, px4_flight) -> None:
    assert fitted.vehicle.name == "paper-quad"
    p = fitted.predict(px4_flight)
    damaged = p.family == 1
    assert np.mean(p.rotor[damaged] == 3) > 0.7
    rep = evaluate(fitted, [px4_flight])
    assert rep["rotor"]["per_flight"] == [{"flight": rep["type"]["per_flight"][0]["flight"], "true": 3, "predicted": 3}]
    assert rep["rotor"]["accuracy"] > 0.7
    assert analyse_flight(px4_flight, fitted).rotor == 3
    assert Replayer(px4_flight, fitted, speed="max").run().rotor == 3


def test_an_other_layout_is_refused_by_every_api(fitted, px4_flight) -> None:
    hexa = dataclasses.replace(px4_flight, vehicle=PRESETS["hexa-x"], motors=None, label=DamageLabel.none())
    for call in (fitted.predict, lambda f: Replayer(f, fitted), lambda f: evaluate(fitted, [f])):
        with pytest.raises(IncompatibleFlightError, match="4-rotor vehicle .* 6 rotors"):
            call(hexa)
    mirrored = dataclasses.replace(
        px4_flight, vehicle=dataclasses.replace(PRESETS["paper-quad"], name="mirrored", spin=-PRESETS["paper-quad"].spin)
    )
    with pytest.raises(IncompatibleFlightError, match="rotor positions or spin directions differ"):
        fitted.predict(mirrored)
