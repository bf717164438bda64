"""Fast against reference feature extractor on the real F450 ULog's windows.

Prints windows per second of each extractor measured in the same run (baseline: the
``reference`` extractor, the published per-window filter-bank loop), their ratio (target:
fast >= 100x), and the per-feature correlation between the two (minimum and median over the
222 features). Usage: .venv/bin/python benchmarks/bench_features.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from propwatch.converters import read_log
from propwatch.models.features import FeatureConfig

ULOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / "f450_prop13_asym_0_15mm.ulg"


def rate(cfg: FeatureConfig, windows: np.ndarray, repeat: int) -> tuple[float, np.ndarray]:
    cfg.extract(windows[:4])  # build cached tables outside the timing
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        out = cfg.extract(windows)
        best = min(best, time.perf_counter() - t)
    return windows.shape[0] / best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tile", type=int, default=20, help="fast: time on the windows repeated this many times")
    args = ap.parse_args()
    flight = read_log(ULOG)
    ref_cfg, fast_cfg = FeatureConfig("reference"), FeatureConfig("fast")
    _, windows = ref_cfg.windows(flight)
    windows = np.ascontiguousarray(windows)
    print(f"{ULOG.name}: {windows.shape[0]} windows of {windows.shape[1]} samples x {windows.shape[2]} channels")
    ref_rate, ref = rate(ref_cfg, windows, 1)
    fast_rate, fast = rate(fast_cfg, np.concatenate([windows] * args.tile), args.repeat)
    fast = fast[: windows.shape[0]]
    plain_rate, plain = rate(FeatureConfig("fast", edge_rank=0), np.concatenate([windows] * args.tile), args.repeat)
    plain = plain[: windows.shape[0]]
    print(f"reference (baseline): {ref_rate:10.0f} windows/s")
    print(f"fast:                 {fast_rate:10.0f} windows/s  ratio {fast_rate / ref_rate:6.1f}x (target >= 100x)")
    print(f"fast, edge_rank=0:    {plain_rate:10.0f} windows/s  ratio {plain_rate / ref_rate:6.1f}x")
    for name, f in (("fast", fast), ("fast, edge_rank=0", plain)):
        ok = ref.std(axis=0) > 0
        corr = np.array([np.corrcoef(f[:, i], ref[:, i])[0, 1] for i in np.flatnonzero(ok)])
        print(
            f"correlation {name} vs reference over {corr.size} features: min {corr.min():.4f}, "
            f"median {np.median(corr):.6f}; max |difference| {np.abs(f - ref).max():.3g}"
        )


if __name__ == "__main__":
    main()
