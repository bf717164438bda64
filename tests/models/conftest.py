"""Synthetic labelled flights for the models tests: fast, seeded, with the paper's effects.

Not physics (that is propwatch.sim): each rotor adds a 1/rev tone to acc and gyro in the
direction of its position (gyro yaw by its spin); a cut raises the damaged rotor's frequency
and biases the torque commands toward it, an asymmetric cut adds an imbalance tone growing
with |c1 - c2|, a longitudinal slit lowers the frequency and raises the tone's energy.
"""

from __future__ import annotations

import numpy as np
import pytest

from propwatch.flight import Flight, Source, Stream
from propwatch.labels import DamageLabel
from propwatch.vehicle import PRESETS

FS = 222.0


def synth_flight(label: str, seed: int = 0, duration: float = 20.0, name: str = "") -> Flight:
    lab = DamageLabel.parse(label)
    v = PRESETS["paper-quad"]
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * FS)) / FS
    ang = np.arctan2(v.rotor_xy[:, 1], v.rotor_xy[:, 0])
    acc = rng.normal(0, 0.3, (t.size, 3)) + [0, 0, -9.81]
    gyro = rng.normal(0, 0.02, (t.size, 3))
    torque = rng.normal(0, 0.01, (t.size, 3)) + 0.01 * np.sin(2 * np.pi * 0.3 * t)[:, None]
    thrust = 0.375 + 0.01 * rng.normal(size=t.size)
    for k in range(4):
        f, amp = 83.5 + rng.normal(0, 0.3), 0.3
        if lab.damaged and lab.rotor == k + 1:
            s, d = lab.cut_sum_mm, lab.cut_diff_mm
            if lab.type == "longitudinal":
                f -= 0.05 * s
                amp *= 1 + 0.08 * s
            else:
                f += 0.35 * s
                amp *= 1 + 0.02 * s + 0.3 * d
                bias = 0.002 * s
                torque[:, 0] += bias * np.sin(ang[k])
                torque[:, 1] -= bias * np.cos(ang[k])
                torque[:, 2] += 0.5 * bias * v.spin[k]
        ph = 2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)
        tone = amp * np.sin(ph)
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
        source=Source(path=name or f"synth-{label}-{seed}.mcap"),
    )


CAMPAIGN = (
    "none",
    "none",
    "symmetric:10:10@1",
    "symmetric:20:20@2",
    "symmetric:30:30@3",
    "asymmetric:0:10@4",
    "asymmetric:10:20@1",
    "longitudinal:20:20@2",
    "longitudinal:40:40@3",
)


@pytest.fixture(scope="session")
def synth():
    return synth_flight


@pytest.fixture(scope="session")
def synth_campaign() -> list[Flight]:
    return [synth_flight(lab, seed=i, duration=12.0) for i, lab in enumerate(CAMPAIGN)]


@pytest.fixture(scope="session")
def sim():
    """propwatch.sim.simulate for F450 flights of 20 s, memoised per (label, seed)."""
    from functools import lru_cache

    from propwatch.sim import simulate

    @lru_cache(maxsize=None)
    def fly(label: str, seed: int = 0) -> Flight:
        return simulate("f450", label, duration=20.0, seed=seed)

    return fly


@pytest.fixture(scope="session")
def fitted():
    """A cascade fitted on a short simulated paper campaign (rotor 1, symmetry augmentation;
    few epochs, few windows per cut: behaviour and coarse accuracy, not the paper's numbers)."""
    from propwatch.models.cascade import Cascade
    from propwatch.sim import campaign

    from propwatch.sim import simulate

    # the campaign has one healthy flight; a few more keep 'none' from being one flight's quirks
    flights = campaign("paper", rotors="1", duration=20.0, seed=0)
    flights += [simulate("f450", "none", duration=20.0, seed=s) for s in range(1, 7)]
    return Cascade(epochs=30, max_per_cut=200).fit(flights)
