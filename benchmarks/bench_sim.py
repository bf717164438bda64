"""Simulate the paper's 18-flight campaign of 120 s F450 flights; target: at most 60 s on 2 cores.

The campaign is timed with ``--workers`` processes on every usable core (the target), then, for
the ratio, batched in one process pinned to one core against the baseline on the same core: the
same flights simulated one at a time with ``propwatch.sim.simulate`` (no batching), timed on
``--baseline-flights`` of them and scaled to 18 (every flight costs the same). Prints wall and
CPU time, flights per second, the real-time factor (simulated flight seconds per wall second),
and the acc-x Welch spectra (fs 222 Hz, 256-sample segments) of the simulated asymmetric 0/15 mm
flight and of the real ULog of that propeller. ``--memory-minutes M`` also simulates one flight
of M minutes in a fresh process and prints its peak resident memory (target for 60 minutes:
under 500 MB; a single flight runs at about 5x real time, so an hour takes about 12 minutes),
beside the flight's own arrays. The machine, cores and load come first, the ratio last.

    python benchmarks/bench_sim.py [--duration 120] [--workers 2] [--baseline-flights 2] [--memory-minutes 60]
                                   [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from machine import Report, cores, one_core
from scipy.signal import welch

from propwatch.sim import campaign, simulate
from propwatch.sim.campaign import campaign_specs

REAL_LOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / "f450_prop13_asym_0_15mm.ulg"


def cpu_seconds() -> float:
    """CPU time of this process and its finished children."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def spectrum(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return welch(x, fs=222.0, nperseg=256)


def real_acc_x() -> np.ndarray | None:
    if not REAL_LOG.is_file():
        return None
    from pyulog import ULog

    log = ULog(str(REAL_LOG), ["sensor_combined", "actuator_controls_0"])
    sc = log.get_dataset("sensor_combined").data
    ac = log.get_dataset("actuator_controls_0").data
    thrust = np.interp(sc["timestamp"], ac["timestamp"], ac["control[3]"])
    return sc["accelerometer_m_s2[0]"][thrust > 0.2]  # in flight


_PEAK = """
import sys
from propwatch.sim import simulate
f = simulate("f450", "asymmetric:0:15@1", float(sys.argv[1]) * 60, seed=0)
own = sum(s.t.nbytes + s.values.nbytes for s in f.streams().values())
hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(hwm / 1024, own / 1e6)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline-flights", type=int, default=2)
    ap.add_argument("--memory-minutes", type=float, default=0.0, help="also the peak memory of one flight this long")
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    out = Report()
    c0, t0 = cpu_seconds(), time.perf_counter()
    flights = campaign("paper", "1", "f450", args.duration, seed=0, workers=args.workers, extra_healthy=0)
    wall = time.perf_counter() - t0
    cpu = cpu_seconds() - c0
    n = len(flights)
    sim_s = n * args.duration
    out.line(f"campaign: {n} flights x {args.duration:g} s, {args.workers} workers on {cores()} cores: wall {wall:.1f} s, "
             f"cpu {cpu:.1f} s; {n / wall:.2f} flights/s, real-time factor {sim_s / wall:.0f}x (target: wall <= 60 s)")
    if args.memory_minutes > 0:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", _PEAK, str(args.memory_minutes)], check=True, capture_output=True, text=True)
        peak, own = (float(v) for v in r.stdout.split())
        out.line(f"memory: one {args.memory_minutes:g}-minute flight in a fresh process: peak RSS {peak:.0f} MB "
                 f"(target for 60 min: < 500 MB), of which the flight's own arrays {own:.0f} MB; "
                 f"{time.perf_counter() - t0:.0f} s")

    specs = campaign_specs("paper", "1", 4, 0)[: args.baseline_flights]
    with one_core() as core:
        c0, t0 = cpu_seconds(), time.perf_counter()
        campaign("paper", "1", "f450", args.duration, seed=0, workers=1, extra_healthy=0)
        one_wall, one_cpu = time.perf_counter() - t0, cpu_seconds() - c0
        c0, t0 = cpu_seconds(), time.perf_counter()
        for s in specs:
            simulate("f450", s.label, args.duration, s.seed)
        base_wall = (time.perf_counter() - t0) * n / len(specs)
        base_cpu = (cpu_seconds() - c0) * n / len(specs)
    out.line(f"pinned to core {core}: batched campaign in one process: wall {one_wall:.1f} s, cpu {one_cpu:.1f} s; "
             f"baseline one flight at a time (scaled from {len(specs)}): wall {base_wall:.1f} s, cpu {base_cpu:.1f} s")

    sim = next(f for f in flights if str(f.label) == "asymmetric:0:15@1")
    fs, ps = spectrum(sim.acc.values[:, 0])
    real = real_acc_x()
    fr, pr = spectrum(real) if real is not None else (fs, np.full_like(ps, np.nan))
    print("\nacc-x Welch PSD ((m/s^2)^2/Hz), asymmetric 0/15 mm on rotor 1: simulated vs real ULog")
    print("  f (Hz)   simulated        real")
    for i in range(0, len(fs), 4):
        print(f"  {fs[i]:6.1f}  {ps[i]:10.4g}  {pr[i]:10.4g}")
    i, j = int(np.argmax(ps[fs > 2])) + int(np.sum(fs <= 2)), int(np.nanargmax(np.where(fr > 2, pr, np.nan)))
    out.line(f"acc-x peak: simulated {fs[i]:.1f} Hz {ps[i]:.3g}, real {fr[j]:.1f} Hz {pr[j]:.3g}, ratio {ps[i] / pr[j]:.2f}")
    out.line(f"ratio batched / one at a time, both on one core: {base_wall / one_wall:.1f}x wall, {base_cpu / one_cpu:.1f}x cpu")
    out.write(args.write, "bench_sim", "Simulator speed and memory (bench_sim.py)")


if __name__ == "__main__":
    main()
