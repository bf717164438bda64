"""The paper's "Propeller damage and effects", each as a check on simulated flights."""

from __future__ import annotations

import math

import numpy as np

from propwatch.sim.dynamics import quat_to_euler

from .helpers import acc_peak, rotor_hz as _rotor_hz, spectral_centroid


def test_symmetric_cuts_move_the_peak_up_as_the_cut_grows(effect_flights):
    # centroid of the 70-111 Hz rotor band: the damaged rotor's peak moves up through it
    freqs = [spectral_centroid(effect_flights[f"symmetric:{c}:{c}@1"], hi=111.0) for c in (10, 15, 20, 25)]
    assert all(a + 2 < b for a, b in zip(freqs, freqs[1:])), freqs
    healthy = spectral_centroid(effect_flights["none"], hi=111.0)
    assert freqs[2] > healthy + 6  # a 20 mm cut spins its rotor clearly faster
    # and the strongest bin follows: from near the healthy peak to well above it
    assert acc_peak(effect_flights["symmetric:25:25@1"])[0] > acc_peak(effect_flights["symmetric:10:10@1"])[0] + 10


def test_symmetric_cut_torque_bias_follows_the_rotor_position(effect_flights):
    healthy = effect_flights["none"]
    xy, spin = healthy.vehicle.rotor_xy, healthy.vehicle.spin
    # same seed: same centre-of-mass trim in every flight, so the difference is the damage's
    trim = healthy.torque.values.mean(axis=0)
    assert np.all(np.abs(trim[:2]) < 0.03) and abs(trim[2]) < 0.12  # small random trims
    for rotor in range(1, 5):
        bias = effect_flights[f"symmetric:20:20@{rotor}"].torque.values.mean(axis=0) - trim
        x, y = xy[rotor - 1]
        # the weak rotor must be pushed harder: roll away from it (-y), pitch towards it (+x),
        # and yaw against the missing drag torque of its spin (-spin)
        assert np.sign(bias[0]) == -np.sign(y) and np.sign(bias[1]) == np.sign(x), (rotor, bias)
        assert np.sign(bias[2]) == -spin[rotor - 1], (rotor, bias)
        assert min(abs(bias[0]), abs(bias[1])) > 0.02


def test_asymmetric_peak_energy_grows_with_the_tip_difference(effect_flights):
    p = {t: acc_peak(effect_flights[t])[1] for t in ("asymmetric:0:5@1", "asymmetric:0:10@1", "asymmetric:0:15@1")}
    assert p["asymmetric:0:5@1"] < p["asymmetric:0:10@1"] < p["asymmetric:0:15@1"], p
    # 10/15 mm (difference 5) vibrates far less than 0/15 mm (difference 15)
    assert acc_peak(effect_flights["asymmetric:10:15@1"])[1] < p["asymmetric:0:15@1"] / 3
    assert p["asymmetric:0:5@1"] > 2 * acc_peak(effect_flights["none"])[1]


def test_longitudinal_cut_lowers_the_peak_slightly_and_raises_its_energy(effect_flights):
    healthy, slit = effect_flights["none"], effect_flights["longitudinal:40:40@1"]
    # the slit rotor turns a little slower than the same rotor undamaged (same seed) ...
    assert _rotor_hz(healthy, 1) - 6 < _rotor_hz(slit, 1) < _rotor_hz(healthy, 1) - 0.5
    # ... and its vibration peak sits lower than that of the same rotor at its healthy speed:
    # a 0/5 mm tip cut turns rotor 1 within 1 Hz of healthy and makes it dominate the spectrum
    light = effect_flights["asymmetric:0:5@1"]
    assert abs(_rotor_hz(light, 1) - _rotor_hz(healthy, 1)) < 1.0
    assert spectral_centroid(slit) < spectral_centroid(light) - 0.8
    # and it is stronger, growing with the slit
    p40 = acc_peak(slit)[1]
    assert p40 > 3 * acc_peak(healthy)[1] and p40 > acc_peak(effect_flights["longitudinal:10:10@1"])[1]


def test_healthy_flight_hovers_at_the_hover_thrust_with_a_stable_attitude(effect_flights):
    f = effect_flights["none"]
    p = f.vehicle.params
    hover = f.thrust.t < 8.0  # the first third of a 24 s flight is the hover phase
    # thrust command that makes four healthy rotors carry 1.5 kg (linear speed-per-throttle ESC)
    w_max = p["loaded_speed_ratio"] * p["kv_rpm_per_v"] * p["battery_v"] * 2 * math.pi / 60
    w_idle = p["idle_speed_ratio"] * w_max
    u_hover = (math.sqrt(p["mass_kg"] * 9.80665 / (4 * p["kt"])) - w_idle) / (w_max - w_idle)
    assert abs(np.mean(f.thrust.values[hover]) - u_hover) < 0.03 * u_hover
    tilt = np.degrees(np.abs(quat_to_euler(f.attitude.values[hover])[:, :2]))
    assert tilt.max() < 3.0
    assert np.std(f.gyro.values[f.gyro.t < 8.0], axis=0).max() < 0.2  # rad/s: calm hover
