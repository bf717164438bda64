"""The pilot's setpoints, smoothed a block at a time, are those of one filter over the flight."""

from __future__ import annotations

import numpy as np

from propwatch.sim import profile


def test_setpoints_smoothed_in_blocks_equal_one_pass(monkeypatch):
    k, fs = 20_001, 666.0
    whole = profile.setpoints([np.random.default_rng(s) for s in (1, 2)], k, fs)
    monkeypatch.setattr(profile, "_SMOOTH_BLOCK", 777)
    blocks = profile.setpoints([np.random.default_rng(s) for s in (1, 2)], k, fs)
    for name in ("roll", "pitch", "yaw_rate", "vz"):
        np.testing.assert_array_equal(getattr(blocks, name), getattr(whole, name), err_msg=name)
    assert whole.roll.shape == (2, k)
