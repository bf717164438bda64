"""Replay engine speed, pacing and memory, and fleet scan throughput.

Every figure is printed with a baseline measured in the same run:

- latency: per-window processing p50/p99 during a ``--speed max`` replay of a simulated
  damaged flight (target p99 <= 2 ms); baseline: the same windows predicted in one batch
  (``Cascade.predict``), per window.
- real-time factor at ``--speed max`` (flight seconds per wall second); baseline: real time (1).
- drift at ``--speed 1`` with the real clock over a 30 s simulated flight (target < 50 ms);
  baseline: a naive pacer that sleeps one stride between windows (``time.sleep``).
- peak memory of a 1-hour simulated flight replayed from its .mcap file at ``--speed max``
  (target <= 400 MB); baseline: reading the whole file and predicting in one batch. Each in a
  fresh process (peak resident set size).
- scan files/s with ``--jobs 2``; baseline: ``--jobs 1``.
- acceptance: simulated flights of known damage (seeds not used in training) replayed; the
  verdict should name the right rotor and type, and declare nothing on healthy flights.

    python benchmarks/bench_replay.py [--model MODEL] [--hour-minutes 60] [--scan-files 8]
                                      [--only latency,drift,memory,scan,acceptance]

The 1-hour flight is simulated once (30 batched 2-minute flights, seeds 0-29, joined end to
end) and cached in the bench/ folder of propwatch's cache (propwatch.models.default.cache_dir).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from propwatch.flight import Flight, Stream
from propwatch.flightfile import write_flight
from propwatch.labels import DamageLabel
from propwatch.models.default import cache_dir
from propwatch.replay import FakeClock, RealClock, Replayer
from propwatch.replay.scan import scan
from propwatch.sim import FlightSpec, simulate, simulate_batch

LABEL = "asymmetric:0:15@1"


class Recorder:
    """Keeps each estimate with the wall time it arrived (perf_counter)."""

    needs_samples = False

    def __init__(self) -> None:
        self.t: list[float] = []
        self.wall: list[float] = []
        self.latency: list[float] = []

    def open(self, flight, model) -> None:  # noqa: ANN001
        pass

    def estimate(self, e) -> None:  # noqa: ANN001
        self.wall.append(time.perf_counter())
        self.t.append(e.t)
        self.latency.append(e.latency_ms)

    def event(self, e) -> None:  # noqa: ANN001
        pass

    def close(self, summary) -> None:  # noqa: ANN001
        pass


def load(model_path: str | None):  # noqa: ANN201
    if model_path:
        from propwatch.models.modelfile import load_model

        return load_model(model_path)
    from propwatch.models.default import default_model

    return default_model()


def bench_latency(model) -> None:  # noqa: ANN001
    flight = simulate(label=LABEL, duration=120.0, seed=11)
    rec = Recorder()
    t0 = time.perf_counter()
    summary = Replayer(flight, model, clock=FakeClock(), speed="max", sinks=[rec]).run()
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    batch = model.predict(flight)
    batch_wall = time.perf_counter() - t1
    lat = np.array(rec.latency)
    per_window_batch = 1e3 * batch_wall / len(batch)
    # the same per-window work timed in thread CPU time: what is left when the machine is shared
    cfg = model.feature_config
    cpu = []
    with threadpool_limits(limits=1):
        for w in cfg.windows(flight)[1]:
            c0 = time.thread_time()
            model.predict_windows(w[None])
            cpu.append(1e3 * (time.thread_time() - c0))
    print(f"latency  windows {lat.size}: wall p50 {np.percentile(lat, 50):.3f} ms, p99 {np.percentile(lat, 99):.3f} ms, "
          f"max {lat.max():.3f} ms (target p99 <= 2 ms); thread CPU time p50 {np.percentile(cpu, 50):.3f} ms, "
          f"p99 {np.percentile(cpu, 99):.3f} ms; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"         baseline batch predict (Cascade.predict, default thread pools): {per_window_batch:.3f} ms/window; "
          f"replay mean {lat.mean():.3f} ms/window -> {lat.mean() / per_window_batch:.2f}x")
    print(f"rtf      --speed max: {flight.duration:.0f} s of flight in {wall:.2f} s = {flight.duration / wall:.0f}x real time "
          f"(baseline real time 1x)")
    print(f"verdict  {summary.sentence()} (truth {LABEL}); detection delay after the first window: "
          f"{(summary.first_detected_s or float('nan')) - rec.t[0]:.3f} s")


class TargetClock(RealClock):
    """The real clock, keeping every wall time the pacer asked to wait for."""

    def __init__(self) -> None:
        self.targets: list[float] = []

    def sleep_until(self, wall: float) -> None:
        self.targets.append(wall)
        super().sleep_until(wall)


def bench_drift(model) -> None:  # noqa: ANN001
    flight = simulate(label=LABEL, duration=30.0, seed=12)
    rec = Recorder()
    clock = TargetClock()
    Replayer(flight, model, clock=clock, speed=1.0, sinks=[rec]).run()
    t = np.array(rec.t)
    # an estimate's error: when it reached the sinks minus when its window was due
    err = np.array(rec.wall) - np.array(clock.targets)
    cfg = model.feature_config
    # baseline: sleep one stride, then process, window after window
    windows = cfg.windows(flight)[1]
    start = time.perf_counter()
    for w in windows:
        time.sleep(cfg.stride / cfg.fs)
        model.predict_windows(w[None])
    naive_end = (time.perf_counter() - start) - len(windows) * cfg.stride / cfg.fs
    print(f"drift    --speed 1, {t[-1] - t[0]:.1f} s: at the end {1e3 * err[-1]:.2f} ms late; per window p50 "
          f"{1e3 * np.median(err):.2f} ms, p99 {1e3 * np.percentile(err, 99):.2f} ms, max {1e3 * err.max():.2f} ms "
          f"(target < 50 ms at the end)")
    print(f"         baseline naive sleep-per-stride pacer: end drift {1e3 * naive_end:.1f} ms -> "
          f"{abs(naive_end) / max(abs(err[-1]), 1e-6):.0f}x the replay's")


def hour_flight(minutes: float) -> Path:
    cache = cache_dir() / "bench"
    path = cache / f"sim_{minutes:g}min_{LABEL.replace(':', '_').replace('@', 'r')}.mcap"
    if path.is_file():
        return path
    n = max(1, int(round(minutes / 2)))
    print(f"simulating {n} x 2 min for the {minutes:g}-minute flight (cached in {path}) ...", flush=True)
    parts: list[Flight] = []
    for i in range(0, n, 10):
        specs = [FlightSpec(DamageLabel.parse(LABEL), k, {}) for k in range(i, min(n, i + 10))]
        parts += simulate_batch("f450", specs, 120.0, False, None)
    streams = {}
    for name in parts[0].streams():
        ts, vs, offset = [], [], 0.0
        for p in parts:
            s = getattr(p, name)
            ts.append(s.t - p.t_start + offset)
            vs.append(s.values)
            offset += p.duration + 1.0 / 222.0
        streams[name] = Stream(np.concatenate(ts), np.concatenate(vs))
    joined = replace(parts[0], **streams)
    cache.mkdir(parents=True, exist_ok=True)
    return write_flight(joined, path)


_CHILD = """
import sys, time, tempfile
if sys.argv[2]:
    from propwatch.models.modelfile import load_model
    model = load_model(sys.argv[2])
else:
    from propwatch.models.default import default_model
    model = default_model()
t0 = time.perf_counter()
if sys.argv[1] == "replay":
    from propwatch.replay import JsonlSink, Replayer
    with tempfile.TemporaryDirectory() as d:
        s = Replayer(sys.argv[3], model, speed="max", sinks=[JsonlSink(d + "/r.jsonl")]).run()
    n = s.n_windows
else:
    from propwatch.flightfile import read_flight
    n = len(model.predict(read_flight(sys.argv[3])))
# VmHWM, not ru_maxrss: after fork + exec, ru_maxrss still holds the parent's resident size
hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(hwm / 1024, time.perf_counter() - t0, n)
"""


def peak(mode: str, model_path: str | None, path: Path) -> tuple[float, float, int]:
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, mode, model_path or "", str(path)],
        capture_output=True, text=True, cwd=root, check=True,
    ).stdout.split()
    return float(out[0]), float(out[1]), int(out[2])


def bench_memory(model_path: str | None, minutes: float) -> None:
    path = hour_flight(minutes)
    rss, wall, n = peak("replay", model_path, path)
    base_rss, base_wall, _ = peak("batch", model_path, path)
    dur = minutes * 60
    print(f"memory   {minutes:g}-minute flight ({path.stat().st_size / 1e6:.0f} MB file), --speed max replay: peak RSS "
          f"{rss:.0f} MB (target <= 400 MB), {n} windows in {wall:.1f} s = {dur / wall:.0f}x real time")
    print(f"         baseline read whole + batch predict: peak RSS {base_rss:.0f} MB in {base_wall:.1f} s -> "
          f"replay uses {rss / base_rss:.2f}x the memory")


def bench_scan(model_path: str | None, n_files: int) -> None:
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        labels = [LABEL if i % 2 else "none" for i in range(n_files)]
        flights = simulate_batch("f450", [FlightSpec(DamageLabel.parse(lab), 100 + i, {}) for i, lab in enumerate(labels)], 60.0, False, None)
        for i, f in enumerate(flights):
            write_flight(f, root / f"flight_{i:02d}.mcap")
        (root / "corrupt.mcap").write_bytes((root / "flight_00.mcap").read_bytes()[:5000])
        (root / "notes.txt").write_text("not a log\n")
        total = n_files + 2
        scan([root / "flight_00.mcap"], model=model_path, jobs=1)  # load the model once, untimed
        rates = {1: 0.0, 2: 0.0}
        for _ in range(2):  # best of two, alternating
            for jobs in (1, 2):
                t0 = time.perf_counter()
                rows = scan([root], model=model_path, jobs=jobs)
                rates[jobs] = max(rates[jobs], total / (time.perf_counter() - t0))
                ok = sum(r.ok for r in rows)
        print(f"scan     {total} files ({ok} good, {total - ok} bad, 60 s each): --jobs 2 {rates[2]:.2f} files/s; "
              f"baseline --jobs 1 {rates[1]:.2f} files/s -> {rates[2] / rates[1]:.2f}x (on {os.cpu_count()} cores)")


ACCEPTANCE = (
    "none", "none", "asymmetric:0:15@1", "asymmetric:0:10@3", "symmetric:10:10@2",
    "longitudinal:20:20@4", "asymmetric:5:20@2", "symmetric:20:20@4",
)


def bench_acceptance(model) -> None:  # noqa: ANN001
    """Replay simulated flights of known damage (seeds unseen in training); verdict vs truth."""
    flights = simulate_batch("f450", [FlightSpec(DamageLabel.parse(lab), 500 + i, {}) for i, lab in enumerate(ACCEPTANCE)], 40.0, False, None)
    right = 0
    for lab, f in zip(ACCEPTANCE, flights):
        s = Replayer(f, model, clock=FakeClock(), speed="max").run()
        truth = DamageLabel.parse(lab)
        if truth.type == "none":
            ok = s.verdict == "healthy"
        else:
            want = "longitudinal" if truth.type == "longitudinal" else truth.type
            ok = s.verdict == "damaged" and s.rotor == truth.rotor and s.damage_type == want
        right += ok
        print(f"accept   {lab:22s} {'ok  ' if ok else 'MISS'} {s.verdict:12s} {s.sentence()}")
    print(f"accept   {right}/{len(ACCEPTANCE)} right (rotor and type for damaged flights, nothing declared for healthy); "
          f"baseline: chance for the rotor alone is 1/4")


SECTIONS = ("latency", "drift", "memory", "scan", "acceptance")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=None, help="model file (default: the default model)")
    ap.add_argument("--hour-minutes", type=float, default=60.0, help="length of the long flight")
    ap.add_argument("--scan-files", type=int, default=8)
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated subset of {','.join(SECTIONS)}")
    args = ap.parse_args()
    only = set(args.only.split(","))
    model = load(args.model)
    model_path = str(Path(args.model).resolve()) if args.model else None
    if "latency" in only:
        bench_latency(model)
    if "drift" in only:
        bench_drift(model)
    if "memory" in only:
        bench_memory(model_path, args.hour_minutes)
    if "scan" in only:
        bench_scan(model_path, args.scan_files)
    if "acceptance" in only:
        bench_acceptance(model)


if __name__ == "__main__":
    main()
