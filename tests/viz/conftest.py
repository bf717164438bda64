"""Fixtures for the viz tests: synthetic tone flights, a tiny cascade, one replay to .rrd + JSON lines."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from propwatch.flight import Flight, Source, Stream
from propwatch.labels import DamageLabel
from propwatch.vehicle import PRESETS

TRAIN = ("none", "asymmetric:0:15@1", "none", "asymmetric:0:10@2", "symmetric:10:10@3")


def tone_flight(label: str, seed: int = 0, duration: float = 10.0, fs: float = 222.0, motors: bool = True) -> Flight:
    """A flight whose rotors each add an ~85 Hz tone along their arm, the damaged one stronger and
    higher (a fast seeded stand-in for the simulator), with motor outputs and no attitude."""
    lab = DamageLabel.parse(label)
    v = PRESETS["paper-quad"]
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    ang = np.arctan2(v.rotor_xy[:, 1], v.rotor_xy[:, 0])
    acc = rng.normal(0, 0.3, (t.size, 3)) + [0, 0, -9.81]
    gyro = rng.normal(0, 0.02, (t.size, 3))
    torque = rng.normal(0, 0.01, (t.size, 3))
    for k in range(v.n_rotors):
        f, amp = 85.0, 0.3
        if lab.type != "none" and lab.rotor == k + 1:
            f += 0.3 * lab.cut_sum_mm
            amp *= 1 + 0.1 * lab.cut_sum_mm
            torque[:, 0] += 0.002 * lab.cut_sum_mm * np.sin(ang[k])
        tone = amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
        acc[:, 0] += tone * np.cos(ang[k])
        acc[:, 1] += tone * np.sin(ang[k])
        gyro[:, 2] += 0.05 * tone * v.spin[k]
    return Flight(
        acc=Stream(t, acc),
        gyro=Stream(t, gyro),
        torque=Stream(t, torque),
        thrust=Stream(t, 0.4 + 0.01 * rng.normal(size=(t.size, 1))),
        motors=Stream(t, 0.4 + 0.01 * rng.normal(size=(t.size, 4))) if motors else None,
        vehicle=v,
        label=lab,
        source=Source(path=f"tone-{label}-{seed}"),
    )


@pytest.fixture(scope="session")
def tiny_model():
    """A real cascade fitted in a few seconds on tone flights."""
    from propwatch.models.cascade import Cascade

    flights = [tone_flight(lab, seed=i, duration=8.0) for i, lab in enumerate(TRAIN)]
    return Cascade(augment="none", epochs=20, max_per_class=100, max_per_cut=30).fit(flights)


@pytest.fixture(scope="session")
def replayed(tiny_model, tmp_path_factory) -> dict:
    """One damaged tone flight replayed at max speed into a JSON lines file and an .rrd."""
    from propwatch.replay.engine import Replayer
    from propwatch.replay.sinks import JsonlSink
    from propwatch.viz import RerunSink

    out = tmp_path_factory.mktemp("replay")
    flight = tone_flight("asymmetric:0:15@1", seed=11, duration=10.0)
    rrd, jsonl = out / "flight.rrd", out / "flight.jsonl"
    summary = Replayer(flight, tiny_model, speed="max", sinks=[JsonlSink(jsonl), RerunSink(rrd)]).run()
    lines = [json.loads(s) for s in jsonl.read_text().splitlines()]
    return {"flight": flight, "rrd": Path(rrd), "lines": lines, "summary": summary, "model": tiny_model}
