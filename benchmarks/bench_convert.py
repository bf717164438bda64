"""Convert the real F450 ULog to the MCAP flight format, and a folder of 20 logs with --jobs 2.

Baseline: the time pyulog alone takes to parse the same file (``ULog(path)``, all topics),
measured in the same run. Target: convert (read + write .mcap) at most 2x that.
Then files per second for ``propwatch convert FOLDER -o OUT --jobs 2`` on 20 copies (links) of
the log, wall clock of the whole command (with --jobs 1 for comparison).

    python benchmarks/bench_convert.py [--repeat 7] [--log ../shared/data/ulog/...ulg]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pyulog import ULog

from propwatch.converters import read_log
from propwatch.flightfile import write_flight

DEFAULT_LOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / "f450_prop13_asym_0_15mm.ulg"


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", type=Path, default=DEFAULT_LOG)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--files", type=int, default=20)
    args = ap.parse_args()
    if not args.log.is_file():
        sys.exit(f"benchmark log not found: {args.log}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "f.mcap"
        convert = lambda: write_flight(read_log(args.log), out)  # noqa: E731
        parse = lambda: ULog(str(args.log))  # noqa: E731
        convert(), parse()  # warm the page cache and imports
        t_parse = median_time(parse, args.repeat)
        t_convert = median_time(convert, args.repeat)
        print(f"log: {args.log.name} ({args.log.stat().st_size / 1e6:.1f} MB)")
        print(f"pyulog parse (baseline):   {t_parse * 1e3:7.1f} ms  (median of {args.repeat})")
        print(f"convert ULog -> .mcap:     {t_convert * 1e3:7.1f} ms")
        print(f"ratio convert / parse:     {t_convert / t_parse:7.2f}  (target <= 2)")

        folder = Path(tmp) / "logs"
        folder.mkdir()
        for i in range(args.files):
            (folder / f"flight_{i:02d}.ulg").symlink_to(args.log.resolve())
        print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f} (other work slows wall times)")
        for jobs in (1, 2):
            dest = Path(tmp) / f"out{jobs}"
            cpu0 = _children_cpu()
            t0 = time.perf_counter()
            r = subprocess.run(
                [sys.executable, "-m", "propwatch", "convert", str(folder), "-o", str(dest), "--jobs", str(jobs)],
                capture_output=True, text=True,
            )
            wall = time.perf_counter() - t0
            if r.returncode != 0:
                sys.exit(f"convert failed: {r.stderr}")
            n = len(list(dest.glob("*.mcap")))
            cpu = _children_cpu() - cpu0
            print(
                f"propwatch convert, {n} files, --jobs {jobs}: {wall:6.2f} s  {n / wall:6.1f} files/s"
                f"  (CPU {cpu:5.2f} s, {cpu / n * 1e3:5.0f} ms per file)"
            )


def _children_cpu() -> float:
    """User + system CPU seconds of finished child processes (and theirs)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


if __name__ == "__main__":
    main()
