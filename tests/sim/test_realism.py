"""Realism: the simulated asymmetric 0/15 mm flight against the real ULog of that propeller."""

from __future__ import annotations

import numpy as np
from scipy.signal import welch

from propwatch.sim import simulate

from conftest import data_file


def _peak(x: np.ndarray) -> tuple[float, float]:
    f, p = welch(x, fs=222.0, nperseg=256)
    i = int(np.argmax(p[f > 2])) + int(np.sum(f <= 2))
    return float(f[i]), float(p[i])


def test_simulated_asymmetric_cut_matches_the_real_log_spectrum():
    from pyulog import ULog

    log = ULog(str(data_file("ulog/f450_prop13_asym_0_15mm.ulg")), ["sensor_combined", "actuator_controls_0"])
    sc = log.get_dataset("sensor_combined").data
    ac = log.get_dataset("actuator_controls_0").data
    t = sc["timestamp"] / 1e6
    thrust = np.interp(t, ac["timestamp"] / 1e6, ac["control[3]"])
    in_flight = thrust > 0.2  # on the ground the thrust command idles below 0.1
    assert in_flight.sum() > 222 * 30
    f_real, p_real = _peak(sc["accelerometer_m_s2[0]"][in_flight])

    sim = simulate("f450", "asymmetric:0:15@1", duration=30.0, seed=0)
    f_sim, p_sim = _peak(sim.acc.values[:, 0])

    assert 75.0 <= f_real <= 95.0
    assert 75.0 <= f_sim <= 95.0
    assert p_real / 5 <= p_sim <= p_real * 5, (p_sim, p_real)


def test_simulated_rotor_1_damage_shakes_the_imu_with_the_real_frames_phases():
    """The sign of each in-band 1/rev correlation of the cross block (81-91 Hz) is the real
    log's: the simulator's frame phases are what a simulator-trained cross model relies on."""
    from propwatch.converters import read_log
    from propwatch.models.features import FeatureConfig

    cfg = FeatureConfig(cross=True)

    def one_rev(flight):
        return cfg.correlations(cfg.flight_features(flight)[1])[:, 16:18].mean(axis=(0, 1))

    real = read_log(data_file("ulog/f450_prop13_asym_0_15mm.ulg"))
    real = one_rev(real.slice(real.acc.t[0] + 5.0, real.acc.t[-1] - 5.0))
    on1 = one_rev(simulate("f450", "asymmetric:0:15@1", duration=30.0, seed=0))
    on3 = one_rev(simulate("f450", "asymmetric:0:15@3", duration=30.0, seed=0))
    assert np.all(np.abs(real) > 0.5) and np.all(np.abs(on1) > 0.4), (real, on1)
    assert np.array_equal(np.sign(on1), np.sign(real)), (on1, real)
    assert np.sum(np.sign(on3) == np.sign(real)) <= 3, on3  # the opposite rotor looks different
