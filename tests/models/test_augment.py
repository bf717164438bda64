"""Augmentation maps: symmetry (spin-consistent) against the paper's rotation."""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.errors import InvalidValueError
from propwatch.labels import DamageLabel
from propwatch.models.augment import augment, healthy_trim, rotor_transform, transform_signals
from propwatch.vehicle import PRESETS

QUAD = PRESETS["paper-quad"]
SIGNALS = ("acc", "gyro", "torque", "thrust")


def test_symmetry_to_neighbour_is_a_reflection_that_flips_yaw() -> None:
    # rotor 1 front-right ccw -> rotor 2 front-left cw: mirror in the x-z plane
    r, sign = rotor_transform(QUAD, 1, 2, "symmetry")
    np.testing.assert_allclose(r, np.diag([1.0, -1.0, 1.0]), atol=1e-12)
    assert sign == -1.0
    row = np.array([[1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03, 0.5]])
    out = transform_signals(row, SIGNALS, r, sign)
    np.testing.assert_allclose(out[0], [1, -2, 3, -0.1, 0.2, -0.3, -0.01, 0.02, -0.03, 0.5])


def test_rotation_keeps_yaw_sign() -> None:
    r, sign = rotor_transform(QUAD, 1, 2, "rotation")  # rotor 2 is 90 deg anticlockwise (FRD: -90)
    assert sign == 1.0
    row = np.array([[1.0, 0.0, 3.0, 0.1, 0.0, 0.3, 0.01, 0.0, 0.03, 0.5]])
    out = transform_signals(row, SIGNALS, r, sign)
    np.testing.assert_allclose(out[0], [0, -1, 3, 0, -0.1, 0.3, 0, -0.01, 0.03, 0.5], atol=1e-12)


def test_opposite_rotor_is_a_rotation_in_both_methods() -> None:
    rs, ss = rotor_transform(QUAD, 1, 3, "symmetry")
    rr, sr = rotor_transform(QUAD, 1, 3, "rotation")
    np.testing.assert_allclose(rs, rr, atol=1e-12)
    assert ss == sr == 1.0


def test_symmetry_carries_each_rotor_to_each_rotor() -> None:
    for src in range(1, 5):
        for dst in range(1, 5):
            r, sign = rotor_transform(QUAD, src, dst, "symmetry")
            moved = np.append(QUAD.rotor_xy[src - 1], 0.0) @ r.T
            np.testing.assert_allclose(moved[:2], QUAD.rotor_xy[dst - 1], atol=1e-12)
            # spin rule: a reflection (sign -1) is needed exactly when the spins differ
            assert (sign < 0) == (QUAD.spin[src - 1] != QUAD.spin[dst - 1])


def test_augment_copies_and_labels() -> None:
    m = np.random.default_rng(0).normal(size=(50, 10))
    out = augment(m, SIGNALS, QUAD, DamageLabel.parse("asymmetric:0:15@2"), "symmetry")
    assert [str(lab) for _, lab in out] == [
        "asymmetric:0:15@2",
        "asymmetric:0:15@1",
        "asymmetric:0:15@3",
        "asymmetric:0:15@4",
    ]
    assert out[0][0] is m
    np.testing.assert_array_equal(out[1][0][:, 9], m[:, 9])  # thrust unchanged
    assert len(augment(m, SIGNALS, QUAD, DamageLabel.none(), "none")) == 1
    with pytest.raises(InvalidValueError):
        augment(m, SIGNALS, QUAD, DamageLabel.none(), "flip")
    with pytest.raises(InvalidValueError):
        rotor_transform(QUAD, 1, 7, "symmetry")


def test_subset_columns_follow_signals() -> None:
    r, sign = rotor_transform(QUAD, 1, 2, "symmetry")
    row = np.array([[0.1, 0.2, 0.3, 0.5]])  # gyro + thrust
    np.testing.assert_allclose(transform_signals(row, ("gyro", "thrust"), r, sign)[0], [-0.1, 0.2, -0.3, 0.5])


def test_copies_keep_the_healthy_trim_in_place() -> None:
    # an airframe that needs +0.02 roll and -0.01 yaw torque to hover; a rotor-1 flight holds
    # that trim plus its damage's share (+0.005 roll, +0.004 yaw)
    rng = np.random.default_rng(1)
    healthy = rng.normal(size=(400, 10)) * 0.001
    healthy[:, 6:9] += [0.02, 0.0, -0.01]
    trim = healthy_trim([healthy[:200], healthy[200:]])
    np.testing.assert_allclose(trim, healthy.mean(axis=0))
    damaged = np.tile(trim, (50, 1))
    damaged[:, 6:9] += [0.005, 0.0, 0.004]
    copies = augment(damaged, SIGNALS, QUAD, DamageLabel.parse("symmetric:10:10@1"), "symmetry", trim)
    out = {str(lab): m for m, lab in copies}
    # on rotor 2 (a mirror in x-z, yaw flipped): the trim stays, the damage's share moves
    np.testing.assert_allclose(out["symmetric:10:10@2"][0, 6:9], trim[6:9] + [-0.005, 0.0, -0.004], atol=1e-12)
    assert healthy_trim([]) is None
