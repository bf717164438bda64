"""The cross block's 1/rev correlations: real F450 log against the simulator, rotor by rotor.

For the real ULog (propeller 13, asymmetric 0/15 mm on rotor 1) and for simulated flights of
the same damage on each rotor (same seed and airframe), prints the mean and spread over
windows of each ``CROSS_PAIRS`` correlation in the bands around the 1/rev peak (81-91 Hz),
then, for each simulated rotor, how many of the pairs have the real log's sign. Opposite rotors
should flip the pairs with gyro z or acc z (the physics the block relies on); the real log
agreeing with rotor 1 alone says the simulator's frame carries the 1/rev vibration to the IMU
with the real frame's phases, which a simulator-trained cross model needs (simulator version 5:
rotor 1 8 of 8, the others 2-3).

A second real flight of the same F450 checks that the real pattern belongs to the frame, not to
one propeller: the CSV of propeller 12 (asymmetric 0/10 mm) is the authors' copy of a rotor-1
flight rotated by 90 degrees about z to stand for rotor 2, so undoing the rotation recovers the
rotor-1 flight (acc and gyro only). Both directions are undone and compared with the ULog, as
the direction of the authors' rotation is not published.
Usage: .venv/bin/python benchmarks/check_phase.py [--duration 40]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from propwatch.converters import read_log
from propwatch.models.augment import transform_signals
from propwatch.models.features import FeatureConfig
from propwatch.sim import simulate
from propwatch.vehicle import rot_z

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
ULOG = DATA / "ulog" / "f450_prop13_asym_0_15mm.ulg"
CSV = DATA / "csv" / "f450_M2_H12_inertial.csv"
BANDS = (16, 17)  # [81, 86) and [86, 91) Hz


def one_rev(cfg: FeatureConfig, features: np.ndarray) -> np.ndarray:
    """(W, P) correlations averaged over the 1/rev bands."""
    return cfg.correlations(features)[:, list(BANDS)].mean(axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=40.0)
    args = ap.parse_args()
    cfg = FeatureConfig(cross=True)
    ch = cfg.channels
    names = [f"{ch[a]}*{ch[b]}" for a, b in cfg.cross_pairs]
    real = read_log(ULOG)
    flying = real.slice(real.acc.t[0] + 5.0, real.acc.t[-1] - 5.0)  # leave out take-off and landing
    rows = {"real, rotor 1": one_rev(cfg, cfg.flight_features(flying)[1])}
    for rotor in range(1, 5):
        sim = simulate("f450", f"asymmetric:0:15@{rotor}", duration=args.duration, seed=5)
        rows[f"sim, rotor {rotor}"] = one_rev(cfg, cfg.flight_features(sim)[1])
    rows.update(unrotated_csv(names))
    print(f"{'':24s}" + "".join(f"{n:>16s}" for n in names))
    for label, c in rows.items():
        print(f"{label:24s}" + "".join(f"{m:+9.2f} ±{s:4.2f}  " for m, s in zip(c.mean(axis=0), c.std(axis=0))))
    real_sign = np.sign(rows["real, rotor 1"].mean(axis=0))
    for label, c in rows.items():
        if label != "real, rotor 1":
            agree = int(np.sum(np.sign(c.mean(axis=0)) == real_sign))
            print(f"{label}: {agree} of {len(names)} pairs have the real ULog's sign")


def unrotated_csv(names: list[str]) -> dict[str, np.ndarray]:
    """The propeller-12 CSV rotated back by -90 and +90 degrees about z (body z down), as
    (W, P) one-rev correlations of its in-flight windows."""
    cfg = FeatureConfig(signals=("acc", "gyro"), cross=True)
    ch = cfg.channels
    if [f"{ch[a]}*{ch[b]}" for a, b in cfg.cross_pairs] != names:
        raise RuntimeError("the acc+gyro cross pairs are not the full config's")
    csv = read_log(CSV)
    matrix, _ = cfg.signal_matrix(csv.slice(csv.acc.t[0] + 5.0, csv.acc.t[-1] - 5.0))
    out = {}
    for deg in (-90, 90):
        r = rot_z(np.radians(deg))
        out[f"real prop 12, {deg:+d} deg"] = one_rev(cfg, cfg.matrix_features(transform_signals(matrix, cfg.signals, r, 1.0)))
    return out


if __name__ == "__main__":
    main()
