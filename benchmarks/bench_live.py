"""A live replay's stream: how far behind the replay a receiving Rerun process is, and what
streaming costs the replay.

Target (issue 21): at speed 1 the stream stays within a second of the replay. The flight (the
real prop-13 ULog of ../shared/data when present, else a simulated 60 s F450 flight) is replayed
at speed 1 with the default model into ``rerun --save`` on 127.0.0.1 (a Rerun process that
takes the stream as a viewer does and writes it to a file, without rendering). Every 2 s the
benchmark reads what has arrived and compares its newest estimate with the replay's clock (the
newest estimate the replay has made), read after the file: the lag printed is an upper bound.
A rendering viewer adds its own drawing time, which depends on its GPU.

Baseline, measured in the same run on the same cores: the same replay without a live viewer,
for the replay's own latency (p50/p99 of the model call per window), against a live replay
into the receiver that nothing reads meanwhile (the lag's reads run in the replay's process and
would weigh on it). The stream's size is printed beside the file recording of the same flight.
Ratio last.

    python benchmarks/bench_live.py [--flight PATH] [--end 40] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from machine import Report, cores
from rerun.chunk import RrdReader

from propwatch.models.default import default_model
from propwatch.replay import Replayer
from propwatch.viz import RerunSink, recording
from propwatch.viz import entities as ent

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / "f450_prop13_asym_0_15mm.ulg"


class Clock:
    """A sink that keeps the replay's newest estimate time and every window's latency."""

    needs_samples = False

    def __init__(self) -> None:
        self.t = 0.0
        self.latency: list[float] = []

    def open(self, flight, model) -> None: ...
    def event(self, e) -> None: ...
    def close(self, summary) -> None: ...
    def abort(self) -> None: ...

    def estimate(self, e) -> None:
        self.t = e.t
        self.latency.append(e.latency_ms)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def newest_estimate(path: Path) -> float | None:
    """The newest window time that has arrived in ``path`` (None while a chunk is half written)."""
    newest = None
    try:
        for c in RrdReader(path).stream():
            if c.entity_path == ent.TYPE_PROBS and not c.is_static and c.num_rows:
                t = max(td.total_seconds() for td in c.to_record_batch().to_pydict()[ent.TIMELINE])
                newest = max(newest or 0.0, t)
    except (RuntimeError, OSError):  # the receiver is writing the last chunk: read again next time
        return None
    return newest


@contextmanager
def receiver(path: Path) -> Iterator[Path]:
    """``rerun --save path`` on a free port of 127.0.0.1, where ``--live`` sends meanwhile."""
    port = free_port()
    rerun = str(Path(sys.executable).parent / "rerun")
    server = subprocess.Popen([rerun, "--save", str(path), "--port", str(port), "--bind", "127.0.0.1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 20
        while not recording.viewer_listening(port):
            if time.monotonic() > deadline:
                sys.exit("bench_live: rerun --save did not listen")
            time.sleep(0.1)
        recording.VIEWER_PORT = port
        yield path
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)


def replay(flight, model, end: float, sinks) -> None:
    Replayer(flight, model, speed=1.0, sinks=sinks, end=end).run()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flight", type=Path, default=None)
    ap.add_argument("--end", type=float, default=40.0, help="replay the flight up to this time (s)")
    ap.add_argument("--write", type=Path, default=None)
    args = ap.parse_args()
    if args.flight is None and REAL.is_file():
        args.flight = REAL
    if args.flight is None:
        from propwatch.sim import simulate

        flight = simulate("f450", "asymmetric:0:15@1", duration=60.0, seed=0)
        name = "simulated F450, asymmetric 0-15 mm on rotor 1"
    else:
        flight, name = args.flight, args.flight.name
    out = Report()
    model = default_model()
    out.line(f"flight {name}, replayed at speed 1 to {args.end:g} s; both sides on {cores()} cores")

    base = Clock()
    replay(flight, model, args.end, [base])
    out.line(f"baseline, no live viewer: latency p50 {np.percentile(base.latency, 50):.2f} ms, "
             f"p99 {np.percentile(base.latency, 99):.2f} ms")

    with tempfile.TemporaryDirectory() as tmp:
        quiet, file_rrd = Clock(), Path(tmp) / "file.rrd"
        with receiver(Path(tmp) / "quiet.rrd") as received:
            replay(flight, model, args.end, [RerunSink(live=True), quiet])
        stream_mb = received.stat().st_size / 1e6
        live, lags = Clock(), []
        with receiver(Path(tmp) / "sampled.rrd") as received:
            th = threading.Thread(target=replay, args=(flight, model, args.end, [RerunSink(live=True), live]))
            th.start()
            while th.is_alive():
                time.sleep(2.0)
                arrived = newest_estimate(received)
                clock = live.t  # after the read: an upper bound on the lag
                if arrived is not None and clock > 0:
                    lags.append(clock - arrived)
            th.join()
        Replayer(flight, model, speed="max", sinks=[RerunSink(file_rrd)], end=args.end).run()
        file_mb = file_rrd.stat().st_size / 1e6
    lags_a = np.array(lags)
    out.line(f"live into rerun --save: latency p50 {np.percentile(quiet.latency, 50):.2f} ms, "
             f"p99 {np.percentile(quiet.latency, 99):.2f} ms; stream {stream_mb:.2f} MB, "
             f"the file recording {file_mb:.2f} MB")
    out.line(f"stream behind the replay, {len(lags_a)} samples every 2 s: median {np.median(lags_a):.2f} s, "
             f"largest {lags_a.max():.2f} s (target <= 1 s: {'ok' if lags_a.max() <= 1.0 else 'MISSED'})")
    out.line(f"ratio live / no live, same cores: p99 latency "
             f"{np.percentile(quiet.latency, 99) / np.percentile(base.latency, 99):.2f}x")
    out.write(args.write, "bench_live", "Streaming a replay live (bench_live.py)")


if __name__ == "__main__":
    main()
