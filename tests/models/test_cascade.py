"""The cascade on synthetic flights: what it predicts, what it refuses, what it never predicts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from propwatch.errors import IncompatibleFlightError, InvalidValueError, ModelError
from propwatch.labels import FAMILIES
from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.models.inputs import StageInputs


def test_predictions_shapes_and_probabilities(fitted, sim) -> None:
    flight = sim("asymmetric:0:10@3", 50)
    p = fitted.predict(flight)
    n = (flight.resample(222.0).acc.t.size - 256) // 32 + 1
    assert len(p) == n and p.type_probs.shape == (n, 3) and p.rotor_probs.shape == (n, 4)
    assert p.features.shape == (n, 222)
    np.testing.assert_allclose(p.type_probs.sum(axis=1), 1.0, atol=1e-9)
    # rotor probabilities sum to the probability of damage
    np.testing.assert_allclose(p.rotor_probs.sum(axis=1), 1 - p.type_probs[:, 0], atol=1e-9)
    assert p.t_end[0] == pytest.approx(flight.resample(222.0).acc.t[255])


def test_healthy_flights_are_mostly_healthy(fitted, sim) -> None:
    # some simulated healthy vehicles (motor tolerances, trim) look like a 5 mm cut to this
    # small model, so the check is over several flights
    share = [np.mean(fitted.predict(sim("none", s)).family == 0) for s in (301, 302, 305)]
    assert np.mean(share) > 0.5, share


def test_held_out_flights_are_classified_and_located(fitted, sim) -> None:
    # trained on rotor 1 only: the other rotors are learnt from the symmetry copies. A cut tip's
    # unsteady vortex shares a slit's signature, so this model of 20 s flights tells a slit on a
    # copied rotor from a cut on most windows, not all (the full campaign's figures: results.md)
    cases = {"symmetric:25:25@4": (4, 0.7), "asymmetric:10:20@2": (2, 0.7), "longitudinal:30:30@3": (3, 0.5)}
    for i, (label, (rotor, share)) in enumerate(cases.items()):
        flight = sim(label, 302 + i)
        p = fitted.predict(flight)
        want = FAMILIES.index(flight.label.family)
        assert np.mean(p.family == want) > share, label
        if want == 1:  # the paper's rotor table: sym/asym damage
            assert np.mean(p.rotor == rotor) > 0.7, label


def test_estimates_follow_family(fitted, sim) -> None:
    p = fitted.predict(sim("longitudinal:30:30@3", 304))
    lon = p.family == 2
    assert lon.any() and np.all(np.isnan(p.cut_diff_mm[lon])) and np.all(np.isfinite(p.cut_sum_mm[lon]))
    h = fitted.predict(sim("none", 302))
    assert np.all(h.cut_sum_mm[h.family == 0] == 0.0)
    s = fitted.predict(sim("asymmetric:10:20@2", 303))
    sa = s.family == 1
    assert np.all(s.cut_diff_mm[sa] <= s.cut_sum_mm[sa] + 1e-12)
    # coarse size: the 10/20 mm propeller's sum (30) and difference (10) within 8 mm on average
    assert abs(np.mean(s.cut_sum_mm[sa]) - 30) < 8 and abs(np.mean(s.cut_diff_mm[sa]) - 10) < 8


def test_missing_family_is_never_predicted(synth) -> None:
    flights = [synth("none", seed=1), synth("asymmetric:0:10@1", seed=2), synth("asymmetric:10:20@3", seed=3)]
    c = Cascade(epochs=5, max_per_class=100, max_per_cut=50).fit(flights)
    assert c.families == ("none", "sym_asym") and c.missing_families == ("longitudinal",)
    assert c.family_model_ is None and c.summary_["family_samples"] is None  # one damage family: nothing to split
    from propwatch.models.tables import model_description

    info = model_description(c, "m.pwm")[1]
    assert dict(zip(info.columns[0].cells, info.columns[1].cells, strict=True))["family stage"].startswith("none")
    assert c.summary_["missing_families"] == ["longitudinal"]
    p = c.predict(synth("longitudinal:40:40@1", seed=4))
    assert np.all(p.type_probs[:, 2] == 0.0) and not np.any(p.family == 2)


def test_signal_subset_and_missing_signal(synth) -> None:
    flights = [synth("none", seed=1, duration=10), synth("symmetric:30:30@2", seed=2, duration=10)]
    c = Cascade(FeatureConfig(signals=("acc", "gyro")), epochs=5, max_per_class=100).fit(flights)
    no_torque = dataclasses.replace(flights[0], torque=None, thrust=None)
    assert c.predict(no_torque).features.shape[1] == 126
    full = Cascade(epochs=5, max_per_class=100).fit(flights)
    with pytest.raises(IncompatibleFlightError, match="lacks torque, thrust"):
        full.predict(no_torque)


def test_one_damage_class_and_unlabelled_are_refused(synth) -> None:
    with pytest.raises(InvalidValueError, match="only 'sym_asym'"):
        Cascade(epochs=1).fit([synth("asymmetric:0:15@1", seed=1, duration=5), synth("symmetric:10:10@2", seed=2, duration=5)])
    unlabelled = dataclasses.replace(synth("none", duration=5), label=None)
    with pytest.raises(InvalidValueError, match="no damage label"):
        Cascade(epochs=1).fit([unlabelled])


def test_seeded_fit_is_reproducible(synth) -> None:
    flights = [synth("none", seed=1, duration=6), synth("asymmetric:0:10@1", seed=2, duration=6)]
    a = Cascade(epochs=3, max_per_class=40, max_per_cut=20, seed=5).fit(flights)
    b = Cascade(epochs=3, max_per_class=40, max_per_cut=20, seed=5).fit(flights)
    test = synth("asymmetric:0:10@2", seed=3, duration=6)
    pa, pb = a.predict(test), b.predict(test)
    np.testing.assert_array_equal(pa.type_probs, pb.type_probs)
    np.testing.assert_array_equal(pa.cut_sum_mm, pb.cut_sum_mm)


def test_predict_windows_checks_shape_and_fit(fitted) -> None:
    with pytest.raises(ModelError, match="do not fit"):
        fitted.predict_windows(np.zeros((2, 256, 6)))
    with pytest.raises(ModelError, match="not fitted"):
        Cascade().predict_windows(np.zeros((2, 256, 10)))
    p = fitted.predict_windows(np.random.default_rng(0).normal(size=(3, 256, 10)))
    assert len(p) == 3


def test_unknown_augment_is_refused() -> None:
    with pytest.raises(InvalidValueError, match="augmentation"):
        Cascade(augment="mirror")


def test_trained_cut_range_is_recorded(fitted) -> None:
    # the paper campaign's largest cut sums: symmetric 40-40 (80 mm), longitudinal 40-40 (80 mm)
    assert fitted.trained_max_sum_mm == {"sym_asym": 80.0, "longitudinal": 80.0}
    assert Cascade().trained_max_sum_mm == {}


def test_cross_block_feeds_the_rotor_stage_only(fitted, fitted_cross, sim) -> None:
    """With the cross block the type and size stages are the plain model's (same columns, same
    seed); the rotor stage also gets the correlations and tells opposite rotors apart better on
    small cuts, where the paper's features have only the sign of a small torque trim."""
    flights = {r: [sim(f"asymmetric:0:10@{r}", 400 + s) for s in range(2)] for r in (1, 3)}
    right = {"plain": [], "cross": []}
    for rotor, fls in flights.items():
        for fl in fls:
            a, b = fitted.predict(fl), fitted_cross.predict(fl)
            # the same to rounding (a column subset changes the products' memory layout)
            np.testing.assert_allclose(b.type_probs, a.type_probs, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(b.cut_sum_mm, a.cut_sum_mm, rtol=1e-9, atol=1e-9)
            assert b.features.shape[1] == 390
            damaged = a.family == 1
            right["plain"].append(np.mean(a.rotor[damaged] == rotor))
            right["cross"].append(np.mean(b.rotor[damaged] == rotor))
    assert np.mean(right["cross"]) > 0.9, right
    assert np.mean(right["cross"]) > np.mean(right["plain"]) + 0.05, right


def test_stage_widths_follow_the_design(fitted, synth_campaign) -> None:
    """Every fitted stage takes as many inputs as its design's blocks have columns, and an
    IMU-only default cascade drops the torque and trim-history blocks."""
    assert fitted.design.name == "default"
    assert fitted.type_model_.n_features == len(fitted.input_names("type"))
    assert {m.n_inputs for m in fitted.estimators_.values()} == {len(fitted.input_names("size"))}
    assert {m.n_features for m in fitted.rotor_models_.values() if not isinstance(m, int)} == {
        len(fitted.input_names("rotor"))
    }
    imu = Cascade(FeatureConfig(signals=("acc", "gyro")), epochs=5, max_per_cut=50).fit(synth_campaign)
    assert imu.design.type_inputs == ("log_bands", "bands") and imu.design.trim_windows == 0
    assert imu.type_model_.n_features == 2 * 6 * 21 and len(imu.input_names("size")) == 6 * 21


def test_size_stage_averages_seeded_mlps(fitted, synth_campaign) -> None:
    """Each size estimate is the mean of the design's ``mlp_members`` MLPs trained alike on
    seeds seed + k."""
    assert fitted.design.mlp_members == 3
    t, f = fitted.feature_config.flight_features(synth_campaign[6])
    x = StageInputs(fitted.feature_config, f, fitted._trim(f, None)).stack(fitted.design.size_inputs)
    est = fitted.estimators_["sym_asym"]
    each = [m.predict(x) for m in est.members]
    assert len(each) == 3 and not np.allclose(each[0], each[1])  # other seeds, other weights
    np.testing.assert_allclose(est.predict(x), np.mean(each, axis=0), rtol=1e-12)
    assert fitted.summary_["estimators"]["sym_asym"]["members"] == 3


def test_trim_history_is_the_running_torque_command_less_the_healthy_trim(fitted, training_flights, sim) -> None:
    """With ``trim_windows`` (default 50) the stages get each window's torque command averaged
    over the flight's last 50 windows, less the healthy training flights' mean command."""
    cfg = fitted.feature_config
    assert fitted.trim_windows == 50 and fitted.uses_trim_history
    healthy = np.concatenate([f.torque.values for f in training_flights if not f.label.damaged])
    np.testing.assert_allclose(fitted.healthy_trim_, healthy.mean(axis=0), rtol=0.01, atol=1e-5)
    assert fitted.summary_["healthy_trim"] == fitted.healthy_trim_.tolist()
    t, f = cfg.flight_features(sim("symmetric:20:20@2", 310))
    means = cfg.torque_stats(f)[:, :, 0]
    want = np.stack([means[max(0, i - 49) : i + 1].mean(axis=0) for i in range(len(f))]) - fitted.healthy_trim_
    np.testing.assert_allclose(fitted.predict_features(f, t).trim, want, rtol=1e-9, atol=1e-12)
    # a flight in two calls with one history is the flight in one call; a fresh history is not
    whole = fitted.predict_features(f, t)
    history = fitted.history()
    first, second = fitted.predict_features(f[:70], t[:70], history), fitted.predict_features(f[70:], t[70:], history)
    np.testing.assert_allclose(np.concatenate([first.type_probs, second.type_probs]), whole.type_probs, atol=1e-12)
    np.testing.assert_allclose(np.concatenate([first.cut_sum_mm, second.cut_sum_mm]), whole.cut_sum_mm, atol=1e-9)
    np.testing.assert_allclose(np.concatenate([first.novelty, second.novelty]), whole.novelty, rtol=1e-9)
    fresh = fitted.predict_features(f[70:], t[70:])
    assert not np.allclose(fresh.trim[:10], whole.trim[70:80])
    assert not np.allclose(fresh.novelty[:5], whole.novelty[70:75])
    assert Cascade(preset="portable").history().trim is None
    assert Cascade(FeatureConfig(signals=("acc", "gyro"))).history().trim is None  # no torque, no trim


def test_the_rotor_stage_averages_the_cross_block_over_the_trim_windows(fitted, fitted_cross, sim) -> None:
    """With the cross block, the default rotor stage also takes the correlations averaged over
    the flight's last 50 windows (each window's own included), carried from call to call like
    the trim history; without it nothing is averaged."""
    assert fitted_cross.averaged_blocks == ("cross", "log_bands") and fitted.averaged_blocks == ("log_bands",)
    assert fitted_cross.design.rotor_inputs[-1] == "cross_history" and "cross_history" not in fitted.design.rotor_inputs
    assert Cascade(preset="portable").history().averaged is None
    _, f = fitted_cross.feature_config.flight_features(sim("asymmetric:0:10@3", 410))
    def averaged(part, history):
        return fitted_cross._averaged(StageInputs(fitted_cross.feature_config, part), history, None)["cross"]

    corr = StageInputs(fitted_cross.feature_config, f)["cross"]
    want = np.stack([corr[max(0, i - 49) : i + 1].mean(axis=0) for i in range(len(f))])
    np.testing.assert_allclose(averaged(f, None), want, rtol=1e-9, atol=1e-12)
    history = fitted_cross.history()  # a flight in two calls with one history is the flight in one call
    halves = [averaged(part, history) for part in (f[:70], f[70:])]
    np.testing.assert_allclose(np.concatenate(halves), want, rtol=1e-9, atol=1e-12)
    t = np.arange(len(f), dtype=float)
    history = fitted_cross.history()
    split = [fitted_cross.predict_features(part, t[i:j], history) for part, i, j in ((f[:70], 0, 70), (f[70:], 70, len(f)))]
    whole = fitted_cross.predict_features(f, t)
    np.testing.assert_allclose(np.concatenate([p.rotor_probs for p in split]), whole.rotor_probs, atol=1e-12)
    fresh = fitted_cross.predict_features(f[70:], t[70:])  # without the first 70 windows' mean
    assert not np.allclose(fresh.rotor_probs[:10], whole.rotor_probs[70:80])


def test_the_family_stage_splits_p_damaged_among_the_families(fitted, sim) -> None:
    """P(none) is the type stage's; the damage families share the rest as the family stage says,
    from the type stage's inputs and the log band energies averaged over the last 50 windows."""
    from propwatch.models.tables import model_description, training_summary

    assert sorted(int(c) for c in fitted.family_model_.classes) == [1, 2]
    cfg = fitted.feature_config
    t, f = cfg.flight_features(sim("longitudinal:30:30@3", 304))
    p = fitted.predict_features(f, t)
    inputs = StageInputs(cfg, f, p.trim)
    x_type = inputs.stack(fitted.design.type_inputs)
    type_p = fitted.type_model_.predict_proba(x_type)
    np.testing.assert_allclose(p.type_probs[:, 0], type_p[:, list(fitted.type_model_.classes).index(0)], rtol=1e-12)
    log_bands = np.log(f[:, : cfg.n_bands * len(cfg.channels)] + 1e-3)
    averaged = np.stack([log_bands[max(0, i - 49) : i + 1].mean(axis=0) for i in range(len(f))])
    q = fitted.family_model_.predict_proba(np.concatenate([x_type, averaged], axis=1))
    for j, c in enumerate(fitted.family_model_.classes):
        np.testing.assert_allclose(p.type_probs[:, int(c)], (1 - p.type_probs[:, 0]) * q[:, j], rtol=1e-9, atol=1e-12)
    assert not np.allclose(p.type_probs[:, 1:], type_p[:, 1:], atol=1e-3)  # not the type stage's own split
    (table,) = [t for t in training_summary(fitted) if not isinstance(t, str)]
    rows = dict(zip(table.columns[0].cells, table.columns[1].cells, strict=True))
    assert rows["damage family"] == str(fitted.summary_["family_samples"]) and fitted.summary_["family_samples"] > 0
    info = model_description(fitted, "m.pwm")[1]
    described = dict(zip(info.columns[0].cells, info.columns[1].cells, strict=True))
    assert described["family stage"].startswith(f"{len(fitted.input_names('family'))} inputs")


def test_trim_history_points_at_a_symmetric_cut(fitted, sim) -> None:
    """A symmetric cut loses thrust on one rotor: the averaged roll/pitch command moves away from
    the healthy trim, in opposite directions for opposite rotors, while a healthy flight's stays
    near it (the physics the type, rotor and size stages use)."""
    def settled(label: str, seed: int) -> np.ndarray:
        return fitted.predict(sim(label, seed)).trim[50:, :2]

    r2, r4, ok = settled("symmetric:20:20@2", 311), settled("symmetric:20:20@4", 312), settled("none", 313)
    size = {k: np.linalg.norm(v, axis=1).mean() for k, v in {"r2": r2, "r4": r4, "none": ok}.items()}
    assert size["r2"] > 5 * size["none"] and size["r4"] > 5 * size["none"], size
    assert np.dot(r2.mean(axis=0), r4.mean(axis=0)) < 0


def test_training_summary_points_a_many_rotor_vehicle_to_the_cross_block(fitted, fitted_cross) -> None:
    """A model of more than four rotors trained without --cross is told what it lacks; a quad, a
    cross model and signals with none of the cross block's pairs are not."""
    import copy

    from propwatch.models.tables import training_summary
    from propwatch.vehicle import PRESETS

    def notes(model) -> list[str]:
        return [line for line in training_summary(model) if isinstance(line, str) and "--cross" in line]

    hexa, hexa_cross = copy.copy(fitted), copy.copy(fitted_cross)
    hexa.vehicle = hexa_cross.vehicle = PRESETS["hexa-x"]
    assert notes(fitted) == [] and notes(hexa_cross) == []
    (line,) = notes(hexa)
    assert "6-rotor" in line and "phase of the 1/rev" in line
    no_pairs = copy.copy(hexa)
    no_pairs.feature_config = FeatureConfig(signals=("acc_z", "gyro_x", "torque", "thrust"))
    assert notes(no_pairs) == []
