"""Training time of the paper campaign and batch prediction speed (features plus cascade).

Simulates the paper's campaign (18 propellers; ``--rotors all`` flies each damage on every
rotor), trains a cascade on it (timed; target <= 180 s on 2 cores), then predicts every window
of every flight in batch (timed; target >= 20,000 windows/s). Baseline, measured in the same
run: the same prediction with the ``reference`` feature extractor (on one flight).
Usage: .venv/bin/python benchmarks/bench_predict.py [--rotors all] [--duration 120]
"""

from __future__ import annotations

import argparse
import time

from propwatch.models.cascade import Cascade
from propwatch.models.features import FeatureConfig
from propwatch.sim import campaign


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rotors", default="all", choices=("1", "all"))
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t = time.perf_counter()
    flights = campaign("paper", rotors=args.rotors, duration=args.duration, seed=args.seed, extra_healthy=0)
    print(f"simulated {len(flights)} flights of {args.duration:g} s in {time.perf_counter() - t:.1f} s")

    t = time.perf_counter()
    cascade = Cascade().fit(flights)
    train_s = time.perf_counter() - t
    s = cascade.summary_
    print(
        f"training: {train_s:.1f} s for {s['flights']} flights / {s['windows']} windows "
        f"({train_s / 180:.2f} of the 180 s budget)"
    )

    cascade.predict(flights[0])  # warm caches
    t = time.perf_counter()
    n = sum(len(cascade.predict(f)) for f in flights)
    fast_s = time.perf_counter() - t
    fast_rate = n / fast_s

    ref = Cascade(FeatureConfig("reference"))
    ref.__dict__.update({k: v for k, v in cascade.__dict__.items() if k != "feature_config"})
    t = time.perf_counter()
    m = len(ref.predict(flights[1]))
    ref_rate = m / (time.perf_counter() - t)

    f_only = time.perf_counter()
    for f in flights:
        cascade.feature_config.flight_features(f)
    feat_rate = n / (time.perf_counter() - f_only)
    print(f"batch prediction, reference features (baseline): {ref_rate:10.0f} windows/s")
    print(f"batch prediction, fast features + cascade:       {fast_rate:10.0f} windows/s  "
          f"ratio {fast_rate / ref_rate:.1f}x (target >= 20,000 windows/s)")
    print(f"  of which features alone (resample + extract):  {feat_rate:10.0f} windows/s")
    print(f"  {n} windows in {fast_s:.2f} s; cascade stages {fast_s - n / feat_rate:.2f} s")


if __name__ == "__main__":
    main()
