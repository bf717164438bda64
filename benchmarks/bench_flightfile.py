"""Write and read a 10-minute 222 Hz flight in the MCAP flight format.

Baseline: decoding the same file message by message with ``mcap_ros2``'s decoder (what a
generic ROS 2 MCAP consumer does), in the same process (both single-threaded, on the same
cores). Targets: our bulk read at least 20x faster than the baseline; writing a 10-minute flight
under 0.5 s. The machine, cores and load come first, the ratio last.

    python benchmarks/bench_flightfile.py [--minutes 10] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from machine import Report, cores
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from propwatch.flight import Flight, Stream
from propwatch.flightfile import read_flight, write_flight
from propwatch.labels import DamageLabel


def synthetic_flight(minutes: float) -> Flight:
    """Rotor vibration plus noise on every stream (compresses like a real log, not like zeros)."""
    fs = 222.0
    n = int(minutes * 60 * fs)
    t = np.arange(n) / fs
    rng = np.random.default_rng(0)
    vib = np.sin(2 * np.pi * 85 * t)[:, None]
    acc = vib * [2.0, 2.0, 0.5] + rng.normal(0, 0.3, (n, 3)) + [0, 0, -9.81]
    gyro = vib * 0.2 + rng.normal(0, 0.02, (n, 3))
    torque = 0.02 * vib + rng.normal(0, 0.01, (n, 3))
    thrust = 0.375 + rng.normal(0, 0.01, n)
    motors = 0.4 + rng.normal(0, 0.02, (n, 4))
    return Flight(
        acc=Stream(t, acc), gyro=Stream(t, gyro), torque=Stream(t, torque), thrust=Stream(t, thrust),
        motors=Stream(t, motors), start_time=1.7e9, label=DamageLabel.parse("asymmetric:0:15@1"),
    )


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def decode_with_mcap_ros2(path: Path) -> int:
    count = 0
    with path.open("rb") as f:
        for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            count += 1
    return count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    out = Report()
    flight = synthetic_flight(args.minutes)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "flight.mcap"
        write_s = best_of(lambda: write_flight(flight, path), args.repeat)
        read_s = best_of(lambda: read_flight(path), args.repeat)
        t0 = time.perf_counter()
        messages = decode_with_mcap_ros2(path)
        baseline_s = time.perf_counter() - t0
        size_mb = path.stat().st_size / 1e6
    out.line(f"flight: {args.minutes:g} min at 222 Hz, {messages} messages, file {size_mb:.1f} MB; "
             f"both readers in this process on {cores()} cores")
    out.line(f"write (propwatch.flightfile.write_flight):      {write_s:.3f} s  (target < 0.5 s for 10 min)")
    out.line(f"read  (propwatch bulk numpy decode):            {read_s:.3f} s")
    out.line(f"read  (baseline: mcap_ros2 message by message): {baseline_s:.3f} s")
    out.line(f"ratio baseline / propwatch read: {baseline_s / read_s:.1f}x  (target >= 20x)")
    out.write(args.write, "bench_flightfile", "Flight file write and read (bench_flightfile.py)")


if __name__ == "__main__":
    main()
