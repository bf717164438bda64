"""Synthetic flights and estimates for the replay tests (built directly, no simulator)."""

from __future__ import annotations

import numpy as np

from propwatch.flight import Flight, Stream
from propwatch.labels import FAMILIES
from propwatch.replay.events import Estimate


def irregular_flight(duration: float = 25.0, seed: int = 0, imu_hz: float = 230.0, cmd_hz: float = 310.0) -> Flight:
    """A flight with jittered timestamps: IMU and commands at different, irregular rates."""
    rng = np.random.default_rng(seed)

    def stamps(hz: float, offset: float) -> np.ndarray:
        n = int(duration * hz)
        dt = (1.0 / hz) * (1.0 + 0.3 * rng.uniform(-1, 1, n))
        return offset + np.cumsum(dt)

    t_imu = stamps(imu_hz, 0.013)
    t_cmd = stamps(cmd_hz, 0.021)
    t_att = stamps(50.0, 0.005)
    return Flight(
        acc=Stream(t_imu, rng.normal(size=(t_imu.size, 3))),
        gyro=Stream(t_imu, rng.normal(size=(t_imu.size, 3))),
        torque=Stream(t_cmd, rng.normal(size=(t_cmd.size, 3))),
        thrust=Stream(t_cmd, rng.uniform(0.3, 0.6, (t_cmd.size, 1))),
        attitude=Stream(t_att, np.tile([1.0, 0, 0, 0], (t_att.size, 1))),
    )


def estimate(t: float, p_damage: float, rotor: int = 1, family: str = "sym_asym", cut: tuple = (15.0, 14.0), n_rotors: int = 4, index: int = 0) -> Estimate:
    """An estimate with P(none) = 1 - p_damage, the rest on ``family``, rotor ``rotor`` at 0.7."""
    probs = dict.fromkeys(FAMILIES, 0.0)
    probs["none"] = 1.0 - p_damage
    probs[family] = p_damage
    rotor_probs = [0.1] * n_rotors
    rotor_probs[rotor - 1] = 0.7
    total = sum(rotor_probs)
    return Estimate(
        t=t,
        index=index,
        type_probs=probs,
        cut_sum_mm=cut[0],
        cut_diff_mm=cut[1],
        rotor_probs=[p / total for p in rotor_probs],
        latency_ms=0.5,
        features=np.zeros(3),
    )
