"""Replay engine latency, pacing and memory, and acceptance on simulated flights.

Every figure is printed with a baseline measured in the same run; the machine, cores and load
come first:

- latency, from sample arrival to estimate out: a simulated damaged flight replayed at
  ``--speed max`` with its samples handed to the engine one grid step at a time (as a live feed
  delivers them), pinned to one core with one BLAS thread. A window's latency is the wall time
  from the arrival of the sample that completes it to its estimate reaching the last sink: buffer,
  resampling, features, cascade, decision layer and the sinks (a JSON lines file and the
  recorder) - p50/p99, target p99 <= 2 ms. Baseline: the same windows predicted in one batch
  (``Cascade.predict``) on the same core, per window. The cascade call alone (``Estimate
  .latency_ms``) is printed beside it.
- real-time factor at ``--speed max`` (flight seconds per wall second); baseline: real time (1).
- drift at ``--speed 1`` with the real clock over a 30 s simulated flight (target < 50 ms);
  baseline: a naive pacer that sleeps one stride between windows (``time.sleep``).
- peak memory of a 1-hour simulated flight replayed from its .mcap file at ``--speed max``
  (target <= 400 MB), and the same replay writing a Rerun recording (``--rrd``, target <= 400 MB,
  with its time and .rrd size); baseline: reading the whole file and predicting in one batch.
  Each in a fresh process (peak resident set size).
- acceptance: simulated flights of known damage (seeds not used in training) replayed; the
  verdict should name the right rotor and type, and declare nothing on healthy flights.

Scan throughput (``--jobs``) is benchmarks/bench_scan.py's.

    python benchmarks/bench_replay.py [--model MODEL] [--hour-minutes 60]
                                      [--only latency,drift,memory,acceptance] [--write docs/results.md]

The 1-hour flight is simulated once (30 batched 2-minute flights, seeds 0-29, joined end to
end) and cached in the bench/ folder of propwatch's cache (propwatch.cache.cache_dir).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from machine import Report, one_core

from propwatch.flight import Flight, Stream
from propwatch.flightfile import write_flight
from propwatch.labels import DamageLabel
from propwatch.cache import cache_dir
from propwatch.replay import FakeClock, JsonlSink, RealClock, Replayer
from propwatch.sim import FlightSpec, simulate, simulate_batch

LABEL = "asymmetric:0:15@1"


class Recorder:
    """Keeps each estimate with the wall time it arrived (perf_counter)."""

    needs_samples = False

    def __init__(self, arrivals: list[float] | None = None) -> None:
        self.t: list[float] = []
        self.wall: list[float] = []
        self.latency: list[float] = []
        self.arrivals = arrivals
        self.arrived: list[float] = []  # wall time the block that completed each window arrived

    def open(self, flight, model) -> None:
        pass

    def estimate(self, e) -> None:
        self.wall.append(time.perf_counter())
        self.t.append(e.t)
        self.latency.append(e.latency_ms)
        if self.arrivals:
            self.arrived.append(self.arrivals[-1])

    def event(self, e) -> None:
        pass

    def close(self, summary) -> None:
        pass


def load(model_path: str | None):
    if model_path:
        from propwatch.models.modelfile import load_model

        return load_model(model_path)
    from propwatch.models.default import default_model

    return default_model()


def arriving(replayer: Replayer, step_s: float) -> list[float]:
    """Hand the replay's samples over ``step_s`` seconds at a time (a live feed's arrivals); the
    returned list gets the wall time each block is handed to the engine."""
    arrivals: list[float] = []
    replayer.source.block_s = step_s
    blocks = replayer.source.blocks

    def stamped():
        for block in blocks():
            arrivals.append(time.perf_counter())
            yield block

    replayer.source.blocks = stamped
    return arrivals


def bench_latency(model, out: Report) -> None:
    flight = simulate(label=LABEL, duration=120.0, seed=11)
    cfg = model.feature_config
    with one_core() as core, tempfile.TemporaryDirectory() as d:
        rec = Recorder()
        replayer = Replayer(flight, model, clock=FakeClock(), speed="max", sinks=[JsonlSink(Path(d) / "r.jsonl"), rec])
        rec.arrivals = arriving(replayer, 1.0 / cfg.fs)
        t0 = time.perf_counter()
        summary = replayer.run()
        live_wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        Replayer(flight, model, clock=FakeClock(), speed="max", sinks=[JsonlSink(Path(d) / "s.jsonl")]).run()
        wall = time.perf_counter() - t0
        model.predict(flight)  # warm
        t1 = time.perf_counter()
        batch = model.predict(flight)
        batch_wall = time.perf_counter() - t1
    lat = 1e3 * (np.array(rec.wall) - np.array(rec.arrived))
    model_ms = np.array(rec.latency)
    per_window_batch = 1e3 * batch_wall / len(batch)
    out.line(f"latency  pinned to core {core}, one BLAS thread; {lat.size} windows, samples arriving one grid step "
             f"({1e3 / cfg.fs:.1f} ms of flight) at a time, sinks: JSON lines file + recorder")
    out.line(f"         sample arrival -> estimate at the last sink: p50 {np.percentile(lat, 50):.3f} ms, "
             f"p99 {np.percentile(lat, 99):.3f} ms, max {lat.max():.3f} ms (target p99 <= 2 ms)")
    out.line(f"         of which the cascade call (Estimate.latency_ms): p50 {np.percentile(model_ms, 50):.3f} ms, "
             f"p99 {np.percentile(model_ms, 99):.3f} ms")
    out.line(f"         baseline batch predict (Cascade.predict) on the same core: {per_window_batch:.3f} ms/window; "
             f"replay latency mean {lat.mean():.3f} ms/window -> {lat.mean() / per_window_batch:.2f}x")
    out.line(f"rtf      --speed max on one core: {flight.duration:.0f} s of flight in {wall:.2f} s = "
             f"{flight.duration / wall:.0f}x real time with 10 s blocks, {flight.duration / live_wall:.0f}x with samples "
             f"arriving one grid step at a time (baseline real time 1x)")
    out.line(f"verdict  {summary.sentence()} (truth {LABEL}); detection delay after the first window: "
             f"{(summary.first_detected_s or float('nan')) - rec.t[0]:.3f} s")
    out.line(f"ratio    latency p99 / target: {np.percentile(lat, 99) / 2.0:.2f} (<= 1 holds)")


class TargetClock(RealClock):
    """The real clock, keeping every wall time the pacer asked to wait for."""

    def __init__(self) -> None:
        self.targets: list[float] = []

    def sleep_until(self, wall: float) -> None:
        self.targets.append(wall)
        super().sleep_until(wall)


def bench_drift(model, out: Report) -> None:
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
    out.line(f"drift    --speed 1, {t[-1] - t[0]:.1f} s: at the end {1e3 * err[-1]:.2f} ms late; per window p50 "
          f"{1e3 * np.median(err):.2f} ms, p99 {1e3 * np.percentile(err, 99):.2f} ms, max {1e3 * err.max():.2f} ms "
          f"(target < 50 ms at the end)")
    out.line(f"         baseline naive sleep-per-stride pacer: end drift {1e3 * naive_end:.1f} ms -> "
          f"{abs(naive_end) / max(abs(err[-1]), 1e-6):.0f}x the replay's")


def hour_flight(minutes: float) -> Path:
    cache = cache_dir() / "bench"
    path = cache / f"sim_{minutes:g}min_{LABEL.replace(':', '_').replace('@', 'r')}.mcap"
    if path.is_file():
        return path
    n = max(1, round(minutes / 2))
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
size = 0
if sys.argv[1] in ("replay", "rrd"):
    import os
    from propwatch.replay import JsonlSink, Replayer
    with tempfile.TemporaryDirectory() as d:
        sinks = [JsonlSink(d + "/r.jsonl")]
        if sys.argv[1] == "rrd":
            from propwatch.viz import RerunSink
            sinks.append(RerunSink(d + "/r.rrd"))
        s = Replayer(sys.argv[3], model, speed="max", sinks=sinks).run()
        size = os.path.getsize(d + "/r.rrd") if sys.argv[1] == "rrd" else 0
    n = s.n_windows
else:
    from propwatch.flightfile import read_flight
    n = len(model.predict(read_flight(sys.argv[3])))
# VmHWM, not ru_maxrss: after fork + exec, ru_maxrss still holds the parent's resident size
hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(hwm / 1024, time.perf_counter() - t0, n, size)
"""


def peak(mode: str, model_path: str | None, path: Path) -> tuple[float, float, int, int]:
    """Peak RSS (MB), wall time (s), windows and .rrd size (bytes, ``rrd`` mode) of one run in a
    fresh process: ``replay`` (JSON lines sink), ``rrd`` (the same and a Rerun .rrd file) or
    ``batch`` (read whole, predict in one batch)."""
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, mode, model_path or "", str(path)],
        capture_output=True, text=True, cwd=root, check=True,
    ).stdout.split()
    return float(out[0]), float(out[1]), int(out[2]), int(out[3])


def bench_memory(model_path: str | None, minutes: float, out: Report) -> None:
    path = hour_flight(minutes)
    rss, wall, n, _ = peak("replay", model_path, path)
    rrd_rss, rrd_wall, _, rrd_size = peak("rrd", model_path, path)
    base_rss, base_wall, _, _ = peak("batch", model_path, path)
    dur = minutes * 60
    out.line(f"memory   {minutes:g}-minute flight ({path.stat().st_size / 1e6:.0f} MB file), --speed max replay: peak RSS "
          f"{rss:.0f} MB (target <= 400 MB), {n} windows in {wall:.1f} s = {dur / wall:.0f}x real time")
    out.line(f"         baseline read whole + batch predict: peak RSS {base_rss:.0f} MB in {base_wall:.1f} s -> "
          f"replay uses {rss / base_rss:.2f}x the memory")
    out.line(f"         the same replay with --rrd: peak RSS {rrd_rss:.0f} MB (target <= 400 MB) in {rrd_wall:.1f} s, "
          f".rrd {rrd_size / 1e6:.1f} MB -> rrd/plain {rrd_rss / rss:.2f}x the memory, {rrd_wall / wall:.2f}x the time")


ACCEPTANCE = (
    "none", "none", "asymmetric:0:15@1", "asymmetric:0:10@3", "symmetric:10:10@2",
    "longitudinal:20:20@4", "asymmetric:5:20@2", "symmetric:20:20@4",
)


def bench_acceptance(model, out: Report) -> None:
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
        out.line(f"accept   {lab:22s} {'ok  ' if ok else 'MISS'} {s.verdict:12s} {s.sentence()}")
    out.line(f"accept   {right}/{len(ACCEPTANCE)} right (rotor and type for damaged flights, nothing declared for healthy); "
          f"baseline: chance for the rotor alone is 1/4")


SECTIONS = ("latency", "drift", "memory", "acceptance")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=None, help="model file (default: the default model)")
    ap.add_argument("--hour-minutes", type=float, default=60.0, help="length of the long flight")
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated subset of {','.join(SECTIONS)}")
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    only = set(args.only.split(","))
    out = Report()
    model = load(args.model)
    model_path = str(Path(args.model).resolve()) if args.model else None
    if "drift" in only:
        bench_drift(model, out)
    if "memory" in only:
        bench_memory(model_path, args.hour_minutes, out)
    if "acceptance" in only:
        bench_acceptance(model, out)
    if "latency" in only:  # last: its ratio closes the report
        bench_latency(model, out)
    out.write(args.write, "bench_replay" + ("" if only == set(SECTIONS) else "_" + "_".join(sorted(only))),
              "Replay latency, pacing and memory (bench_replay.py)")


if __name__ == "__main__":
    main()
