"""Healthy-only models, unfamiliar windows and carrying a model to another vehicle."""

from __future__ import annotations

import copy
import dataclasses
import json
import re

import numpy as np
import pytest

from propwatch.errors import IncompatibleFlightError, InvalidValueError, ModelError
from propwatch.flight import Flight, Stream
from propwatch.flightfile import write_flight
from propwatch.labels import DETECTION
from propwatch.models.cascade import Cascade
from propwatch.models.evaluate import evaluate
from propwatch.models.features import FeatureConfig
from propwatch.models.inputs import StageInputs
from propwatch.models.modelfile import load_model, save_model
from propwatch.models.novelty import FALSE_ALARM
from propwatch.models.transfer import rotor_frequency, scaled_config
from propwatch.replay import Replayer
from propwatch.replay.clock import FakeClock
from propwatch.replay.decision import DecisionLayer
from propwatch.replay.events import Estimate
from propwatch.replay.sinks import JsonlSink
from propwatch.vehicle import PRESETS
from tests.models.test_cli_models import one_error, run_cli


def stretched(flight: Flight, factor: float) -> Flight:
    """The same flight slowed down in time by ``factor``: every frequency (rotor line,
    manoeuvres) times 1 / factor, the log rate too, as for a vehicle with slower rotors."""
    def s(x: Stream | None) -> Stream | None:
        return None if x is None else dataclasses.replace(x, t=x.t * factor)

    return dataclasses.replace(flight, acc=s(flight.acc), gyro=s(flight.gyro), torque=s(flight.torque),
                               thrust=s(flight.thrust), motors=s(flight.motors))


@pytest.fixture(scope="module")
def healthy_model():
    from tests.tone_flights import tone_flight

    return Cascade().fit([tone_flight("none", seed=s, duration=20.0) for s in (1, 2, 3)])


def damaged_share(model: Cascade, flight: Flight) -> float:
    return float(np.mean(1.0 - model.predict(flight).type_probs[:, 0] >= 0.5))


def test_healthy_flights_alone_give_a_healthy_only_model(healthy_model, synth, tmp_path) -> None:
    m = healthy_model
    assert m.detection_only and m.families == ("none",) and m.summary_["healthy_only"]
    p = m.predict(synth("none", seed=7, duration=20.0))
    assert p.classes == DETECTION and p.rotor_probs.shape[1] == 0 and p.detection_only
    # the threshold is set for FALSE_ALARM on held-out flights; three short training flights set it
    # roughly, and the novelty history makes exceedances come in runs: new healthy flights stay within
    # ten times it, damaged ones far above
    healthy = [np.mean(m.predict(synth("none", seed=s, duration=20.0)).novelty > 1.0) for s in (7, 8, 9, 10)]
    assert np.mean(healthy) < 10 * FALSE_ALARM
    assert damaged_share(m, synth("asymmetric:0:15@1", seed=8, duration=20.0)) > 0.9
    path = save_model(m, tmp_path / "h.pwm")
    back = load_model(path)
    assert back.detection_only
    np.testing.assert_array_equal(back.predict(synth("asymmetric:0:15@1", seed=8, duration=20.0)).type_probs,
                                  m.predict(synth("asymmetric:0:15@1", seed=8, duration=20.0)).type_probs)


def test_the_change_says_vibration_or_trim(healthy_model, synth) -> None:
    # a larger 1/rev line: a vibration change in the band that holds it
    p = healthy_model.predict(synth("asymmetric:0:15@1", seed=8, duration=20.0))
    changes = [c for c in p.change if c]
    assert changes and all(c.startswith("vibration:") for c in changes)
    # the rotor line of a 0/15 mm cut moves to 83.5 + 0.35 * 15 Hz: inside the 86-91 Hz band
    assert sum("86-91 Hz higher" in c for c in changes) > len(changes) / 2
    # a steady roll command on a healthy flight (a centre of mass off to one side): a trim change
    f = synth("none", seed=9, duration=20.0)
    leaning = dataclasses.replace(f, torque=dataclasses.replace(f.torque, values=f.torque.values + [0.1, 0.0, 0.0]))
    p = healthy_model.predict(leaning)
    changes = [c for c in p.change if c]
    assert np.mean(1.0 - p.type_probs[:, 0] >= 0.5) > 0.9
    assert sum(c.startswith("trim: torque_roll mean command higher") for c in changes) > len(changes) / 2


def test_a_replay_of_a_healthy_only_model_says_what_it_cannot_tell(healthy_model, synth, tmp_path) -> None:
    out = tmp_path / "r.jsonl"
    summary = Replayer(synth("asymmetric:0:15@1", seed=8, duration=20.0), healthy_model, FakeClock(), speed="max",
                       sinks=[JsonlSink(out)]).run()
    assert summary.verdict == "damaged" and summary.rotor is None and summary.family is None and summary.detection_only
    assert "type, size and rotor not available" in summary.sentence() and "86-91 Hz" in summary.sentence()
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    est = [d for d in lines if d["kind"] == "estimate"]
    assert set(est[0]["type_probs"]) == {"none", "damaged"} and est[0]["rotor_probs"] == []
    healthy = Replayer(synth("none", seed=7, duration=20.0), healthy_model, FakeClock(), speed="max").run()
    assert healthy.verdict == "healthy"


def test_evaluate_reports_healthy_against_damaged(healthy_model, synth) -> None:
    flights = [synth("none", seed=7, duration=20.0), synth("asymmetric:0:15@1", seed=8, duration=20.0),
               synth("symmetric:10:10@2", seed=9, duration=20.0)]
    rep = evaluate(healthy_model, flights)
    assert rep["type"]["labels"] == ["none", "damaged"] and rep["rotor"]["confusion"] is None
    shares = [damaged_share(healthy_model, f) for f in flights]
    assert rep["detection"]["windows_healthy_right"] == pytest.approx(1 - shares[0])
    n = [len(healthy_model.predict(f)) for f in flights]
    want = ((1 - shares[0]) + (shares[1] * n[1] + shares[2] * n[2]) / (n[1] + n[2])) / 2
    assert rep["detection"]["windows_balanced"] == pytest.approx(want)
    assert rep["detection"]["healthy_flights_declared_damaged"] == 0


def test_a_cascade_marks_windows_unlike_its_training_data(synth) -> None:
    from tests.tone_flights import fit_tiny_model

    model = fit_tiny_model()
    familiar = model.predict(synth("none", seed=11, duration=15.0))
    assert familiar.unfamiliar is not None and familiar.unfamiliar.mean() < 0.1
    f = synth("none", seed=11, duration=15.0)
    rng = np.random.default_rng(0)
    shaken = dataclasses.replace(f, gyro=dataclasses.replace(f.gyro, values=f.gyro.values + rng.normal(0, 0.5, f.gyro.values.shape)))
    assert model.predict(shaken).unfamiliar.mean() > 0.9


def test_mostly_unfamiliar_windows_are_not_called_healthy() -> None:
    def est(i: int, unfamiliar: bool) -> Estimate:
        return Estimate(0.1 * i, i, {"none": 0.9, "sym_asym": 0.05, "longitudinal": 0.05}, 0.0, 0.0, [0.25] * 4, 0.0,
                        np.zeros(1), unfamiliar=unfamiliar)

    for share, verdict in ((0.3, "healthy"), (0.7, "inconclusive")):
        layer = DecisionLayer(4)
        for i in range(40):
            layer.update(est(i, i < share * 40))
        s = layer.summary()
        assert s.verdict == verdict and s.unfamiliar_fraction == pytest.approx(share)


def test_rotor_frequency_finds_the_1rev_line(synth) -> None:
    f = synth("none", seed=3, duration=20.0)
    assert rotor_frequency([f], f.vehicle).hz == pytest.approx(83.5, abs=0.5)  # the tone flights' rotor line
    assert rotor_frequency([stretched(f, 1.25)], f.vehicle).hz == pytest.approx(83.5 / 1.25, abs=0.5)


def test_calibrate_carries_a_model_to_a_vehicle_with_slower_rotors(synth) -> None:
    from tests.tone_flights import TRAIN, tone_flight

    flights = [tone_flight(lab, seed=i, duration=15.0) for i, lab in enumerate(TRAIN)]
    model = Cascade(FeatureConfig(signals=("acc", "gyro")), augment="none", epochs=30, max_per_class=150, max_per_cut=40).fit(flights)
    other = [stretched(synth(lab, seed=20 + i, duration=25.0), 1.25) for i, lab in enumerate(("none", "none", "asymmetric:0:15@1"))]
    calibrated = copy.deepcopy(model).calibrate([other[0]])
    cal = calibrated.summary_["calibration"]
    assert cal["band_ratio"] == pytest.approx(1 / 1.25, abs=0.01)
    assert calibrated.feature_config.fs == pytest.approx(222 / 1.25, abs=1.0)
    assert calibrated.feature_config.bands[0] == pytest.approx((0.8, 4.8), abs=0.02)
    assert damaged_share(calibrated, other[1]) < 0.1  # a healthy flight it was not calibrated on
    assert damaged_share(calibrated, other[2]) > 0.8
    # on another vehicle, healthy against damaged is its own healthy windows' novelty stage
    assert calibrated.healthy_gate_ and not model.healthy_gate_
    p = calibrated.predict(other[2])
    np.testing.assert_allclose(1.0 - p.type_probs[:, 0], calibrated.novelty_.p_novel(p.novelty), atol=1e-12)
    assert p.unfamiliar is None and cal["healthy_gate"]["held_out_parts"] == 5
    # the calibration flight's healthy levels are the training vehicle's
    x = calibrated._checked_features(calibrated.feature_config.flight_features(other[0])[1])
    med = np.median(StageInputs(calibrated.feature_config, x).stack(calibrated.novelty_.blocks), axis=0)
    np.testing.assert_allclose(med, calibrated.healthy_profile_, atol=1e-6)


def test_calibrate_refuses_what_it_cannot_carry(synth) -> None:
    from tests.tone_flights import fit_tiny_model

    model = fit_tiny_model()
    with pytest.raises(InvalidValueError, match="labelled asymmetric"):
        model.calibrate([synth("asymmetric:0:15@1", seed=3, duration=8.0)])
    hexa = dataclasses.replace(synth("none", seed=3, duration=8.0), vehicle=PRESETS["hexa-x"])
    with pytest.raises(IncompatibleFlightError, match="healthy-only model"):
        model.calibrate([hexa])
    quiet = synth("none", seed=3, duration=8.0)
    still = dataclasses.replace(quiet, acc=dataclasses.replace(quiet.acc, values=np.zeros_like(quiet.acc.values) + [0, 0, -9.81]),
                                gyro=dataclasses.replace(quiet.gyro, values=np.zeros_like(quiet.gyro.values)))
    with pytest.raises(InvalidValueError, match="no hover to measure"):
        model.calibrate([still])
    calibrated = copy.deepcopy(model).calibrate([synth("none", seed=4, duration=8.0)])
    before = (calibrated.feature_config, calibrated.adapter_)
    with pytest.raises(IncompatibleFlightError, match="torque"):
        calibrated.calibrate([dataclasses.replace(synth("none", seed=5, duration=8.0), torque=None)])
    assert (calibrated.feature_config, calibrated.adapter_) == before  # refused untouched
    with pytest.raises(InvalidValueError, match="scaled .* reach 212 Hz, above the Nyquist frequency of its 222 Hz logs"):
        scaled_config(FeatureConfig(), 2.0, 222.0)  # rotors twice as fast, logs no faster


def test_cli_trains_a_healthy_only_model_and_refuses_a_rotor_question(capsys, monkeypatch, tmp_path, synth) -> None:
    data = tmp_path / "healthy"
    data.mkdir()
    for s in (1, 2):
        write_flight(synth("none", seed=s, duration=15.0), data / f"h{s}.mcap")
    model = tmp_path / "h.pwm"
    code, out, err = run_cli(capsys, monkeypatch, "train", data, "-o", model)
    assert code == 0, err
    assert "healthy-only model" in " ".join(out.split())
    write_flight(synth("symmetric:20:20@1", seed=3, duration=8.0), tmp_path / "d.mcap")
    code, _, err = run_cli(capsys, monkeypatch, "evaluate", model, tmp_path / "d.mcap", "--logo", "20-20")
    assert code == 2
    one_error(err, "healthy-only model", "no size")


def test_a_damage_seen_only_on_unfamiliar_windows_says_so() -> None:
    def est(i: int, unfamiliar: bool, rotor: int) -> Estimate:
        probs = [0.0] * 4
        probs[rotor - 1] = 0.9
        return Estimate(0.1 * i, i, {"none": 0.05, "sym_asym": 0.9, "longitudinal": 0.05}, 12.0, 3.0, probs, 0.0,
                        np.zeros(1), unfamiliar=unfamiliar, change="vibration: acc_z 66-71 Hz higher (5.0 sd)")

    layer = DecisionLayer(4)
    for i in range(30):
        layer.update(est(i, True, 1))
    s = layer.summary()
    assert s.verdict == "damaged" and s.rotor == 1 and s.family == "sym_asym" and s.from_unfamiliar
    assert "unlike the model's training flights: take type, size and rotor with caution" in s.sentence()
    # familiar windows, where there are any, outvote unfamiliar ones
    layer = DecisionLayer(4)
    for i in range(30):
        layer.update(est(i, i % 3 != 0, 1 if i % 3 else 2))
    s = layer.summary()
    assert s.rotor == 2 and not s.from_unfamiliar and "caution" not in s.sentence()


def test_the_gate_shares_p_damage_as_the_type_stage_does() -> None:
    from propwatch.models.cascade import _gated

    probs = np.array([[0.9, 0.075, 0.025], [0.2, 0.0, 0.8], [1.0, 0.0, 0.0]])
    out = _gated(probs, np.array([0.6, 0.1, 0.5]))
    np.testing.assert_allclose(out.sum(axis=1), 1.0)
    np.testing.assert_allclose(out[:, 0], [0.4, 0.9, 0.5])
    np.testing.assert_allclose(out[0, 1:], [0.45, 0.15])  # the type stage's 3 : 1
    np.testing.assert_allclose(out[1, 1:], [0.0, 0.1])
    np.testing.assert_allclose(out[2, 1:], [0.25, 0.25])  # nothing to share by: evenly


def test_a_carried_model_keeps_its_gate_in_the_file(capsys, monkeypatch, synth, tmp_path) -> None:
    from tests.tone_flights import fit_tiny_model

    model = fit_tiny_model()
    other = stretched(synth("none", seed=21, duration=20.0), 1.25)
    carried = copy.deepcopy(model).calibrate([other])
    assert carried.healthy_gate_
    # carried back to a vehicle like the training one, it would judge by the other vehicle's windows
    back = copy.deepcopy(carried)
    with pytest.raises(InvalidValueError, match="calibrate the model as trained"):
        back.calibrate([synth("none", seed=23, duration=20.0)])
    assert back.feature_config == carried.feature_config and back.healthy_gate_  # refused untouched
    (tmp_path / "vehicle").mkdir()
    write_flight(other, tmp_path / "vehicle" / "healthy.mcap")
    code, out, err = run_cli(capsys, monkeypatch, "calibrate", save_model(model, tmp_path / "m.pwm"), tmp_path / "vehicle",
                             "-o", tmp_path / "carried.pwm")
    assert code == 0, err
    assert "healthy against damaged: this vehicle's healthy windows" in " ".join(out.split())
    loaded = load_model(tmp_path / "carried.pwm")
    assert loaded.healthy_gate_
    code, out, err = run_cli(capsys, monkeypatch, "info", tmp_path / "carried.pwm")
    cells = " ".join(re.sub(r"[\u2500-\u257f]", " ", out).split())  # the table's text without its box lines
    assert code == 0 and "healthy windows: it decides healthy against damaged" in cells, err
    flight = stretched(synth("asymmetric:0:15@1", seed=22, duration=10.0), 1.25)
    np.testing.assert_allclose(loaded.predict(flight).type_probs, carried.predict(flight).type_probs, atol=1e-12)
    # a file that claims a gate without the calibration it comes from is refused
    import zipfile

    with zipfile.ZipFile(save_model(model, tmp_path / "plain.pwm")) as z:
        files = {n: z.read(n) for n in z.namelist()}
    meta = json.loads(files["model.json"])
    meta["healthy_gate"] = True
    files["model.json"] = json.dumps(meta).encode()
    bad = tmp_path / "bad.pwm"
    with zipfile.ZipFile(bad, "w") as z:
        for n, b in files.items():
            z.writestr(n, b)
    with pytest.raises(ModelError, match="healthy_gate"):
        load_model(bad)
