"""A payload and a centre-of-mass offset: their physical consequences, the limits, the CLI."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from cli_helpers import assert_one_error_line, propwatch
from scipy.signal import welch

from propwatch.errors import InvalidValueError
from propwatch.flightfile import read_flight
from propwatch.sim import SIM_VEHICLES, campaign, simulate
from propwatch.sim.params import F450

G = 9.80665
DURATION = 6.0
LABEL = "asymmetric:0:15@1"  # a clear 1/rev line in acc x
W_MAX = F450.loaded_speed_ratio * F450.kv_rpm_per_v * F450.battery_v * 2 * math.pi / 60
W_IDLE = F450.idle_speed_ratio * W_MAX


@pytest.fixture(scope="module")
def flights() -> dict[str, object]:
    """F450 flights of one seed and airframe: unloaded, 0.3 kg of payload, and the centre of mass
    3 cm forward, 3 cm right (the same damage, so the same 1/rev line)."""
    kw = {"duration": DURATION, "seed": 4}
    return {
        "none": simulate("f450", LABEL, **kw),
        "payload": simulate("f450", LABEL, payload_kg=0.3, **kw),
        "x": simulate("f450", LABEL, com_offset_m=(0.03, 0.0), **kw),
        "y": simulate("f450", LABEL, com_offset_m=(0.0, 0.03), **kw),
    }


def _hover(stream):
    """A stream's values in hover (0.5 to 2 s: after the start, before the manoeuvres)."""
    return stream.values[(stream.t > 0.5) & (stream.t < DURATION / 3)]


def _rotor_speeds(flight) -> np.ndarray:
    """Mean speed of each rotor in hover (rad/s) from the logged motor outputs and the ESC law
    (speed linear in the output between idle and full-throttle speed)."""
    return W_IDLE + (W_MAX - W_IDLE) * _hover(flight.motors).mean(axis=0)


def _per_unit_command() -> float:
    """N m of roll (= pitch, a symmetric quad-x) per unit of torque command around hover: each
    motor output moves by (arm share) x command, each rotor's thrust by 2 k_T w_h dw/du per unit
    output, acting at its lever arm."""
    xy = SIM_VEHICLES["f450"].rotor_xy
    arm = np.hypot(xy[:, 0], xy[:, 1]).max()
    w_h = math.sqrt(F450.mass_kg * G / (4 * F450.kt))
    return float(((xy[:, 0] ** 2) / arm).sum() * 2 * F450.kt * w_h * (W_MAX - W_IDLE))


def test_defaults_are_bit_identical_to_no_load():
    plain = simulate("f450", LABEL, duration=3.0, seed=2, airframe=1)
    zero = simulate("f450", LABEL, duration=3.0, seed=2, airframe=1, payload_kg=0.0, com_offset_m=(-0.0, 0.0))
    for name, s in plain.streams().items():
        other = zero.streams()[name]
        assert np.array_equal(s.t, other.t) and np.array_equal(s.values, other.values), name
    assert plain.metadata["simulator"]["payload_kg"] == 0.0 and plain.metadata["simulator"]["com_offset_m"] == [0.0, 0.0]


def test_a_payload_speeds_every_rotor_up_by_the_root_of_the_mass_ratio(flights):
    """Thrust k_T w^2 holds the weight: each rotor (the damaged one too) turns sqrt(m1 / m0) faster,
    so the motor outputs and the thrust command rise with it."""
    ratio = (F450.mass_kg + 0.3) / F450.mass_kg
    speeds = _rotor_speeds(flights["payload"]) / _rotor_speeds(flights["none"])
    assert speeds == pytest.approx(np.full(4, math.sqrt(ratio)), rel=0.005)
    w_h = math.sqrt((F450.mass_kg + 0.3) * G / (4 * F450.kt))  # healthy rotors on the linear ESC
    assert _hover(flights["payload"].thrust).mean() == pytest.approx((w_h - W_IDLE) / (W_MAX - W_IDLE), abs=0.02)
    assert _hover(flights["payload"].thrust).mean() > _hover(flights["none"].thrust).mean() + 0.04


def _line_hz(flight) -> float:
    """Where the 1/rev line of acc x sits (Hz): the power-weighted mean of the Welch bins in
    60-111 Hz above half the strongest (the line is a few Hz wide, its top bin noisy)."""
    f, p = welch(flight.acc.values[:, 0], fs=222.0, nperseg=256)
    band = (f > 60) & (f < 111)
    f, p = f[band], p[band]
    top = p > 0.5 * p.max()
    return float((f[top] * p[top]).sum() / p[top].sum())


def test_a_payload_raises_the_rotor_frequency_by_the_root_of_the_mass_ratio(flights):
    f0, f1 = _line_hz(flights["none"]), _line_hz(flights["payload"])
    assert 80 < f0 < 90
    assert f1 == pytest.approx(f0 * math.sqrt((F450.mass_kg + 0.3) / F450.mass_kg), abs=1.5)


def test_a_centre_of_mass_offset_is_held_by_a_steady_trim_of_the_right_sign(flights):
    """CoM 3 cm forward: the weight pitches the nose down by W x, so the controller holds a nose-up
    (positive) pitch command of W x / (N m per unit); 3 cm right: the weight rolls right, a
    negative roll command. Without an offset both stay near zero; the attitude stays level."""
    none, fx, fy = (_hover(flights[k].torque).mean(axis=0) for k in ("none", "x", "y"))
    expected = F450.mass_kg * G * 0.03 / _per_unit_command()
    assert abs(none[0]) < 0.02 and abs(none[1]) < 0.02
    assert fx[1] - none[1] == pytest.approx(expected, rel=0.1) and abs(fx[0] - none[0]) < 0.01
    assert fy[0] - none[0] == pytest.approx(-expected, rel=0.1) and abs(fy[1] - none[1]) < 0.01
    for k in ("x", "y"):
        tilt = _hover(flights[k].attitude)[:, 1:3] - _hover(flights["none"].attitude)[:, 1:3]
        assert np.abs(tilt).max() < math.radians(1.0) / 2  # quaternion x, y ~ half the angle


def test_the_flight_records_its_load(flights):
    assert flights["payload"].metadata["simulator"]["payload_kg"] == 0.3
    assert flights["x"].metadata["simulator"]["com_offset_m"] == [0.03, 0.0]
    assert flights["x"].vehicle.params == SIM_VEHICLES["f450"].params  # the vehicle is not changed


def test_the_stated_payload_limit_is_the_one_applied():
    full = 4 * F450.kt * W_MAX**2  # N at full throttle, all rotors
    most = 0.8 * full / G - F450.mass_kg
    with pytest.raises(InvalidValueError, match=rf"more than 80% .* \(at most {most:.3g} kg\)"):
        simulate("f450", duration=2.0, payload_kg=most + 0.05)
    f = simulate("f450", duration=2.0, payload_kg=most - 0.05)
    assert _hover(f.thrust).mean() > 0.8 and np.all(np.isfinite(f.acc.values))


@pytest.mark.parametrize("vehicle, offset", [("f450", (0.3, 0.0)), ("f450", (0.0, -0.2)), ("crazyflie", (0.02, 0.02))])
def test_the_stated_offset_limit_is_the_one_applied(vehicle, offset):
    with pytest.raises(InvalidValueError, match="cannot be trimmed") as err:
        simulate(vehicle, duration=2.0, com_offset_m=offset)
    most = float(re.search(r"at most about ([0-9.e-]+) m", str(err.value)).group(1))
    unit = np.array(offset) / np.hypot(*offset)
    with pytest.raises(InvalidValueError, match="cannot be trimmed"):
        simulate(vehicle, duration=2.0, com_offset_m=tuple(unit * most * 1.1))
    f = simulate(vehicle, duration=2.0, com_offset_m=tuple(unit * most * 0.9))
    assert np.abs(_hover(f.torque)[:, :2].mean(axis=0)).max() > 0.1  # a large trim, held


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"payload_kg": -0.1}, "payload must be a finite mass >= 0 kg"),
        ({"payload_kg": float("nan")}, "payload must be a finite mass >= 0 kg"),
        ({"payload_kg": 10.0}, "f450 would weigh 11.5 kg"),
        ({"com_offset_m": (float("inf"), 0.0)}, "offset must be two finite numbers"),
        ({"com_offset_m": (0.1,)}, "offset must be two finite numbers"),
        ({"com_offset_m": (0.0, 0.5)}, "rotor .* would need .* N of thrust"),
    ],
)
def test_bad_loads_are_refused(kwargs, message):
    with pytest.raises(InvalidValueError, match=message):
        simulate("f450", duration=2.0, **kwargs)


def test_a_campaign_is_checked_before_it_starts():
    with pytest.raises(InvalidValueError, match="payload 10 kg"):
        campaign(duration=2.0, payload_kg=10.0, workers=1)


def test_simulate_cli_writes_the_load_into_the_flight(tmp_path):
    r = propwatch("simulate", "-o", tmp_path, "--duration", "2", "--payload", "0.4", "--com-offset", "-0.02,0.01")
    assert r.returncode == 0, r.stderr
    flight = read_flight(tmp_path / "f450_none_s0.mcap")
    assert flight.metadata["simulator"]["payload_kg"] == 0.4
    assert flight.metadata["simulator"]["com_offset_m"] == [-0.02, 0.01]


@pytest.mark.parametrize(
    "args, fragments",
    [
        (("--payload", "-1"), ("payload must be a finite mass >= 0 kg",)),
        (("--payload", "10"), ("payload 10 kg", "80%", "at most 4.24 kg")),
        (("--payload", "heavy"), ("--payload",)),
        (("--com-offset", "1"), ("--com-offset must be X,Y", "'1'")),
        (("--com-offset", "a,b"), ("--com-offset must be X,Y",)),
        (("--com-offset", "0.5,0"), ("cannot be trimmed", "at most about")),
    ],
)
def test_simulate_cli_refuses_a_bad_load_with_one_error_line_and_no_output(tmp_path, args, fragments):
    out = tmp_path / "out"
    assert_one_error_line(propwatch("simulate", "-o", out, "--duration", "2", *args), *fragments)
    assert not out.exists() or not any(out.iterdir())
