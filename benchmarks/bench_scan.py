"""Fleet scan throughput: ``propwatch scan`` of 100 two-minute simulated flights, --jobs 1 against --jobs 2.

The folder is simulated into a temporary directory (``--distinct`` different flights, half of
them damaged, each written ``--files / --distinct`` times: every file is read and analysed, so a
copy costs what a new flight costs). Each figure is the wall clock of the whole command
(``propwatch scan DIR --jobs N``, interpreter start, imports and the default model's load
included, from compiled bytecode as an installed package runs), best of ``--repeat``, run
alternately; both on every usable core. Beside it, the same work on a local Dask cluster
(``distributed.LocalCluster``, one worker process per core, one thread each; started, and the
model loaded on every worker, before the timing, as in a running cluster) through ``propwatch
scan DIR --cluster ADDRESS``, if Dask distributed is installed. Target: --jobs 2 at least 1.7x
--jobs 1 on 2 cores; the ratio comes last.

    python benchmarks/bench_scan.py [--files 100] [--distinct 10] [--duration 120] [--repeat 1] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import Report, cached_bytecode, cores

from propwatch.flightfile import write_flight
from propwatch.labels import DamageLabel
from propwatch.sim import FlightSpec, simulate_batch

LABEL = "asymmetric:0:15@1"


def make_folder(root: Path, files: int, distinct: int, duration: float) -> None:
    specs = [FlightSpec(DamageLabel.parse(LABEL if i % 2 else "none"), 1000 + i, {}) for i in range(distinct)]
    first: list[Path] = []
    for i in range(0, distinct, 10):
        for k, f in enumerate(simulate_batch("f450", specs[i : i + 10], duration)):
            first.append(write_flight(f, root / f"flight_{i + k:03d}.mcap"))
    for j in range(distinct, files):
        shutil.copyfile(first[j % distinct], root / f"flight_{j:03d}.mcap")


def propwatch_command() -> list[str]:
    script = shutil.which("propwatch", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "propwatch"]


def timed(args: list[str]) -> float:
    t0 = time.perf_counter()
    r = subprocess.run([*propwatch_command(), "scan", *args], check=False, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"propwatch scan {' '.join(args)} failed: {r.stderr[-2000:]}")
    return wall


def dask_rate(folder: Path, n: int, repeat: int) -> tuple[float, str] | None:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        return None
    from propwatch.replay.scan import _model

    with LocalCluster(n_workers=cores(), threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        with Client(address) as client:
            client.run(_model, None)  # every worker loads the model once, as a running cluster's have
        timed([str(next(folder.glob("*.mcap"))), "--cluster", address])
        best = min(timed([str(folder), "--cluster", address]) for _ in range(repeat))
    return n / best, f"{cores()} worker processes x 1 thread"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=100)
    ap.add_argument("--distinct", type=int, default=10, help="different simulated flights among the files")
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    out = Report()
    with tempfile.TemporaryDirectory() as d, cached_bytecode(Path(d) / "pycache"):
        folder = Path(d) / "flights"
        folder.mkdir()
        t0 = time.perf_counter()
        make_folder(folder, args.files, min(args.distinct, args.files), args.duration)
        size = sum(p.stat().st_size for p in folder.iterdir()) / 1e6
        out.line(f"folder: {args.files} flights of {args.duration:g} s ({args.distinct} distinct, {size:.0f} MB) "
                 f"simulated in {time.perf_counter() - t0:.0f} s")
        one = [str(next(folder.glob("*.mcap"))), "--jobs", "1"]
        timed(one)  # the default model and feature tables are cached, the code compiled and paged in
        start = min(timed(one) for _ in range(3))
        out.line(f"propwatch scan of one flight (start-up, model load and one file): {start:.2f} s")
        best = {1: float("inf"), 2: float("inf")}
        for _ in range(args.repeat):
            for jobs in (1, 2):
                best[jobs] = min(best[jobs], timed([str(folder), "--jobs", str(jobs)]))
        for jobs in (1, 2):
            out.line(f"propwatch scan --jobs {jobs} on {cores()} cores: {best[jobs]:6.2f} s, "
                     f"{args.files / best[jobs]:5.1f} files/s (whole process)")
        dask = None if args.no_dask else dask_rate(folder, args.files, args.repeat)
        if dask is None:
            out.line("Dask: not measured (--no-dask, or distributed is not installed: pip install 'propwatch[cluster]')")
        else:
            out.line(f"propwatch scan --cluster (local Dask cluster, {dask[1]}, started beforehand): "
                     f"{args.files / dask[0]:6.2f} s, {dask[0]:5.1f} files/s; {dask[0] * best[2] / args.files:.2f}x --jobs 2")
    out.line(f"ratio --jobs 2 / --jobs 1, both on {cores()} cores: {best[1] / best[2]:.2f}x (target >= 1.7x on 2 cores)")
    out.write(args.write, "bench_scan", "Fleet scan (bench_scan.py)")


if __name__ == "__main__":
    main()
