"""Fixtures for the viz tests: synthetic tone flights, a stub model, one replay to .rrd + JSON lines."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import rerun as rr

from propwatch.flight import Flight, Source, Stream
from propwatch.labels import FAMILIES, DamageLabel
from propwatch.vehicle import PRESETS



# Any data Rerun cannot interpret raises instead of being dropped with a warning.
rr.set_strict_mode(True)


def tone_flight(label: str, seed: int = 0, duration: float = 10.0, fs: float = 222.0, motors: bool = True) -> Flight:
    """A flight whose rotors each add an ~85 Hz tone along their arm, the damaged one stronger and
    higher (a fast seeded stand-in for the simulator), with motor outputs and no attitude."""
    lab = DamageLabel.parse(label)
    v = PRESETS["paper-quad"]
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * fs)) / fs
    ang = np.arctan2(v.rotor_xy[:, 1], v.rotor_xy[:, 0])
    acc = rng.normal(0, 0.3, (t.size, 3)) + [0, 0, -9.81]
    acc[:, 0] += np.linspace(-0.45, 0.45, t.size)  # a slow ramp the stub model reads as damage
    gyro = rng.normal(0, 0.02, (t.size, 3))
    gyro[:, 2] += 0.8 * np.sin(2 * np.pi * t / duration)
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


class StubModel:
    """A stand-in for a fitted Cascade (the replay engine only needs ``feature_config``,
    ``vehicle`` and ``predict_windows``): the damage probability follows the window's mean
    forward acceleration (the tone flights ramp it), the rotor probabilities its mean yaw rate,
    and the cut estimates are NaN where "none" is most likely. Features are the real reference
    extractor's, so the spectra in the recording are real band energies."""

    def __init__(self) -> None:
        from propwatch.models.features import FeatureConfig

        self.feature_config = FeatureConfig(extractor="reference")
        self.vehicle = PRESETS["paper-quad"]
        self.families = FAMILIES

    def predict_windows(self, windows: np.ndarray) -> SimpleNamespace:
        cfg = self.feature_config
        w = np.asarray(windows, dtype=np.float64)
        features = cfg.extract(w)
        ax = w[:, :, cfg.channels.index("acc_x")].mean(axis=1)
        p_damage = np.clip(0.5 + ax, 0.02, 0.98)
        type_probs = np.column_stack([1 - p_damage, 0.8 * p_damage, 0.2 * p_damage])
        phase = 3.0 * w[:, :, cfg.channels.index("gyro_z")].mean(axis=1)
        raw = 1.5 + np.cos(phase[:, None] + np.arange(4)[None, :] * np.pi / 2)
        rotor_probs = p_damage[:, None] * raw / raw.sum(axis=1, keepdims=True)  # sums to P(damage)
        healthy = np.argmax(type_probs, axis=1) == 0
        cut_sum = np.where(healthy, np.nan, 20.0 * p_damage)
        cut_diff = np.where(healthy, np.nan, 5.0 * p_damage)
        return SimpleNamespace(
            t_end=np.full(len(w), np.nan), type_probs=type_probs, cut_sum_mm=cut_sum, cut_diff_mm=cut_diff,
            rotor_probs=rotor_probs, features=features,
        )


@pytest.fixture(scope="session")
def stub_model() -> StubModel:
    return StubModel()


@pytest.fixture(scope="session")
def replayed(stub_model, tmp_path_factory) -> dict:
    """One damaged tone flight replayed at max speed into a JSON lines file and an .rrd."""
    from propwatch.replay.engine import Replayer
    from propwatch.replay.sinks import JsonlSink
    from propwatch.viz import RerunSink

    out = tmp_path_factory.mktemp("replay")
    flight = tone_flight("asymmetric:0:15@1", seed=11, duration=10.0)
    rrd, jsonl = out / "flight.rrd", out / "flight.jsonl"
    summary = Replayer(flight, stub_model, speed="max", sinks=[JsonlSink(jsonl), RerunSink(rrd)]).run()
    lines = [json.loads(s) for s in jsonl.read_text().splitlines()]
    return {"flight": flight, "rrd": Path(rrd), "lines": lines, "summary": summary, "model": stub_model}
