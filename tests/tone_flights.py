"""Synthetic 'tone' flights and a small real cascade fitted on them, shared by the replay and viz
tests.

A tone flight is not physics: each rotor adds a ~85 Hz tone along its arm, and the damaged rotor's
tone is stronger and shifted with the cut while the controller leans toward it. It is a fast,
seeded stand-in for the simulator where a test needs a flight with a clear damage signature.
"""

from __future__ import annotations

import numpy as np

from propwatch.flight import Flight, Source, Stream
from propwatch.labels import DamageLabel
from propwatch.vehicle import PRESETS

#: The labels the tiny model is fitted on (one flight each, seeds 0..5).
TRAIN = ("none", "none", "asymmetric:0:15@1", "asymmetric:0:10@2", "symmetric:10:10@3", "asymmetric:5:20@4")


def tone_flight(label: str, seed: int = 0, duration: float = 20.0, fs: float = 222.0, motors: bool = False) -> Flight:
    """A tone flight of the paper quad with damage ``label``; ``motors`` adds motor outputs."""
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
    motor_stream = None
    if motors:
        cmd = np.column_stack([torque, thrust])
        motor_stream = Stream(t, np.clip(cmd @ v.mixer.T, 0.0, 1.0))
    return Flight(
        acc=Stream(t, acc),
        gyro=Stream(t, gyro),
        torque=Stream(t, torque),
        thrust=Stream(t, thrust),
        motors=motor_stream,
        vehicle=v,
        label=lab,
        source=Source(path=f"tone-{label}-{seed}"),
    )


def fit_tiny_model():
    """A real Cascade fitted on the TRAIN tone flights with fast settings (seconds, not minutes)."""
    from propwatch.models.cascade import Cascade

    flights = [tone_flight(lab, seed=i, duration=15.0) for i, lab in enumerate(TRAIN)]
    return Cascade(augment="none", epochs=30, max_per_class=150, max_per_cut=40).fit(flights)
