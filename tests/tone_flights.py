"""Synthetic 'tone' flights and a small real cascade fitted on them, shared by the replay and viz
tests.

A tone flight is not physics (that is propwatch.sim): a fast, seeded flight with the paper's
effects, for tests that need a clear damage signature in seconds.
"""

from __future__ import annotations

import numpy as np

from propwatch.flight import Flight, Source, Stream
from propwatch.labels import DamageLabel
from propwatch.vehicle import PRESETS

FS = 222.0
#: The labels the tiny model is fitted on (one flight each, seeds 0..5).
TRAIN = ("none", "none", "asymmetric:0:15@1", "asymmetric:0:10@2", "symmetric:10:10@3", "asymmetric:5:20@4")


def tone_flight(
    label: str, seed: int = 0, duration: float = 20.0, fs: float = FS, name: str = "", motors: bool = False
) -> Flight:
    """A tone flight of the paper quad with damage ``label``; ``motors`` adds motor outputs.

    Each rotor adds a 1/rev tone to acc and gyro in the direction of its position (gyro yaw by its
    spin); a cut raises the damaged rotor's frequency and biases the torque commands toward it, an
    asymmetric cut adds an imbalance growing with |c1 - c2|, a longitudinal slit lowers the
    frequency and raises the tone's energy.
    """
    lab = DamageLabel.parse(label)
    v = PRESETS["paper-quad"]
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    ang = np.arctan2(v.rotor_xy[:, 1], v.rotor_xy[:, 0])
    acc = rng.normal(0, 0.3, (t.size, 3)) + [0, 0, -9.81]
    gyro = rng.normal(0, 0.02, (t.size, 3))
    torque = rng.normal(0, 0.01, (t.size, 3)) + 0.01 * np.sin(2 * np.pi * 0.3 * t)[:, None]
    thrust = 0.375 + 0.01 * rng.normal(size=(t.size, 1))
    for k in range(v.n_rotors):
        f, amp = 83.5 + rng.normal(0, 0.3), 0.3
        if lab.damaged and lab.rotor == k + 1:
            s, d = lab.cut_sum_mm, lab.cut_diff_mm
            if lab.type == "longitudinal":
                f -= 0.05 * s
                amp *= 1 + 0.08 * s
            else:
                f += 0.35 * s
                amp *= 1 + 0.02 * s + 0.3 * d
                bias = 0.002 * s  # the controller leans toward the weak rotor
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
        source=Source(path=name or f"tone-{label}-{seed}.mcap"),
    )


def fit_tiny_model():
    """A real Cascade fitted on the TRAIN tone flights with fast settings (seconds, not minutes)."""
    from propwatch.models.cascade import Cascade

    flights = [tone_flight(lab, seed=i, duration=15.0) for i, lab in enumerate(TRAIN)]
    return Cascade(augment="none", epochs=30, max_per_class=150, max_per_cut=40).fit(flights)
