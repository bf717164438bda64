"""Training time of the paper campaign and batch prediction speed (features plus cascade) on one core.

Simulates the paper's campaign (18 propellers; ``--rotors all`` flies each damage on every
rotor), trains a cascade on it on every usable core (timed; target <= 180 s on 2 cores), then,
pinned to one core with one BLAS thread, predicts every window of every flight in batch (timed;
target >= 20,000 windows/s per core). Baseline, measured in the same run on the same core: the
same prediction with the ``reference`` feature extractor (on one flight). The ratio comes last.
Usage: .venv/bin/python benchmarks/bench_predict.py [--rotors all] [--duration 120] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from machine import Report, cores, one_core

from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.sim import campaign


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rotors", default="all", choices=("1", "all"))
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    out = Report()
    t = time.perf_counter()
    flights = campaign("paper", rotors=args.rotors, duration=args.duration, seed=args.seed, extra_healthy=0)
    out.line(f"simulated {len(flights)} flights of {args.duration:g} s in {time.perf_counter() - t:.1f} s")

    t = time.perf_counter()
    cascade = Cascade().fit(flights)
    train_s = time.perf_counter() - t
    s = cascade.summary_
    out.line(f"training on {cores()} cores: {train_s:.1f} s for {s['flights']} flights / {s['windows']} windows "
             f"({train_s / 180:.2f} of the 180 s budget on 2 cores)")

    ref = Cascade(FeatureConfig("reference"))
    ref.__dict__.update({k: v for k, v in cascade.__dict__.items() if k != "feature_config"})
    with one_core() as core:
        cascade.predict(flights[0])  # warm caches
        t = time.perf_counter()
        n = sum(len(cascade.predict(f)) for f in flights)
        fast_s = time.perf_counter() - t
        fast_rate = n / fast_s
        t = time.perf_counter()
        m = len(ref.predict(flights[1]))
        ref_rate = m / (time.perf_counter() - t)
        t = time.perf_counter()
        for f in flights:
            cascade.feature_config.flight_features(f)
        feat_rate = n / (time.perf_counter() - t)
    out.line(f"both sides pinned to core {core}, one BLAS/OpenMP thread:")
    out.line(f"batch prediction, reference features (baseline): {ref_rate:10.0f} windows/s")
    out.line(f"batch prediction, fast features + cascade:       {fast_rate:10.0f} windows/s")
    out.line(f"  of which features alone (resample + extract):  {feat_rate:10.0f} windows/s")
    out.line(f"  {n} windows in {fast_s:.2f} s; cascade stages {fast_s - n / feat_rate:.2f} s")
    out.line(f"ratio on one core each: fast / reference {fast_rate / ref_rate:.1f}x; "
             f"{fast_rate:.0f} windows/s per core is {fast_rate / 20000:.2f} of the 20,000 target")
    out.write(args.write, "bench_predict", "Training and batch prediction (bench_predict.py)")


if __name__ == "__main__":
    main()
