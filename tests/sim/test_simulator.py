"""The simulation runs and logs in chunks: memory of a chunk, flights as if generated whole."""

from __future__ import annotations

import copy
import tracemalloc

import numpy as np
import pytest
from scipy import signal

from propwatch.sim import simulate, simulator
from propwatch.sim.damage import FLAP_BANDWIDTH_HZ
from propwatch.sim.params import sim_vehicle
from propwatch.sim.sensors import PHYS_HZ, Broadband, FlapEnvelope


def _arrays(flight) -> dict[str, np.ndarray]:
    out = {}
    for name, s in flight.streams().items():
        out[name + ".t"], out[name + ".v"] = s.t, s.values
    return out


def _whole_broadband(rng: np.random.Generator, n: int) -> np.ndarray:
    """The broadband vibration generated in one piece (the definition the blocks must match)."""
    p = sim_vehicle("f450")[1]
    flat_rms = np.array([p.broadband_acc_m_s2] * 2 + [p.broadband_acc_z_m_s2] + [p.broadband_gyro_rad_s] * 3)
    mode_rms = np.array([1.0, 1.0, 2.0, 1.0, 1.0, 0.15]) * np.repeat([p.broadband_mode_acc_m_s2, p.broadband_mode_gyro_rad_s], 3)
    a = np.exp(-2 * np.pi * p.broadband_cutoff_hz / PHYS_HZ)
    flat = signal.lfilter([np.sqrt(1 - a * a)], [1.0, -a], rng.standard_normal((n, 6)), axis=0)
    wn = 2 * np.pi * p.broadband_mode_hz
    zeta = p.broadband_mode_damping
    b, a2 = signal.bilinear([2 * zeta * wn, 0.0], [1.0, 2 * zeta * wn, wn * wn], fs=PHYS_HZ)
    mode = signal.lfilter(b, a2, rng.standard_normal((n, 6)), axis=0)
    return (flat * (flat_rms / flat.std(axis=0)) + mode * (mode_rms / mode.std(axis=0))).astype(np.float32)


def test_broadband_blocks_equal_the_whole_flight_generated_at_once():
    n = 200_003  # more than one statistics block, not a multiple of it
    rng, whole_rng = np.random.default_rng(4), np.random.default_rng(4)
    bb = Broadband(rng, n, sim_vehicle("f450")[1])
    blocks = np.concatenate([bb.next(m) for m in (1, 999, 60_000, 100_000, n)])
    np.testing.assert_array_equal(blocks, _whole_broadband(whole_rng, n))
    assert rng.bit_generator.state == whole_rng.bit_generator.state  # the generator ends where it did


def test_flap_envelope_blocks_equal_one_filter_over_the_flight():
    rng = np.random.default_rng(5)
    env = FlapEnvelope(copy.deepcopy(rng))
    blocks = np.concatenate([env.next(m) for m in (7, 5000, 12_345)])
    a = np.exp(-2 * np.pi * FLAP_BANDWIDTH_HZ / PHYS_HZ)
    white = rng.standard_normal((17_352, 2)).view(np.complex128)[:, 0]
    np.testing.assert_array_equal(blocks, signal.lfilter([np.sqrt(1 - a * a)], [1.0, -a], white / np.sqrt(2)))


@pytest.mark.parametrize(
    ("vehicle", "label", "kw"),
    [
        ("f450", "asymmetric:0:15@1", {}),
        ("f450", "longitudinal:20:20@2", {"wind": True}),
        ("crazyflie", None, {}),
    ],
)
def test_small_chunks_give_the_same_flight_as_one_chunk(monkeypatch, vehicle, label, kw):
    monkeypatch.setattr(simulator, "_CHUNK_LOG", 10_000)  # the whole 12 s flight in one chunk
    whole = _arrays(simulate(vehicle, label, 12.0, seed=3, **kw))
    monkeypatch.setattr(simulator, "_CHUNK_LOG", 137)  # chunks of 0.6 s, the last one short
    chunked = _arrays(simulate(vehicle, label, 12.0, seed=3, **kw))
    assert chunked.keys() == whole.keys()
    for k in whole:
        np.testing.assert_array_equal(chunked[k], whole[k], err_msg=k)


def _peak_mb(duration: float) -> tuple[float, float]:
    """Peak traced memory of simulating a flight, and the flight's own arrays, in MB."""
    tracemalloc.start()
    flight = simulate("f450", "longitudinal:20:20@2", duration, seed=1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    own = sum(a.nbytes for a in _arrays(flight).values())
    return peak / 1e6, own / 1e6


def test_memory_beyond_the_flight_itself_stays_flat_with_its_length(monkeypatch):
    monkeypatch.setattr(simulator, "_CHUNK_LOG", 222)  # 1 s chunks: flights of a few chunks show it
    short, short_own = _peak_mb(5.0)
    long, long_own = _peak_mb(20.0)
    # what grows with the length is the flight's arrays and the few per-step inputs held whole
    # (setpoints, disturbances: about 2.5x the logged arrays); whole-flight internal-rate arrays
    # (broadband, sensor noise: 7x the logged arrays each) would add far more
    assert long - short < 3.5 * (long_own - short_own)
