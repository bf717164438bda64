"""simulate(): the Flight it returns, determinism and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.labels import DamageLabel
from propwatch.sim import SIM_VEHICLES, simulate
from propwatch.vehicle import PRESETS


@pytest.fixture(scope="module")
def short():
    return simulate("f450", "asymmetric:0:10@2", duration=3.0, seed=5)


def test_streams_come_at_the_px4_logging_rates(short):
    assert len(short.acc) == len(short.gyro) == 666  # 3 s at 222 Hz
    assert short.acc.rate_hz == pytest.approx(222.0)
    assert short.torque.rate_hz == pytest.approx(333.0, rel=1e-3)
    assert short.motors.values.shape[1] == 4 and short.attitude.values.shape[1] == 4
    assert np.all((short.motors.values >= 0) & (short.motors.values <= 1))
    assert np.all(np.abs(short.torque.values) <= 1) and np.all((short.thrust.values >= 0) & (short.thrust.values <= 1))
    assert np.allclose(np.linalg.norm(short.attitude.values, axis=1), 1.0)
    # at rest in hover the accelerometer reads about -g on z (FRD)
    assert np.mean(short.acc.values[:, 2]) == pytest.approx(-9.81, abs=0.5)


def test_flight_carries_label_vehicle_and_provenance(short):
    assert short.label == DamageLabel.parse("asymmetric:0:10@2")
    assert np.array_equal(short.vehicle.rotor_xy, PRESETS["paper-quad"].rotor_xy)
    assert short.vehicle.params == SIM_VEHICLES["f450"].params
    assert short.source.format == "sim"
    assert short.metadata["simulator"]["seed"] == 5 and short.metadata["simulator"]["vehicle"] == "f450"


def test_same_seed_same_flight_bit_for_bit(short):
    again = simulate("f450", "asymmetric:0:10@2", duration=3.0, seed=5)
    for name, s in short.streams().items():
        other = again.streams()[name]
        assert np.array_equal(s.t, other.t) and np.array_equal(s.values, other.values), name


def test_different_seeds_differ(short):
    other = simulate("f450", "asymmetric:0:10@2", duration=3.0, seed=6)
    assert not np.allclose(short.acc.values, other.acc.values)
    assert not np.allclose(short.torque.values, other.torque.values)


def test_hexa_flies_with_damage_on_rotor_6():
    f = simulate("hexa", "symmetric:10:10@6", duration=2.0, seed=1, wind=True)
    assert f.motors.values.shape[1] == 6 and f.vehicle.n_rotors == 6
    assert np.max(np.abs(f.acc.values[:, 2] + 9.81)) < 60


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"label": "asymmetric:0:15@7"}, "rotor 7, but vehicle 'paper-quad' has rotors 1 to 4"),
        ({"label": "symmetric:130:130@1"}, "not shorter than the 115 mm blade"),
        ({"label": "cut:1:2@1"}, "unknown damage type"),
        ({"vehicle": "x8"}, "unknown simulator vehicle 'x8'"),
        ({"duration": 0.5}, "duration must be between"),
        ({"duration": float("nan")}, "duration must be between"),
        ({"label": "symmetric:70:70@1"}, "could not fly with this damage: rotor 1 would need"),
        ({"label": "asymmetric:0:60@2"}, "could not fly with this damage: rotor 2's imbalance"),
    ],
)
def test_bad_input_gives_a_clear_error(kwargs, message):
    with pytest.raises(InvalidValueError, match=message):
        simulate(**{"duration": 2.0, **kwargs})
