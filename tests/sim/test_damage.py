"""Damage models: coefficients against hand calculations, and impossible damage."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.labels import DamageLabel
from propwatch.sim.airframe import build_airframe
from propwatch.sim.damage import rotor_set
from propwatch.sim.params import F450

R = 0.127  # the F450's 10-inch propeller radius, m


def _set(text: str):
    return rotor_set([DamageLabel.parse(text)], [build_airframe(0, 4, F450)], 4, F450, [np.random.default_rng(0)])


def test_healthy_rotors_keep_nominal_coefficients_and_a_small_residual_imbalance():
    rs = _set("none")
    assert np.allclose(rs.kt, F450.kt, rtol=0.05) and np.allclose(rs.kq, F450.kq, rtol=0.1)
    assert np.all(np.abs(rs.imbalance) > 0)
    assert np.all(np.abs(rs.imbalance) < 5 * 2e-6)


def test_symmetric_cut_scales_thrust_with_the_effective_radius():
    rs = _set("symmetric:20:20@2")
    # 20 mm off each tip, the second 20 % longer (24 mm); the outer 8 mm carried little thrust:
    # effective cuts 20 - 8 (1 - e^-2.5) = 12.66 mm and 24 - 8 (1 - e^-3) = 16.40 mm
    expected = (((R - 0.012657) / R) ** 2.5 + ((R - 0.016398) / R) ** 2.5) / 2
    # every rotor also has a small random tolerance (1 % rms on k_T): compare with the others
    others = rs.kt[0, [0, 2, 3]]
    assert rs.kt[0, 1] == pytest.approx(F450.kt * expected, rel=0.04)
    assert np.allclose(others, F450.kt, rtol=0.04)
    assert rs.kq[0, 1] / rs.kt[0, 1] < 0.95 * F450.kq / F450.kt  # torque falls faster than thrust


def test_asymmetric_cut_adds_the_removed_tip_mass_moment():
    rs = _set("asymmetric:0:15@1")
    # 0.0266 kg/m of blade inboard of the rounded tip, whose outer 8 mm carries little mass as it
    # carries little load: effective cut 15 - 8 (1 - e^-1.875) = 8.227 mm, first moment
    # 0.0266 * (0.127 * 0.008227 - 0.008227**2 / 2) = 2.69e-5 kg m, the real 0/15 mm propeller's;
    # the cut propeller's own residual imbalance (2e-6 kg m, random phase) on top
    u = 0.0266 * (R * 0.0082268 - 0.0082268**2 / 2)
    assert abs(rs.imbalance[0, 0]) == pytest.approx(u, abs=6e-6)
    assert abs(rs.imbalance[0, 0]) > 5 * abs(rs.imbalance[0, 1])
    # one blade lifts less: effective cut 15 - 8 (1 - e^-1.875) = 8.227 mm, thrust factor
    # f = (118.77 / 127)^2.5; blade thrust difference over the sum (1 - f) / (1 + f) = 0.0835,
    # plus or minus the 1 % residual of every rotor
    f = ((R - 0.0082268) / R) ** 2.5
    assert abs(rs.aero[0, 0]) == pytest.approx((1 - f) / (1 + f), abs=0.0101)
    # the square cut tip's unsteady vortex: three times that difference, at most 4 % of the
    # rotor's thrust, on the cut rotor alone
    assert 3.0 * (1 - f) / (1 + f) > 0.04 and rs.flap_thrust[0, 0] == 0.04
    assert np.all(rs.flap_thrust[0, 1:] == 0) and np.all(rs.flap_imbalance[0] == 0)
    small = _set("asymmetric:0:5@1")
    f5 = ((R - 0.0012802) / R) ** 2.5
    assert small.flap_thrust[0, 0] == pytest.approx(3.0 * (1 - f5) / (1 + f5), rel=3e-3)


def test_the_first_millimetres_of_a_cut_remove_little_mass():
    """A 5 mm tip is mostly the rounded end: effective cut 5 - 8 (1 - e^-0.625) = 1.280 mm, a
    moment of 0.0266 * (0.127 * 0.00128 - 0.00128**2 / 2) = 4.3e-6 kg m, near a healthy
    propeller's own 2e-6 (a uniform tip would lose 1.76e-5 between 0/5 and 0/15, not 2.26e-5).
    With one generator the two flights share the swapped propeller and the heavy side's
    direction, so the difference of their imbalances is the difference of the cuts' moments."""
    small, large = _set("asymmetric:0:5@1"), _set("asymmetric:0:15@1")
    moment = lambda c: 0.0266 * (R * c - c * c / 2)
    assert abs(large.imbalance[0, 0] - small.imbalance[0, 0]) == pytest.approx(moment(0.0082268) - moment(0.0012802), rel=1e-3)


def test_a_symmetric_cut_flaps_only_by_its_imprecise_second_tip():
    rs = _set("symmetric:5:5@1")
    # the second tip 20 % (1 mm) longer: 6 mm, effective 6 - 8 (1 - e^-0.75) = 2.221 mm
    f1, f2 = (((R - c) / R) ** 2.5 for c in (0.005 - 0.008 * (1 - np.exp(-0.625)), 0.006 - 0.008 * (1 - np.exp(-0.75))))
    assert rs.flap_thrust[0, 0] == pytest.approx(3.0 * abs(f1 - f2) / (f1 + f2), rel=1e-9)
    assert 0 < rs.flap_thrust[0, 0] < 0.02  # half the 0/5 mm cut's
    assert _set("none").flap_thrust.max() == 0


def test_longitudinal_cut_loses_no_mass_but_flaps_and_lifts_a_little_more():
    rs = _set("longitudinal:30:30@1")
    assert abs(rs.imbalance[0, 0]) < 1e-5  # only the residual
    assert rs.kt[0, 0] > F450.kt
    assert rs.flap_imbalance[0, 0] > 0 and np.all(rs.flap_imbalance[0, 1:] == 0)


@pytest.mark.parametrize(
    "text, message",
    [
        ("asymmetric:0:120@1", "not shorter than the 115 mm blade"),
        ("symmetric:116:116@2", "not shorter than"),
        ("asymmetric:0:15@7", "rotor 7, but vehicle 'paper-quad' has rotors 1 to 4"),
        ("longitudinal:10:10@5", "rotor 5"),
        ("asymmetric:severity=10%@1", "needs tip cuts in mm"),
    ],
)
def test_impossible_damage_is_refused(text, message):
    from propwatch.sim import sim_vehicle
    from propwatch.sim.damage import check_label

    with pytest.raises(InvalidValueError, match=message):
        check_label(DamageLabel.parse(text), sim_vehicle("f450")[0])


def test_healthy_propellers_belong_to_the_airframe() -> None:
    """Two flights of one airframe fly the same healthy propellers (the same residual imbalance,
    aerodynamic and blade-pass terms on every rotor, whatever the flight's seed); a cut flight
    swaps rotor 1's propeller only; another airframe flies other propellers."""
    labels = [DamageLabel.parse(t) for t in ("none", "none", "symmetric:0.01:0.01@1")]
    frames = [build_airframe(0, 4, F450)] * 3
    rs = rotor_set(labels, frames, 4, F450, [np.random.default_rng(s) for s in (1, 2, 3)])
    for terms in (rs.imbalance, rs.aero, rs.blade_pass):
        np.testing.assert_array_equal(terms[0], terms[1])
        np.testing.assert_array_equal(terms[2, 1:], terms[0, 1:])
        assert terms[2, 0] != terms[0, 0]
    other = rotor_set(labels[:1], [build_airframe(1, 4, F450)], 4, F450, [np.random.default_rng(1)])
    assert not np.any(np.isclose(other.imbalance[0], rs.imbalance[0]))
