"""Fast against reference feature extractor on the real F450 ULog's windows.

Prints windows per second of each extractor measured in the same run (baseline: the
``reference`` extractor, the published per-window filter-bank loop, which runs on one core),
their ratio (target: fast >= 100x), and the per-feature correlation between the two (minimum
and median over the 222 features). ``fast`` is timed on the flight's signal matrix (the batch
path: ``matrix_features``, the flight's windows repeated ``--tile`` times so the timing is not
a few milliseconds) and on loose windows (``extract``), each pinned to one core and on all
cores, and on one core its float32 product alone (the bound of the method there); then the
fast extractor with the cross block (``FeatureConfig(cross=True)``), and its correlations
against the reference's. Every rate is the best of ``--repeat`` timed runs after
one untimed run. Usage: .venv/bin/python benchmarks/bench_features.py [--repeat N] [--tile N]
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from propwatch.converters import read_log
from propwatch.models.blas import single_thread
from propwatch.models.features import FeatureConfig, _fast_tables, sliding_windows

ULOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / "f450_prop13_asym_0_15mm.ulg"


def rate(run: Callable[[], np.ndarray], repeat: int) -> tuple[float, np.ndarray]:
    run()  # build cached tables outside the timing
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        out = run()
        best = min(best, time.perf_counter() - t)
    return out.shape[0] / best, out


def gemm_rate(cfg: FeatureConfig, repeat: int) -> float:
    """Windows per second of the fast extractor's one float32 product alone (a chunk of 256
    windows of all channels against its projections), one BLAS thread: what the rest of the
    extractor adds to is this."""
    proj = _fast_tables(cfg.bands, cfg.fs, cfg.window, cfg.rank)[0]
    x = np.random.default_rng(0).standard_normal((256 * len(cfg.channels), cfg.window)).astype(np.float32)
    with single_thread():
        r, _ = rate(lambda: (x @ proj)[:256], repeat)  # 256 windows a product
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--tile", type=int, default=20, help="fast: time on the flight repeated this many times")
    args = ap.parse_args()
    flight = read_log(ULOG)
    ref_cfg, fast_cfg = FeatureConfig("reference"), FeatureConfig("fast")
    matrix, _ = ref_cfg.signal_matrix(flight)
    windows = sliding_windows(matrix, ref_cfg.window, ref_cfg.stride)
    print(f"{ULOG.name}: {windows.shape[0]} windows of {windows.shape[1]} samples x {windows.shape[2]} channels; "
          f"load average {os.getloadavg()[0]:.1f}")
    ref_rate, ref = rate(lambda: ref_cfg.extract(windows), args.repeat)  # best of as many runs as fast gets
    tiled = np.concatenate([matrix[: (windows.shape[0] - 1) * ref_cfg.stride + ref_cfg.window]] * args.tile)
    print(f"reference (baseline):        {ref_rate:10.0f} windows/s")
    cores = os.sched_getaffinity(0)
    for label, cpus in (("one core", {min(cores)}), (f"{len(cores)} cores", cores)):
        os.sched_setaffinity(0, cpus)
        m_rate, _ = rate(lambda: fast_cfg.matrix_features(tiled), args.repeat)
        w_rate, _ = rate(lambda: fast_cfg.extract(sliding_windows(tiled, fast_cfg.window, fast_cfg.stride)), args.repeat)
        print(f"fast, flight matrix, {label:8s} {m_rate:10.0f} windows/s  ratio {m_rate / ref_rate:6.1f}x (target >= 100x)")
        print(f"fast, loose windows, {label:8s} {w_rate:10.0f} windows/s  ratio {w_rate / ref_rate:6.1f}x")
        if len(cpus) == 1:
            g_rate = gemm_rate(fast_cfg, args.repeat)
            print(f"fast's float32 product alone, {label}: {g_rate:10.0f} windows/s  ratio {g_rate / ref_rate:6.1f}x "
                  "(the bound of the method on this core)")
    os.sched_setaffinity(0, cores)
    cross_cfg = FeatureConfig("fast", cross=True)
    c_rate, _ = rate(lambda: cross_cfg.matrix_features(tiled), args.repeat)
    print(f"fast + cross block, flight matrix, {len(cores)} cores {c_rate:10.0f} windows/s  "
          f"({cross_cfg.n_features} features; {c_rate / m_rate:.2f} of the plain rate)")
    cross_ref = FeatureConfig("reference", cross=True).extract(windows[:128])
    cross_fast = cross_cfg.extract(windows[:128])
    diff = np.abs(cross_cfg.correlations(cross_fast) - cross_cfg.correlations(cross_ref))
    print(f"cross block fast vs reference on 128 windows: max |difference| {diff.max():.3g}, median {np.median(diff):.2g}")
    fast = fast_cfg.matrix_features(matrix)
    ok = ref.std(axis=0) > 0
    corr = np.array([np.corrcoef(fast[:, i], ref[:, i])[0, 1] for i in np.flatnonzero(ok)])
    print(
        f"correlation fast vs reference over {corr.size} features: min {corr.min():.5f}, "
        f"median {np.median(corr):.7f}; max |difference| {np.abs(fast - ref).max():.3g}"
    )


if __name__ == "__main__":
    main()
