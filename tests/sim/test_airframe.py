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
    trims. A seed places the battery (and flies the pilot) alike on every airframe, so one seed
    on two airframes differs by the airframes' builds alone, the same whatever the seed, while
    the seeds on one airframe differ by their battery placements (roll and pitch)."""

    def mean(f):
        hover = (f.torque.t > 1.0) & (f.torque.t < 4.0)  # after the start transient
        return f.torque.values[hover].mean(axis=0)

    trims = {a: np.array([mean(simulate("f450", None, duration=5.0, seed=s, airframe=a)) for s in range(1, 5)])
             for a in (7, 8)}
    build = trims[7] - trims[8]
    assert np.all(np.std(build, axis=0) < 0.1 * np.abs(build).max())
    battery = np.std(trims[7], axis=0)
    assert np.all(battery[:2] > 10 * np.std(build, axis=0)[:2])
    assert simulate("f450", None, duration=2.0, seed=1, airframe=7).metadata["simulator"]["airframe"] == 7


def test_a_campaign_flies_one_airframe():
    flights = campaign(duration=2.0, seed=3, airframe=5, workers=1)
    assert {f.metadata["simulator"]["airframe"] for f in flights} == {5}
