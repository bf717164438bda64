"""The simulated carbon quad against its real healthy and damaged logs (1 kg payload).

The calibration is ``benchmarks/check_carbon.py``'s; this keeps its two anchors: the hover 1/rev
line of a healthy flight, and the 1/rev band power per IMU axis of a healthy flight and of the
stand-in for the real asymmetric cut.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_file
from scipy.signal import welch

from propwatch.converters import read_log
from propwatch.labels import DamageLabel
from propwatch.models.transfer import rotor_frequency
from propwatch.sim import SIM_VEHICLES, FlightSpec, simulate_batch
from propwatch.vehicle import Vehicle

HEALTHY = "csv/carbonquad_M1_Hnominal_1000g_inertial.csv"
DAMAGED = "csv/carbonquad_M1_Hasymm164_1000g_inertial.csv"
#: The simulated stand-in for the real cut (the cut that speeds the damaged rotor up as much).
SIM_DAMAGED = "asymmetric:0:45@1"
PAYLOAD_KG = 1.0
DURATION = 30.0
#: The simulated hover line within this fraction of the real one.
LINE_TOLERANCE = 0.03
#: Real / simulated 1/rev band power of each axis within this factor either way (the simulated
#: frame is alike in x and y, the real one is not: see check_carbon.py).
POWER_FACTOR = 5.0
ONE_REV = (0.9, 1.25)


def _loaded() -> Vehicle:
    v = SIM_VEHICLES["carbon-quad"]
    return Vehicle(v.name, v.rotor_xy, v.spin, dict(v.params, mass_kg=v.params["mass_kg"] + PAYLOAD_KG))


def _hover_line(flight, vehicle: Vehicle) -> float:
    t0, t1 = flight.acc.t[0], flight.acc.t[-1]
    hz = rotor_frequency([flight.slice(t0, t0 + (t1 - t0) / 3)], vehicle).hz
    assert hz is not None
    return hz


def _one_rev_power(flight, f1: float) -> np.ndarray:
    """(6,) acc and gyro power in the 1/rev band around the healthy line ``f1``."""
    x = np.column_stack([flight.acc.values, flight.gyro.values])
    f, p = welch(x - x.mean(axis=0), fs=flight.acc.nominal_rate_hz, nperseg=1024, axis=0)
    sel = (f >= ONE_REV[0] * f1) & (f < ONE_REV[1] * f1)
    return p[sel].sum(axis=0) * (f[1] - f[0])


@pytest.fixture(scope="module")
def flights():
    real = [read_log(data_file(HEALTHY), label="none"),
            read_log(data_file(DAMAGED), label="asymmetric:severity=164code@1")]
    specs = [FlightSpec(DamageLabel.none(), 1, {}, 0), FlightSpec(DamageLabel.parse(SIM_DAMAGED), 2, {}, 0)]
    sim = simulate_batch("carbon-quad", specs, DURATION, log_rate=real[0].acc.nominal_rate_hz, payload_kg=PAYLOAD_KG)
    return real, sim


def test_the_hover_line_is_the_real_healthy_flights(flights):
    (real, _), (sim, _) = flights
    vehicle = _loaded()
    f_real, f_sim = _hover_line(real, vehicle), _hover_line(sim, vehicle)
    assert abs(f_sim / f_real - 1) < LINE_TOLERANCE, (f_real, f_sim)


def test_the_one_rev_power_of_each_axis_is_the_real_flights(flights):
    real, sim = flights
    vehicle = _loaded()
    for r, s in zip(real, sim):
        ratio = _one_rev_power(r, _hover_line(real[0], vehicle)) / _one_rev_power(s, _hover_line(sim[0], vehicle))
        assert np.all((ratio > 1 / POWER_FACTOR) & (ratio < POWER_FACTOR)), (r.label, ratio)
