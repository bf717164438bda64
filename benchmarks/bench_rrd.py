"""Writing the Rerun recording of a 120 s flight with every view: time and file size.

Target: at most 3 s and at most 50 MB. The flight is a simulated damaged F450 flight (120 s,
sensor_combined at 222 Hz, commands, motors and attitude at 333 Hz); its estimates come from
the default model in one batch (not timed), events from the replay's decision layer. The timed
part is exactly what RerunSink does during a replay: FlightRecording.start (blueprint, flight
info, raw signals, vehicle, attitude), add_estimates in the sink's batches, the events, and
finish (spectrogram, footer, rename).

Baseline, measured in the same run on the same cores: the same content written with Rerun's own
column API used plainly - ``send_columns`` with ``rr.Scalars.columns`` / ``Transform3D.columns``
/ ``Cylinders3D.columns`` for every signal, the attitude and each per-window series, and one
``rr.log`` per window for the band spectra (``BarChart.columns`` takes one bar chart, not a batch),
float64 as the flight holds it - what a user writing a recording with the documented API would
do. It leaves out the spectrogram image, which propwatch's recording adds. Both sides run on every
usable core (Rerun's encoder threads). The ratio comes last.

    python benchmarks/bench_rrd.py [--duration 120] [--no-baseline] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import rerun as rr
from machine import Report, cores

from propwatch.labels import FAMILIES
from propwatch.replay.decision import DecisionLayer
from propwatch.replay.events import Estimate
from propwatch.viz import FlightRecording
from propwatch.viz import entities as ent
from propwatch.viz.sink import FILE_BATCH


def estimates_of(model, flight) -> list[Estimate]:
    p = model.predict(flight)
    return [
        Estimate(
            t=float(p.t_end[i]), index=i, type_probs={f: float(p.type_probs[i, j]) for j, f in enumerate(FAMILIES)},
            cut_sum_mm=float(p.cut_sum_mm[i]), cut_diff_mm=float(p.cut_diff_mm[i]),
            rotor_probs=[float(v) for v in p.rotor_probs[i]], latency_ms=0.0, features=p.features[i],
        )
        for i in range(len(p))
    ]


def write_bulk(path: Path, flight, config, estimates, events) -> None:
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


def write_plain(path: Path, flight, config, estimates, events) -> None:
    """The baseline: Rerun's column API used plainly (see the module docstring)."""
    rec = rr.RecordingStream("propwatch-bench-plain")
    rec.save(path)
    for name, s in flight.streams().items():
        index = [rr.TimeColumn(ent.TIMELINE, duration=s.t)]
        if name == "attitude":
            quaternion = s.values[:, [1, 2, 3, 0]]  # w x y z -> x y z w
            rec.send_columns(ent.VEHICLE, indexes=index, columns=rr.Transform3D.columns(quaternion=quaternion))
            continue
        values = s.values.reshape(len(s), -1)
        rec.send_columns(ent.signal_entity(name), indexes=index, columns=rr.Scalars.columns(scalars=values))
    t = np.array([e.t for e in estimates])
    index = [rr.TimeColumn(ent.TIMELINE, duration=t)]
    type_probs = np.array([[e.type_probs[f] for f in FAMILIES] for e in estimates])
    rotor_probs = np.array([e.rotor_probs for e in estimates])
    rec.send_columns(ent.TYPE_PROBS, indexes=index, columns=rr.Scalars.columns(scalars=type_probs))
    rec.send_columns(ent.ROTOR_PROBS, indexes=index, columns=rr.Scalars.columns(scalars=rotor_probs))
    rec.send_columns(ent.CUT_SUM, indexes=index, columns=rr.Scalars.columns(scalars=[e.cut_sum_mm for e in estimates]))
    rec.send_columns(ent.CUT_DIFF, indexes=index, columns=rr.Scalars.columns(scalars=[e.cut_diff_mm for e in estimates]))
    features = np.array([e.features for e in estimates])
    stats = config.torque_stats(features)
    rec.send_columns(ent.TORQUE_MOMENTS, indexes=index, columns=rr.Scalars.columns(scalars=stats.reshape(len(t), -1)))
    red = np.array([255, 0, 0, 255], np.uint8)
    colors = (rotor_probs[..., None] * red).astype(np.uint8).reshape(-1, 4)
    rec.send_columns(ent.ROTORS, indexes=index,
                     columns=rr.Cylinders3D.columns(colors=colors).partition([rotor_probs.shape[1]] * len(t)))
    energies = config.band_energies(features)
    t0 = time.perf_counter()
    for i, e in enumerate(estimates):
        rec.set_time(ent.TIMELINE, duration=e.t)
        for k, c in enumerate(config.channels):
            rec.log(ent.spectrum_entity(c), rr.BarChart(energies[i, :, k]))
    bars = time.perf_counter() - t0
    for ev in events:
        rec.set_time(ent.TIMELINE, duration=ev.t)
        rec.log(ent.EVENTS, rr.TextLog(ev.event, level=rr.TextLogLevel.WARN))
    rec.flush()
    rec.disconnect()
    return bars


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    out = Report()

    from propwatch.models.default import default_model
    from propwatch.sim import simulate

    t0 = time.perf_counter()
    flight = simulate("f450", "asymmetric:0:15@1", duration=args.duration, seed=7)
    model = default_model()
    estimates = estimates_of(model, flight)
    decision = DecisionLayer(flight.vehicle.n_rotors)
    events = [ev for e in estimates for ev in decision.update(e)]
    n_samples = sum(len(s) for s in flight.streams().values())
    out.line(f"setup {time.perf_counter() - t0:.1f} s: {args.duration:g} s flight, {n_samples} samples in "
             f"{len(flight.streams())} streams, {len(estimates)} windows, {len(events)} events; both sides on {cores()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        bulk = Path(tmp) / "bulk.rrd"
        t0 = time.perf_counter()
        write_bulk(bulk, flight, model.feature_config, estimates, events)
        t_bulk = time.perf_counter() - t0
        size = os.path.getsize(bulk) / 1e6
        out.line(f"propwatch recording (FlightRecording, as RerunSink writes it): {t_bulk:.2f} s, {size:.1f} MB "
                 f"(targets <= 3 s, <= 50 MB: {'ok' if t_bulk <= 3 and size <= 50 else 'MISSED'})")
        if not args.no_baseline:
            plain = Path(tmp) / "plain.rrd"
            t0 = time.perf_counter()
            bars = write_plain(plain, flight, model.feature_config, estimates, events)
            t_plain = time.perf_counter() - t0
            out.line(f"baseline Rerun column API used plainly (no spectrogram): {t_plain:.2f} s "
                     f"(of which {bars:.2f} s the {len(estimates)} x {len(model.feature_config.channels)} rr.log bar charts), "
                     f"{os.path.getsize(plain) / 1e6:.1f} MB")
            out.line(f"ratio baseline / propwatch, same cores: time {t_plain / t_bulk:.2f}x, "
                     f"size {os.path.getsize(plain) / 1e6 / size:.2f}x")
    out.write(args.write, "bench_rrd", "Writing a Rerun recording (bench_rrd.py)")


if __name__ == "__main__":
    main()
