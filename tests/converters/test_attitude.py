"""The numpy quaternion conversions against scipy's Rotation."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from propwatch.converters import attitude


def _same_rotation(a, b):
    np.testing.assert_allclose(np.abs(np.sum(a * b, axis=1)), 1.0, atol=1e-12)  # q and -q alike


def test_euler_zyx_matches_scipy():
    rng = np.random.default_rng(1)
    e = rng.uniform([-3, -1.5, -3], [3, 1.5, 3], (200, 3))  # roll, pitch, yaw
    want = Rotation.from_euler("ZYX", e[:, ::-1]).as_quat(scalar_first=True)
    _same_rotation(attitude.from_euler(e[:, 0], e[:, 1], e[:, 2]), want)


def test_ros_flu_enu_to_frd_ned_matches_scipy():
    q = Rotation.random(100, random_state=2)
    enu_to_ned = Rotation.from_matrix([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    frd_to_flu = Rotation.from_matrix(np.diag([1.0, -1.0, -1.0]))
    want = (enu_to_ned * q * frd_to_flu).as_quat(scalar_first=True)
    _same_rotation(attitude.from_ros(q.as_quat()), want)


def test_level_flu_facing_east_is_frd_facing_east_in_ned():
    # identity in ROS: body x along ENU x (east); in NED, heading east is yaw +90 degrees
    got = attitude.from_ros(np.array([[0.0, 0.0, 0.0, 1.0]]))
    _same_rotation(got, attitude.from_euler(np.zeros(1), np.zeros(1), np.full(1, np.pi / 2)))
