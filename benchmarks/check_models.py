"""Acceptance checks of the detection cascade; prints every number the models issue asks for.

1. Simulated accuracy: train on one seeded paper campaign (damage on all rotors), evaluate on a
   campaign of another seed on the same airframe (as the paper flew one F450): damage-type
   accuracy on flights with cuts >= 10 mm, rotor localisation, MAE of the cut sum; the same
   with the reference extractor (fast vs reference accuracy within one percentage point); and
   the fast model on a campaign of another airframe (other build trims: a new vehicle), as
   trained and calibrated (``Cascade.calibrate``) on one healthy flight of that airframe.
2. Leave-one-group-out of the paper's 20-20 propeller (number 4, symmetric): each tip's estimate.
3. Symmetry against rotation augmentation: distance of a rotor-2 flight's features to the
   symmetry- and rotation-augmented copies of the same damage flown on rotor 1 (same seed and
   airframe: the two flights differ only in the damaged rotor).
4. Real CSVs (acc+gyro, healthy vs damaged carbon quad): train on the first 60 % of each
   flight, evaluate on the last 40 %.
Each simulated check is also run with the cross block (``FeatureConfig(cross=True)``, in-band
acc/gyro correlations for the rotor stage), and that model names a rotor for the real F450 ULog.
Usage: .venv/bin/python benchmarks/check_models.py [--duration 120] [--test-seed 1] [--skip-reference] [--json out.json]
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np

from propwatch.converters import read_log
from propwatch.labels import DamageLabel
from propwatch.models.augment import augment, healthy_trim
from propwatch.models.cascade import Cascade
from propwatch.models.evaluate import evaluate, leave_one_group_out, time_split
from propwatch.models.features import FeatureConfig
from propwatch.sim import campaign, simulate

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"


def big_cut_accuracy(rep: dict) -> float:
    """Damage-type accuracy over windows of flights with no damage or cuts of 10 mm or more."""
    good = total = 0
    for r in rep["type"]["per_flight"]:
        lab = DamageLabel.parse(r["label"])
        if lab.damaged and max(lab.cut_mm) < 10:
            continue
        good += r["fractions"][r["true"]] * r["windows"]
        total += r["windows"]
    return good / total


def summary(rep: dict) -> dict:
    """The headline numbers of an evaluation report."""
    return {
        "type_accuracy": rep["type"]["accuracy"],
        "type_accuracy_cuts_ge_10mm": big_cut_accuracy(rep),
        "rotor_accuracy": rep["rotor"]["accuracy"],
        "rotor_flight_accuracy": rep["rotor"]["flight_accuracy"],
        "mae_sum_mm": rep["estimate"]["mae_sum_mm"],
        "mae_diff_mm": rep["estimate"]["mae_diff_mm"],
        "type_confusion": rep["type"]["confusion"],
        "rotor_confusion": rep["rotor"]["confusion"],
        "healthy_right": float(np.mean([r["fractions"]["none"] for r in rep["type"]["per_flight"] if r["true"] == "none"])),
    }


def headline(res: dict) -> str:
    return (f"type accuracy {100 * res['type_accuracy']:.2f} % (cuts >= 10 mm: "
            f"{100 * res['type_accuracy_cuts_ge_10mm']:.2f} %), rotor {100 * res['rotor_accuracy']:.2f} % of windows "
            f"({100 * res['rotor_flight_accuracy']:.1f} % of flights), "
            f"MAE sum {res['mae_sum_mm']:.2f} mm, diff {res['mae_diff_mm']:.2f} mm, healthy flights "
            f"{100 * res['healthy_right']:.1f} % none")


def calibrated(cascade: Cascade, duration: float, test_seed: int) -> Cascade:
    """A copy of the cascade calibrated on one healthy flight of airframe 1 that no test campaign flies."""
    healthy = simulate("f450", "none", duration=duration, seed=777_000 + test_seed, airframe=1)
    return copy.deepcopy(cascade).calibrate([healthy])


def other_airframe(cascade: Cascade, flights: list, duration: float, test_seed: int, key: str, out: dict) -> dict:
    """Headlines of the test campaign on airframe 1, as trained and calibrated on it."""
    other = summary(evaluate(cascade, flights))
    out[key] = other
    print(f"{key}: {headline(other)}")
    cal = summary(evaluate(calibrated(cascade, duration, test_seed), flights))
    out[f"{key}_calibrated"] = cal
    print(f"{key}, calibrated on one healthy flight of it: {headline(cal)}")
    return other


def simulated(duration: float, out: dict, skip_reference: bool, test_seed: int = 1) -> list:
    t = time.perf_counter()
    train = campaign("paper", rotors="all", duration=duration, seed=0)
    test = campaign("paper", rotors="all", duration=duration, seed=test_seed)
    new_airframe = campaign("paper", rotors="all", duration=duration, seed=test_seed, airframe=1)
    print(f"simulated 3 x {len(train)} flights (test seed {test_seed}) in {time.perf_counter() - t:.0f} s")
    for ext in ("fast",) if skip_reference else ("fast", "reference"):
        t = time.perf_counter()
        c = Cascade(FeatureConfig(ext)).fit(train)
        fit_s = time.perf_counter() - t
        rep = evaluate(c, test)
        res = {"fit_s": fit_s, **summary(rep)}
        out[f"simulated_{ext}"] = res
        print(f"[{ext}] fit {fit_s:.0f} s; {headline(res)}")
        print(f"[{ext}] type confusion (rows none/sym_asym/longitudinal): {res['type_confusion']}")
        for r in rep["type"]["per_flight"][:18]:
            e = next((p for p in rep["estimate"]["per_flight"] if p["flight"] == r["flight"]), None)
            est = "" if e is None else f"  sum {e['mean_sum']:.1f}±{e['std_sum']:.1f}" + (
                f" diff {e['mean_diff']:.1f}±{e['std_diff']:.1f}" if e["mean_diff"] is not None else "")
            print(f"   {r['label']:22s} " + " ".join(f"{k} {100 * v:5.1f}%" for k, v in r["fractions"].items()) + est)
        if ext == "fast":
            other = other_airframe(c, new_airframe, duration, test_seed, "simulated_fast_other_airframe", out)
            print(f"[{ext}] rotor confusion, same airframe: {res['rotor_confusion']}; other: {other['rotor_confusion']}")
            t = time.perf_counter()
            logo = leave_one_group_out(c, train + test, "symmetric:20-20")
            out["logo_20_20"] = logo
            print(f"[{ext}] LOGO symmetric 20-20 ({time.perf_counter() - t:.0f} s): sum {logo['mean_sum']:.2f} diff "
                  f"{logo['mean_diff']:.2f} -> tips {logo['d1']:.2f} / {logo['d2']:.2f} mm, errors "
                  f"{logo['error_d1']:+.2f} / {logo['error_d2']:+.2f} mm")
    t = time.perf_counter()
    c = Cascade(FeatureConfig(cross=True)).fit(train)
    fit_s = time.perf_counter() - t
    res = {"fit_s": fit_s, **summary(evaluate(c, test))}
    out["simulated_fast_cross"] = res
    print(f"[fast, cross block] fit {fit_s:.0f} s; {headline(res)}")
    other_airframe(c, new_airframe, duration, test_seed, "simulated_fast_cross_other_airframe", out)
    print(f"[fast, cross block] rotor confusion, same airframe: {res['rotor_confusion']}")
    real_ulog_rotor(c, out)
    if not skip_reference:
        d = out["simulated_fast"]["type_accuracy"] - out["simulated_reference"]["type_accuracy"]
        print(f"fast - reference type accuracy: {100 * d:+.2f} percentage points")
    return train


def real_ulog_rotor(cascade: Cascade, out: dict) -> None:
    """The rotor a simulator-trained cross model names for the real F450 log (damage on rotor 1):
    right only if the simulated frame carries the 1/rev vibration with the real one's phases
    (simulator version 5 is calibrated on this log and on a second F450 flight: M1 0.70 with
    propwatch 0.5's log inputs, 0.78 without)."""
    p = cascade.predict(read_log(DATA / "ulog" / "f450_prop13_asym_0_15mm.ulg"))
    mean = p.rotor_probs.mean(axis=0)
    out["real_ulog_cross_rotor_probs"] = mean.tolist()
    print("[fast, cross block] real F450 ULog (rotor 1 damaged): mean rotor probabilities "
          + ", ".join(f"M{i + 1} {v:.2f}" for i, v in enumerate(mean)))


def symmetry_vs_rotation(duration: float, out: dict, pairs: int = 3) -> None:
    """Mean over seeds of the distance between a rotor-2 flight and each augmented copy of the
    rotor-1 flight of the same seed and airframe with the same damage (feature means,
    standardised by the rotor-2 windows' spread; band energies alone; the yaw torque command's
    mean). Same seed: the pilot's setpoints, turbulence and battery placement are the same, so
    the distance measures the augmentation, not one flight's noise against another's. The copies
    keep the airframe's trim, taken from a healthy flight of it, as the cascade's are."""
    cfg = FeatureConfig(cross=True)  # the paper's features are all but the cross block
    paper = cfg.paper_columns
    acc: dict[str, list[float]] = {}
    for k in range(pairs):
        on2 = simulate("f450", "asymmetric:0:10@2", duration=duration, seed=100 + k)
        on1 = simulate("f450", "asymmetric:0:10@1", duration=duration, seed=100 + k)
        trim = healthy_trim([cfg.signal_matrix(simulate("f450", None, duration=duration, seed=200 + k))[0]])
        full = cfg.flight_features(on2)[1]
        target = full[:, paper]
        m1, _ = cfg.signal_matrix(on1)
        scale = target.std(axis=0) + 1e-9
        acc.setdefault("rotor2_torque_yaw_mean", []).append(float(target[:, -4].mean()))
        for method in ("symmetry", "rotation"):
            copies = {str(lab): m for m, lab in augment(m1, cfg.signals, on1.vehicle, on1.label, method, trim)}
            f_full = cfg.matrix_features(copies["asymmetric:0:10@2"])
            f = f_full[:, paper]
            d = f.mean(axis=0) - target.mean(axis=0)
            dc = cfg.correlations(f_full).mean(axis=0) - cfg.correlations(full).mean(axis=0)
            acc.setdefault(f"{method}_cross", []).append(float(np.linalg.norm(dc)))
            acc.setdefault(method, []).append(float(np.linalg.norm(d / scale)))
            acc.setdefault(f"{method}_bands", []).append(float(np.linalg.norm(d[:210])))
            sig = np.r_[np.arange(210), [210, 214, 218]]  # bands and torque means, not manoeuvre moments
            acc.setdefault(f"{method}_bands_means", []).append(float(np.linalg.norm(d[sig] / scale[sig])))
            acc.setdefault(f"{method}_torque_yaw_mean", []).append(float(f[:, -4].mean()))
    res = {k: float(np.mean(v)) for k, v in acc.items()}
    out["symmetry_vs_rotation"] = res
    print(f"symmetry vs rotation ({pairs} seeds, asymmetric:0:10 on rotor 1 -> rotor 2, same seed):")
    print(f"  distance, all features standardised: symmetry {res['symmetry']:.2f}, rotation {res['rotation']:.2f}")
    print(f"  distance, band energies:             symmetry {res['symmetry_bands']:.4f}, rotation {res['rotation_bands']:.4f}")
    print(f"  distance, bands + torque means, std: symmetry {res['symmetry_bands_means']:.2f}, "
          f"rotation {res['rotation_bands_means']:.2f}")
    print(f"  distance, cross block (correlations): symmetry {res['symmetry_cross']:.2f}, rotation {res['rotation_cross']:.2f}")
    print(f"  mean yaw torque command: rotor-2 flights {res['rotor2_torque_yaw_mean']:+.4f}, symmetry copies "
          f"{res['symmetry_torque_yaw_mean']:+.4f}, rotation copies {res['rotation_torque_yaw_mean']:+.4f}")


def real_csv(out: dict) -> None:
    csv = DATA / "csv"
    flights = [
        read_log(csv / "carbonquad_M1_Hnominal_1000g_inertial.csv", label="none"),
        read_log(csv / "carbonquad_M1_Hasymm164_1000g_inertial.csv", label="asymmetric:severity=164code@1"),
    ]
    first, last = time_split(flights, 0.6)
    for cross in (False, True):
        c = Cascade(FeatureConfig(signals=("acc", "gyro"), cross=cross)).fit(first)
        rep = evaluate(c, last)
        fr = [r["fractions"] for r in rep["type"]["per_flight"]]
        out["real_csv_cross" if cross else "real_csv"] = {
            "type_accuracy": rep["type"]["accuracy"], "per_flight": rep["type"]["per_flight"], "families": list(c.families)}
        print(f"real CSVs (acc+gyro{', cross block' if cross else ''}, last 40 %): healthy/damaged accuracy "
              f"{100 * rep['type']['accuracy']:.2f} % (healthy flight: {100 * fr[0]['none']:.1f} % none; damaged flight: "
              f"{100 * fr[1]['sym_asym']:.1f} % damaged); model families {c.families}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--test-seed", type=int, default=1, help="seed of the test campaigns (training uses seed 0)")
    ap.add_argument("--skip-reference", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--only", choices=("sim", "symmetry", "csv"))
    args = ap.parse_args()
    out: dict = {}
    if args.only in (None, "csv"):
        real_csv(out)
    if args.only in (None, "symmetry"):
        symmetry_vs_rotation(min(args.duration, 60.0), out)
    if args.only in (None, "sim"):
        simulated(args.duration, out, args.skip_reference, args.test_seed)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    main()
