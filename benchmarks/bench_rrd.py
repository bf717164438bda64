"""Writing the Rerun recording of a 120 s flight with every view: time and file size.

Target: at most 3 s and at most 50 MB. The flight is a simulated damaged F450 flight (120 s,
sensor_combined at 222 Hz, commands, motors and attitude at 333 Hz); its estimates come from
the default model in one batch (not timed), events from the replay's decision layer. The timed
part is exactly what RerunSink does during a replay: FlightRecording.start (blueprint, flight
info, raw signals, vehicle, attitude), add_estimates in the sink's batches, the events, and
finish (spectrogram, footer, rename).

Baseline, measured in the same run: the same content logged row by row with ``rr.log`` (one
call per sample and per window and view), the way a first Rerun integration usually looks.

    python benchmarks/bench_rrd.py [--duration 120] [--no-baseline]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import rerun as rr

from propwatch.labels import FAMILIES
from propwatch.replay.decision import DecisionLayer
from propwatch.replay.events import Estimate
from propwatch.viz import FlightRecording
from propwatch.viz import entities as ent
from propwatch.viz.sink import FILE_BATCH


def estimates_of(model, flight) -> list[Estimate]:  # noqa: ANN001 - a Cascade and a Flight
    p = model.predict(flight)
    return [
        Estimate(
            t=float(p.t_end[i]), index=i, type_probs={f: float(p.type_probs[i, j]) for j, f in enumerate(FAMILIES)},
            cut_sum_mm=float(p.cut_sum_mm[i]), cut_diff_mm=float(p.cut_diff_mm[i]),
            rotor_probs=[float(v) for v in p.rotor_probs[i]], latency_ms=0.0, features=p.features[i],
        )
        for i in range(len(p))
    ]


def write_bulk(path: Path, flight, config, estimates, events) -> None:  # noqa: ANN001
    rec = FlightRecording(path, name="bench")
    rec.start(flight, config)
    ev = iter(events)
    pending = next(ev, None)
    for i in range(0, len(estimates), FILE_BATCH):
        rec.add_estimates(estimates[i : i + FILE_BATCH])
        while pending is not None and pending.t <= estimates[min(i + FILE_BATCH, len(estimates)) - 1].t:
            rec.add_event(pending)
            pending = next(ev, None)
    rec.finish()


def write_rows(path: Path, flight, config, estimates, events) -> None:  # noqa: ANN001
    """The baseline: every sample and every window view as its own rr.log call."""
    rec = rr.RecordingStream("propwatch-bench-rows")
    rec.save(path)
    for name, s in flight.streams().items():
        if name == "attitude":
            continue
        for t, v in zip(s.t, s.values):
            rec.set_time(ent.TIMELINE, duration=t)
            rec.log(ent.signal_entity(name), rr.Scalars(v))
    q = flight.attitude.values[:, [1, 2, 3, 0]] if flight.attitude is not None else None
    if q is not None:
        for t, qi in zip(flight.attitude.t[::6], q[::6]):
            rec.set_time(ent.TIMELINE, duration=t)
            rec.log(ent.VEHICLE, rr.Transform3D(quaternion=qi))
    for e in estimates:
        rec.set_time(ent.TIMELINE, duration=e.t)
        rec.log(ent.TYPE_PROBS, rr.Scalars([e.type_probs[f] for f in FAMILIES]))
        rec.log(ent.ROTOR_PROBS, rr.Scalars(e.rotor_probs))
        rec.log(ent.CUT_SUM, rr.Scalars([e.cut_sum_mm]))
        rec.log(ent.CUT_DIFF, rr.Scalars([e.cut_diff_mm]))
        energies = config.band_energies(e.features[None])[0]
        for k, c in enumerate(config.channels):
            rec.log(ent.spectrum_entity(c), rr.BarChart(energies[:, k].astype(np.float32)))
        stats = config.torque_stats(e.features[None])[0]
        rec.log(ent.TORQUE_MOMENTS, rr.Scalars(stats.T.ravel()))
        rec.log(ent.ROTORS, rr.Cylinders3D(centers=np.zeros((len(e.rotor_probs), 3)), radii=0.1, lengths=0.01))
    for ev in events:
        rec.set_time(ent.TIMELINE, duration=ev.t)
        rec.log(ent.EVENTS, rr.TextLog(ev.event, level=rr.TextLogLevel.WARN))
    rec.flush()
    rec.disconnect()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args()

    from propwatch.models.default import default_model
    from propwatch.sim import simulate

    t0 = time.perf_counter()
    flight = simulate("f450", "asymmetric:0:15@1", duration=args.duration, seed=7)
    model = default_model()
    estimates = estimates_of(model, flight)
    decision = DecisionLayer(flight.vehicle.n_rotors)
    events = [ev for e in estimates for ev in decision.update(e)]
    n_samples = sum(len(s) for s in flight.streams().values())
    print(f"setup {time.perf_counter() - t0:.1f} s: {args.duration:g} s flight, {n_samples} samples in "
          f"{len(flight.streams())} streams, {len(estimates)} windows, {len(events)} events")
    with tempfile.TemporaryDirectory() as tmp:
        bulk = Path(tmp) / "bulk.rrd"
        t0 = time.perf_counter()
        write_bulk(bulk, flight, model.feature_config, estimates, events)
        t_bulk = time.perf_counter() - t0
        size = os.path.getsize(bulk) / 1e6
        print(f"propwatch recording (send_columns): {t_bulk:.2f} s, {size:.1f} MB "
              f"(targets <= 3 s, <= 50 MB: {'ok' if t_bulk <= 3 and size <= 50 else 'MISSED'})")
        if not args.no_baseline:
            rows = Path(tmp) / "rows.rrd"
            t0 = time.perf_counter()
            write_rows(rows, flight, model.feature_config, estimates, events)
            t_rows = time.perf_counter() - t0
            print(f"baseline row-by-row rr.log of the same content: {t_rows:.2f} s, "
                  f"{os.path.getsize(rows) / 1e6:.1f} MB")
            print(f"speed-up over row-by-row: {t_rows / t_bulk:.1f}x")


if __name__ == "__main__":
    main()
