"""Signals at axis level: a model on some IMU axes (a Crazyflie's gyro and acc z), its features,
augmentation that keeps the axes it has, and what is refused."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.augment import augment, transform_signals
from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.vehicle import rot_z

from tone_flights import tone_flight

CRAZYFLIE = ("gyro", "acc_z", "torque", "thrust")


def test_axis_signals_are_named_in_canonical_order_and_feed_those_columns() -> None:
    c = FeatureConfig(signals=CRAZYFLIE)
    assert c.signals == ("acc_z", "gyro", "torque", "thrust")
    assert c.channels == ("acc_z", "gyro_x", "gyro_y", "gyro_z", "torque_roll", "torque_pitch", "torque_yaw", "thrust")
    assert c.streams == ("acc", "gyro", "torque", "thrust") and c.n_features == 21 * 8 + 12
    assert FeatureConfig(signals=("acc_x", "acc_y", "acc_z", "gyro")).signals == ("acc", "gyro")  # whole groups
    flight = tone_flight("asymmetric:0:15@1", seed=3, duration=6.0)
    full, part = FeatureConfig(), FeatureConfig(signals=CRAZYFLIE)
    np.testing.assert_array_equal(part.signal_matrix(flight)[0], full.signal_matrix(flight)[0][:, [2, 3, 4, 5, 6, 7, 8, 9]])
    for bad in (("torque_roll", "gyro"), ("gyro", "gyro_x"), ("baro",), ()):
        with pytest.raises(InvalidValueError, match="bad signal set"):
            FeatureConfig(signals=bad)


def test_augmentation_keeps_the_axes_a_symmetry_carries_onto_themselves() -> None:
    flight = tone_flight("asymmetric:0:15@1", seed=4, duration=6.0)
    full, part = FeatureConfig(), FeatureConfig(signals=CRAZYFLIE)
    m_full, m_part = full.signal_matrix(flight)[0], part.signal_matrix(flight)[0]
    whole = augment(m_full, full.signals, flight.vehicle, flight.label, "symmetry")
    some = augment(m_part, part.signals, flight.vehicle, flight.label, "symmetry")
    assert [str(lab) for _, lab in whole] == [str(lab) for _, lab in some]
    for (a, _), (b, _) in zip(whole, some):  # z and the gyro, torque, thrust: the same numbers
        np.testing.assert_allclose(b, a[:, [2, 3, 4, 5, 6, 7, 8, 9]], rtol=0, atol=1e-12)
    # the quad's symmetries (half turns and mirrors through its axes) keep x and y apart; a
    # hexa's 60-degree turn mixes them, so acc_x alone cannot be moved there
    lone_x = FeatureConfig(signals=("acc_x", "gyro"))
    m = lone_x.signal_matrix(flight)[0]
    assert len(augment(m, lone_x.signals, flight.vehicle, flight.label, "symmetry")) == 4
    with pytest.raises(InvalidValueError, match="needs all of acc's axes to move acc_x"):
        transform_signals(m, lone_x.signals, rot_z(np.pi / 3), 1.0)


def test_a_cascade_on_gyro_and_acc_z_finds_the_damage() -> None:
    labels = ("none", "none", "asymmetric:0:15@1", "asymmetric:0:10@2", "symmetric:20:20@3")
    train = [tone_flight(lab, seed=i, duration=10.0) for i, lab in enumerate(labels)]
    model = Cascade(FeatureConfig(signals=CRAZYFLIE), epochs=3, max_per_cut=100).fit(train)
    assert model.type_model_.n_features == len(model.input_names("type"))
    p = model.predict(tone_flight("asymmetric:0:15@3", seed=60, duration=10.0))
    assert np.mean(p.family == 1) > 0.8 and np.mean(p.rotor[p.family == 1] == 3) > 0.5


def _without_acc_xy(flight):
    import dataclasses

    from propwatch.flight import Stream

    values = flight.acc.values.copy()
    values[:, :2] = np.nan  # a log with acc z only, as a Crazyflie's controller log
    return dataclasses.replace(flight, acc=Stream(flight.acc.t, values))


def test_a_partial_imu_feeds_a_model_of_its_axes_and_is_refused_by_others(tmp_path) -> None:
    from propwatch.errors import IncompatibleFlightError
    from propwatch.flightfile import read_flight, write_flight
    from propwatch.replay import FakeClock, Replayer

    labels = ("none", "none", "asymmetric:0:15@1", "asymmetric:0:10@2", "symmetric:20:20@3")
    train = [_without_acc_xy(tone_flight(lab, seed=i, duration=10.0)) for i, lab in enumerate(labels)]
    model = Cascade(FeatureConfig(signals=CRAZYFLIE), epochs=3, max_per_cut=100).fit(train)
    stored = read_flight(write_flight(_without_acc_xy(tone_flight("asymmetric:0:15@3", seed=61, duration=10.0)), tmp_path / "p.mcap"))
    assert stored.absent_channels == ("acc_x", "acc_y")
    p = model.predict(stored)
    assert np.all(np.isfinite(p.features)) and np.mean(p.family == 1) > 0.8
    assert Replayer(tmp_path / "p.mcap", model, clock=FakeClock(), speed="max").run().verdict == "damaged"
    full = Cascade(epochs=3, max_per_cut=100).fit([tone_flight(lab, seed=i, duration=10.0) for i, lab in enumerate(labels)])
    for call in (lambda: full.predict(stored), lambda: Replayer(tmp_path / "p.mcap", full)):
        with pytest.raises(IncompatibleFlightError, match="does not log acc_x, acc_y"):
            call()
