"""Fast against reference feature extractor on equal cores, at 222 Hz and at other rates.

Baselines, measured in the same run and pinned to one core: the ``reference`` extractor (the
published per-window filter-bank loop) and the same published filters run the fastest honest way,
one ``sosfilt`` call per band over all windows and channels at once (its features are checked
equal to the reference's). ``fast`` is timed on one core on the flight's signal matrix (the batch
path: ``matrix_features``, the windows repeated ``--tile`` times so the timing is not a few
milliseconds) and on loose windows (``extract`` of the same windows cut out, as a replay hands
them over; target within 2x of the batch path), and its float32 product alone (the bound of the
method); then on every core (how it scales; not a ratio), and with the cross block. At 100 Hz and
1 kHz (a simulated F450 flight logged at that rate, the window, stride and bands
``FeatureConfig.at_rate`` gives) the batch path against the one-``sosfilt``-a-band baseline, on one
core each. Every rate is the best of ``--repeat`` timed runs after one untimed run; the machine,
its cores and load come first and the equal-core ratio against the fastest baseline last
(target >= 100x at 222 Hz).
Usage: .venv/bin/python benchmarks/bench_features.py [--repeat N] [--tile N] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import scipy.signal
from machine import Report, cores, load, one_core

from propwatch.converters import read_log
from propwatch.flight import SIGNALS
from propwatch.models.blas import single_thread
from propwatch.models.features import FeatureConfig, _fast_tables, _joined, _moments, _normalised, _sos, sliding_windows
from propwatch.sim import simulate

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


def batched_reference(cfg: FeatureConfig, windows: np.ndarray) -> np.ndarray:
    """The published filters and features, one ``sosfilt`` call per band over every window and
    channel at once (no cross block): the baseline a user would write with scipy."""
    energies = np.stack(
        [np.sum(scipy.signal.sosfilt(_sos(lo, hi, cfg.fs), windows, axis=1) ** 2, axis=1) for lo, hi in cfg.bands], axis=1
    )
    if not cfg.has_torque:
        return _normalised(energies)
    i = cfg.channels.index("torque_roll")
    return _joined(_normalised(energies), None, _moments(windows[:, :, i : i + 3]))


def other_rate(fs: float, repeat: int, out: Report) -> None:
    """The batch path against the batched reference at ``fs`` on one core, a simulated flight; the
    signals it logs at ``fs`` (the simulated autopilot logs its commands at its control rate)."""
    flight = simulate("f450", "asymmetric:0:15@1", duration=60.0 if fs < 500 else 20.0, seed=1, log_rate=fs)
    signals = [s for s, stream in flight.streams().items() if s in SIGNALS and stream.nominal_rate_hz >= fs * 0.98]
    cfg = FeatureConfig.at_rate(fs, signals=tuple(signals))
    matrix, _ = cfg.signal_matrix(flight)
    ref_cfg = replace(cfg, extractor="reference")
    windows = np.ascontiguousarray(sliding_windows(matrix, cfg.window, cfg.stride))
    tiled = np.concatenate([matrix] * max(1, int(20_000 // windows.shape[0] // 4)))
    _fast_tables(cfg.bands, cfg.fs, cfg.window, cfg.rank)  # the tables are built once per model, not timed
    with one_core():
        bat_rate, _ = rate(lambda: batched_reference(ref_cfg, windows), max(1, repeat // 2))
        m_rate, _ = rate(lambda: cfg.matrix_features(tiled), repeat)
    out.line(f"{fs:g} Hz, {','.join(cfg.signals)}: windows of {cfg.window} every {cfg.stride}, {cfg.n_bands} bands to {cfg.bands[-1][1]:g} Hz "
             f"({cfg.n_features} features): reference filters one sosfilt a band {bat_rate:8.0f} windows/s, "
             f"fast flight matrix {m_rate:8.0f} windows/s, ratio {m_rate / bat_rate:.1f}x (one core each)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--tile", type=int, default=20, help="fast: time on the flight repeated this many times")
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    out = Report()
    flight = read_log(ULOG)
    ref_cfg, fast_cfg = FeatureConfig("reference"), FeatureConfig("fast")
    matrix, _ = ref_cfg.signal_matrix(flight)
    windows = sliding_windows(matrix, ref_cfg.window, ref_cfg.stride)
    out.line(f"{ULOG.name}: {windows.shape[0]} windows of {windows.shape[1]} samples x {windows.shape[2]} channels "
             f"at 222 Hz, tiled {args.tile} times for the fast side")
    tiled = np.concatenate([matrix[: (windows.shape[0] - 1) * ref_cfg.stride + ref_cfg.window]] * args.tile)
    loose = np.ascontiguousarray(sliding_windows(tiled, fast_cfg.window, fast_cfg.stride))
    with one_core() as core:
        ref_rate, ref = rate(lambda: ref_cfg.extract(windows), args.repeat)
        dense = np.ascontiguousarray(windows)
        bat_rate, bat = rate(lambda: batched_reference(ref_cfg, dense), args.repeat)
        m_rate, _ = rate(lambda: fast_cfg.matrix_features(tiled), args.repeat)
        w_rate, _ = rate(lambda: fast_cfg.extract(loose), args.repeat)
        g_rate = gemm_rate(fast_cfg, args.repeat)
    same = np.allclose(bat, ref, rtol=1e-9, atol=1e-12)
    out.line(f"pinned to core {core}, one BLAS/OpenMP thread:")
    out.line(f"reference, per window (one core):                 {ref_rate:10.0f} windows/s")
    out.line(f"reference filters, one sosfilt a band (one core): {bat_rate:10.0f} windows/s  "
             f"(features equal to the reference's: {'yes' if same else 'NO'}; the fastest baseline)")
    out.line(f"fast, flight matrix (one core):                   {m_rate:10.0f} windows/s")
    out.line(f"fast, loose windows (one core):                   {w_rate:10.0f} windows/s  "
             f"(batch / loose {m_rate / w_rate:.2f}, target <= 2)")
    out.line(f"fast's float32 product alone (one core):          {g_rate:10.0f} windows/s  (the bound of the method)")
    c_rate, _ = rate(lambda: fast_cfg.matrix_features(tiled), args.repeat)
    out.line(f"fast, flight matrix ({cores()} cores):                 {c_rate:10.0f} windows/s  "
             f"({c_rate / m_rate:.2f} x its one-core rate)")
    cross_cfg = FeatureConfig("fast", cross=True)
    x_rate, _ = rate(lambda: cross_cfg.matrix_features(tiled), args.repeat)
    out.line(f"fast + cross block, flight matrix ({cores()} cores):   {x_rate:10.0f} windows/s  "
             f"({cross_cfg.n_features} features; {x_rate / c_rate:.2f} of the plain rate)")
    cross_ref = FeatureConfig("reference", cross=True).extract(windows[:128])
    cross_fast = cross_cfg.extract(windows[:128])
    diff = np.abs(cross_cfg.correlations(cross_fast) - cross_cfg.correlations(cross_ref))
    out.line(f"cross block fast vs reference on 128 windows: max |difference| {diff.max():.3g}, median {np.median(diff):.2g}")
    fast = fast_cfg.matrix_features(matrix)
    ok = ref.std(axis=0) > 0
    corr = np.array([np.corrcoef(fast[:, i], ref[:, i])[0, 1] for i in np.flatnonzero(ok)])
    out.line(f"correlation fast vs reference over {corr.size} features: min {corr.min():.5f}, "
             f"median {np.median(corr):.7f}; max |difference| {np.abs(fast - ref).max():.3g}")
    for fs in (100.0, 1000.0):
        other_rate(fs, args.repeat, out)
    out.line(f"load average {load()} at the end")
    out.line(f"ratio, fast flight matrix / reference filters one sosfilt a band, both on one core: "
             f"{m_rate / bat_rate:.1f}x (target >= 100x; {m_rate / ref_rate:.1f}x the per-window reference)")
    out.write(args.write, "bench_features", "Feature extraction (bench_features.py)")


if __name__ == "__main__":
    main()
