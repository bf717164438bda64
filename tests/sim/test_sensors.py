"""The PX4 log: sensor_combined is the mean of 9 internal samples, so fast vibration aliases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from propwatch.sim.sensors import PHYS_HZ, px4_average

from .helpers import band_power, rotor_hz


def test_px4_average_aliases_a_150_hz_tone_to_72_hz_with_the_boxcar_gain():
    t = np.arange(9 * 2220) / PHYS_HZ
    logged = px4_average(np.cos(2 * math.pi * 150.0 * t)[:, None])[:, 0]
    assert logged.shape == (2220,)
    spec = np.abs(np.fft.rfft(logged * np.hanning(len(logged))))
    freqs = np.fft.rfftfreq(len(logged), 1 / 222.0)
    assert freqs[np.argmax(spec)] == pytest.approx(222.0 - 150.0, abs=0.2)
    # mean of 9 samples of a tone: |sin(9 x) / (9 sin x)| with x = pi f / 1998
    x = math.pi * 150.0 / PHYS_HZ
    gain = abs(math.sin(9 * x) / (9 * math.sin(x)))
    assert np.sqrt(2) * logged.std() == pytest.approx(gain, rel=0.01)


def test_a_40_mm_cut_spins_past_nyquist_and_its_peak_aliases_below_111_hz(effect_flights):
    cut, healthy = effect_flights["symmetric:40:40@1"], effect_flights["none"]
    rotor = rotor_hz(cut, 1)
    assert rotor > 115.0
    alias = 222.0 - rotor
    # the damaged rotor's vibration shows at 222 - f in the log, far above the healthy level
    assert band_power(cut, alias - 3, alias + 3) > 4 * band_power(healthy, alias - 3, alias + 3)
