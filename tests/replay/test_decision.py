import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.replay.decision import DecisionConfig, DecisionLayer

from .helpers import estimate

CFG = DecisionConfig(declare_prob=0.7, clear_prob=0.3, declare_windows=3, clear_windows=4)


def feed(layer, probs, **kw):
    events = []
    for i, p in enumerate(probs):
        for ev in layer.update(estimate(0.144 * i, p, index=i, **kw)):
            events.append((i, ev))
    return events


def test_declared_when_the_mean_over_the_last_windows_is_high():
    layer = DecisionLayer(4, CFG)
    events = feed(layer, [0.9, 0.9, 0.1, 0.9, 0.9, 0.8, 0.9])
    assert [(i, e.event) for i, e in events] == [(5, "damage_declared")]
    ev = events[0][1]
    assert ev.t == pytest.approx(0.144 * 5) and ev.rotor == 1 and ev.family == "sym_asym"
    assert ev.cut_sum_mm == 15.0 and ev.cut_diff_mm == 14.0


def test_hysteresis_middle_band_keeps_state():
    layer = DecisionLayer(4, CFG)
    # 0.5 is neither high nor low: it neither declares nor clears; the mean of the last 4
    # windows reaches 0.3 at the fourth 0.25 (0.5, 0.25, 0.25, 0.25 gives 0.3125)
    events = feed(layer, [0.9] * 3 + [0.5] * 20 + [0.25] * 4)
    assert [(i, e.event) for i, e in events] == [(2, "damage_declared"), (26, "damage_cleared")]
    assert not layer.declared


def test_healthy_flight_declares_nothing():
    layer = DecisionLayer(4, CFG)
    assert feed(layer, [0.05, 0.6, 0.65, 0.1] * 25) == []
    s = layer.summary()
    assert s.verdict == "healthy" and s.rotor is None and s.first_detected_s is None
    assert s.n_windows == 100 and s.damaged_fraction == pytest.approx(0.5)


def test_summary_rotor_family_and_running_cut():
    layer = DecisionLayer(6, CFG)
    cuts = [(10.0, 8.0), (12.0, 9.0), (14.0, 12.0), (20.0, 18.0), (16.0, 15.0)]
    for i, c in enumerate(cuts):
        layer.update(estimate(1.0 + i, 0.95, rotor=4, family="longitudinal", cut=c, n_rotors=6, index=i))
    s = layer.summary()
    assert s.verdict == "damaged" and s.rotor == 4 and s.family == "longitudinal"
    sums = np.array([c[0] for c in cuts])
    diffs = np.array([c[1] for c in cuts])
    assert s.cut_sum_mm == pytest.approx(sums.mean()) and s.cut_sum_std == pytest.approx(sums.std())
    assert s.cut_diff_mm == pytest.approx(diffs.mean()) and s.cut_diff_std == pytest.approx(diffs.std())
    assert s.first_detected_s == pytest.approx(3.0)  # third window, t = 1 + 2
    assert "rotor 4: longitudinal damage" in s.sentence() and "first detected at 3.0 s" in s.sentence()


def test_nan_cuts_are_left_out_of_the_running_estimate():
    layer = DecisionLayer(4, CFG)
    for i, c in enumerate([(10.0, float("nan")), (12.0, float("nan")), (14.0, float("nan"))]):
        layer.update(estimate(i, 0.9, cut=c, index=i))
    s = layer.summary()
    assert s.cut_sum_mm == pytest.approx(12.0) and s.cut_diff_mm is None
    assert s.to_dict()["cut_diff_mm"] is None


def test_intermittent_detection_is_inconclusive():
    layer = DecisionLayer(4, CFG)
    feed(layer, [0.9] * 3 + [0.1] * 40)
    s = layer.summary()
    assert s.verdict == "inconclusive" and s.first_detected_s is not None
    assert "inconclusive" in s.sentence()


def test_too_few_windows_is_inconclusive():
    layer = DecisionLayer(4, CFG)
    feed(layer, [0.1, 0.1])
    assert layer.summary().verdict == "inconclusive"


@pytest.mark.parametrize("kw", [dict(declare_prob=0.3, clear_prob=0.5), dict(declare_windows=0), dict(clear_prob=-0.1)])
def test_bad_config_is_refused(kw):
    with pytest.raises(InvalidValueError):
        DecisionConfig(**kw)


@pytest.mark.parametrize("cut,word", [((20.0, 1.0), "symmetric"), ((15.0, 14.0), "asymmetric"), ((15.0, float("nan")), "symmetric or asymmetric")])
def test_verdict_names_symmetric_or_asymmetric_from_the_cut_estimates(cut, word):
    layer = DecisionLayer(4, CFG)
    for i in range(4):
        layer.update(estimate(float(i), 0.9, rotor=3, cut=cut, index=i))
    assert layer.summary().sentence().startswith(f"rotor 3: {word} damage, cut sum {cut[0]:.1f} mm (std 0.0)")


def test_one_low_window_does_not_reset_a_detection():
    layer = DecisionLayer(4, DecisionConfig(declare_prob=0.7, clear_prob=0.3, declare_windows=5, clear_windows=5))
    events = feed(layer, [0.9, 0.9, 0.4, 0.9, 0.9])  # mean 0.8
    assert [(i, e.event) for i, e in events] == [(4, "damage_declared")]


def test_events_and_summaries_only_take_known_kinds():
    from propwatch.replay.events import Event, Summary

    with pytest.raises(InvalidValueError, match="damage_declared, damage_cleared"):
        Event(1.0, "damage_maybe", 1, "sym_asym", 1.0, 1.0)
    with pytest.raises(InvalidValueError, match="damaged, healthy, inconclusive"):
        Summary("broken", None, None, None, None, None, None, None, 0, 0.0)


@pytest.mark.parametrize("cut,flagged", [(60.0, False), (80.0, False), (120.0, True)])
def test_estimate_above_the_trained_cuts_is_called_an_extrapolation(cut, flagged):
    layer = DecisionLayer(4, CFG, trained_max_sum_mm={"sym_asym": 80.0})
    for i in range(4):
        layer.update(estimate(float(i), 0.9, rotor=2, cut=(cut, 1.0), index=i))
    s = layer.summary()
    assert s.cut_sum_trained_max_mm == 80.0 and s.to_dict()["cut_sum_trained_max_mm"] == 80.0
    assert s.extrapolated is flagged
    assert ("above the 80 mm it was trained on" in s.sentence()) is flagged


def test_without_the_model_range_nothing_is_called_an_extrapolation():
    layer = DecisionLayer(4, CFG)
    for i in range(4):
        layer.update(estimate(float(i), 0.9, cut=(500.0, 1.0), index=i))
    assert not layer.summary().extrapolated and "trained on" not in layer.summary().sentence()
