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


def tone_flight(label: str, seed: int = 0, duration: float = 20.0, fs: float = 222.0) -> Flight:
    """A flight whose rotors each add a ~85 Hz tone along their arm; the damaged rotor's tone is
    stronger and shifted with the cut (not physics: a fast, seeded stand-in for the simulator)."""
    from propwatch.flight import Source
    from propwatch.labels import DamageLabel
    from propwatch.vehicle import PRESETS

    lab = DamageLabel.parse(label)
    v = PRESETS["paper-quad"]
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    ang = np.arctan2(v.rotor_xy[:, 1], v.rotor_xy[:, 0])
    acc = rng.normal(0, 0.3, (t.size, 3)) + [0, 0, -9.81]
    gyro = rng.normal(0, 0.02, (t.size, 3))
    torque = rng.normal(0, 0.01, (t.size, 3))
    thrust = 0.375 + 0.01 * rng.normal(size=(t.size, 1))
    for k in range(v.n_rotors):
        f, amp = 85.0 + rng.normal(0, 0.5), 0.3
        if lab.type != "none" and lab.rotor == k + 1:
            f += 0.3 * lab.cut_sum_mm
            amp *= 1 + 0.1 * lab.cut_sum_mm
            bias = 0.002 * lab.cut_sum_mm  # the controller leans toward the weak rotor
            torque[:, 0] += bias * np.sin(ang[k])
            torque[:, 1] -= bias * np.cos(ang[k])
            torque[:, 2] += 0.5 * bias * v.spin[k]
        tone = amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        acc[:, 0] += tone * np.cos(ang[k])
        acc[:, 1] += tone * np.sin(ang[k])
        gyro[:, 0] += 0.1 * tone * np.sin(ang[k])
        gyro[:, 1] -= 0.1 * tone * np.cos(ang[k])
        gyro[:, 2] += 0.05 * tone * v.spin[k]
    return Flight(
        acc=Stream(t, acc),
        gyro=Stream(t, gyro),
        torque=Stream(t, torque),
        thrust=Stream(t, thrust),
        vehicle=v,
        label=lab,
        source=Source(path=f"tone-{label}-{seed}"),
    )
