"""The cross block's 1/rev correlations: real F450 log against the simulator, rotor by rotor.

For the real ULog (propeller 13, asymmetric 0/15 mm on rotor 1) and for simulated flights of
the same damage on each rotor (same seed and airframe), prints the mean and spread over
windows of each ``CROSS_PAIRS`` correlation in the bands around the 1/rev peak (81-91 Hz),
then, for each simulated rotor, how many of the pairs have the real log's sign. Opposite rotors
should flip the pairs with gyro z or acc z (the physics the block relies on); the real log
agreeing best with rotor 1 would say the simulator's frame carries the 1/rev vibration to the
IMU with the real frame's phases, which a simulator-trained cross model needs.
Usage: .venv/bin/python benchmarks/check_phase.py [--duration 40]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from propwatch.converters import read_log
from propwatch.models.features import FeatureConfig
from propwatch.sim import simulate

ULOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / "f450_prop13_asym_0_15mm.ulg"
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
    print(f"{'':16s}" + "".join(f"{n:>16s}" for n in names))
    for label, c in rows.items():
        print(f"{label:16s}" + "".join(f"{m:+9.2f} ±{s:4.2f}  " for m, s in zip(c.mean(axis=0), c.std(axis=0))))
    real_sign = np.sign(rows["real, rotor 1"].mean(axis=0))
    for rotor in range(1, 5):
        agree = int(np.sum(np.sign(rows[f"sim, rotor {rotor}"].mean(axis=0)) == real_sign))
        print(f"simulated rotor {rotor}: {agree} of {len(names)} pairs have the real log's sign")


if __name__ == "__main__":
    main()
