"""Airframes: one build shared by every flight of it, another build for another seed."""

from __future__ import annotations

import numpy as np

from propwatch.sim import campaign, simulate
from propwatch.sim.airframe import build_airframe
from propwatch.sim.params import F450


def test_same_seed_same_build_other_seed_other_build():
    a, again, b = build_airframe(3, 4, F450), build_airframe(3, 4, F450), build_airframe(4, 4, F450)
    assert np.array_equal(a.cg_m, again.cg_m) and a.yaw_trim_n_m == again.yaw_trim_n_m
    assert np.array_equal(a.kt_tolerance, again.kt_tolerance)
    assert not np.allclose(a.cg_m, b.cg_m) and a.yaw_trim_n_m != b.yaw_trim_n_m
    assert a.kt_tolerance.shape == a.kq_tolerance.shape == (4,)


def test_build_sizes_follow_the_parameters():
    frames = [build_airframe(s, 4, F450) for s in range(400)]
    cg = np.array([f.cg_m for f in frames])
    yaw = np.array([f.yaw_trim_n_m for f in frames])
    assert 0.8 * F450.cg_offset_m < np.std(cg) < 1.2 * F450.cg_offset_m
    assert 0.8 * F450.yaw_trim_n_m < np.std(yaw) < 1.2 * F450.yaw_trim_n_m


def test_flights_of_one_airframe_share_its_trims():
    """Healthy hover (the first third of the flight): the mean roll/pitch/yaw commands hold the
    trims, so two seeds on one airframe agree more closely than one seed on two airframes."""
    one = [simulate("f450", None, duration=12.0, seed=s, airframe=7) for s in (1, 2)]
    other = simulate("f450", None, duration=12.0, seed=1, airframe=8)

    def mean(f):
        hover = (f.torque.t > 1.0) & (f.torque.t < 4.0)  # after the start transient
        return f.torque.values[hover].mean(axis=0)

    assert np.linalg.norm(mean(one[0]) - mean(one[1])) < np.linalg.norm(mean(one[0]) - mean(other))
    assert one[0].metadata["simulator"]["airframe"] == 7


def test_a_campaign_flies_one_airframe():
    flights = campaign(duration=2.0, seed=3, airframe=5, workers=1)
    assert {f.metadata["simulator"]["airframe"] for f in flights} == {5}
