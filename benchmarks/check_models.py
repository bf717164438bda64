"""Acceptance checks of the detection cascade; prints every number and can write docs/results.md.

1. Simulated F450: train on the seed-0 paper campaign flown on every rotor, evaluate on a
   campaign of another seed on the same airframe (as the paper flew one F450), for each preset
   (``default``, ``portable``, ``paper``), the reference extractor and the cross block: damage
   type (all windows and flights with cuts >= 10 mm), rotor, cut-sum error, healthy windows.
   The same models on a campaign of another airframe, as trained and calibrated on one healthy
   flight of it.
2. The README's path: ``simulate --campaign paper`` (with its extra healthy flights) and
   ``train``; how many healthy flights of another seed a replay would call damaged.
3. Other vehicles and log rates: a hexa campaign logged at 180 Hz and F450 campaigns at 100 Hz
   and 1 kHz, each trained at its flights' rate.
4. Leave-one-group-out of the paper's 20-20 propeller (number 4, symmetric): each tip's estimate.
5. Symmetry against rotation augmentation: distance of a rotor-2 flight's features to the
   symmetry- and rotation-augmented copies of the same damage flown on rotor 1.
6. Real logs: the carbon-quad CSVs (acc+gyro; train on the first 60 % of each flight, test on
   the rest), and what a simulator-trained cross model and the built-in model say for the real
   F450 ULog (asymmetric 0/15 mm on rotor 1).
7. CrazyPAD: real Crazyflie flights with cuts on M3, trained on two recordings of each condition,
   tested on the others (gyro, acc z, commands at the logs' 101 Hz).
8. Healthy-only and carried-over models: healthy-only on the carbon-quad CSVs and the CrazyPAD
   healthy recordings; F450 models calibrated on one healthy flight of a simulated carbon quad,
   of a simulated hexa and of the real carbon quad; payload and centre-of-mass flights.
9. The paper's protocol: its 18 propellers flown on rotor 1 and augmented onto the other rotors,
   the windows split at random 40/30/30 (train/validation/test, as the paper split its samples),
   the paper's and the default cascade trained on the 40 %; each propeller's test windows of
   each type beside the paper's per-flight table. Test windows overlap training windows of the
   same flight (stride 32 of 256 samples), as the paper's did: this measures how separable the
   simulated propellers are, as the paper's table measures the real ones, not how a model does
   on a new flight (item 1 does that).

Usage: python benchmarks/check_models.py [--duration 120] [--test-seed 1] [--skip-reference]
       [--only sim|readme|rates|symmetry|real|crazypad|novelty|paper] [--json out.json] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from propwatch.converters import read_log
from propwatch.converters.discover import find_logs
from propwatch.flight import Flight
from propwatch.labels import DamageLabel
from propwatch.models.augment import augment, healthy_trim
from propwatch.models.cascade import Cascade
from propwatch.models.dataset import build_dataset, check_vehicles, flight_name
from propwatch.models.evaluate import evaluate, leave_one_group_out
from propwatch.models.features import FeatureConfig, slowest_rate
from propwatch.models.inputs import StageInputs, available
from propwatch.replay.scan import analyse_flight
from propwatch.sim import campaign, simulate
from propwatch.sim.campaign import EXTRA_HEALTHY, campaign_specs
from propwatch.sim.simulator import FlightSpec, simulate_batch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import results_md  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
ULOG = DATA / "ulog" / "f450_prop13_asym_0_15mm.ulg"
#: The simulated models: (key, feature config, preset, what it is).
MODELS = (
    ("default", FeatureConfig(), "default", "default preset"),
    ("portable", FeatureConfig(), "portable", "portable preset (no trim history)"),
    ("paper", FeatureConfig(), "paper", "paper preset (the paper's cascade)"),
    ("cross", FeatureConfig(cross=True), "default", "default preset, cross block"),
    ("reference", FeatureConfig("reference"), "default", "default preset, reference extractor"),
)


def time_split(flights: list[Flight], fraction: float) -> tuple[list[Flight], list[Flight]]:
    """Each flight cut at ``fraction`` of its duration: (first parts, last parts)."""
    if not 0 < fraction < 1:
        raise ValueError(f"split fraction must be in (0, 1), got {fraction}")
    first, last = [], []
    for i, f in enumerate(flights):
        cut = f.t_start + fraction * f.duration
        name = f.source.path or flight_name(f, i)
        first.append(replace(f.slice(f.t_start, cut), source=replace(f.source, path=f"{name}[:{fraction:g}]")))
        last.append(replace(f.slice(cut, f.t_end + 1.0), source=replace(f.source, path=f"{name}[{fraction:g}:]")))
    return first, last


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
    return (f"type {100 * res['type_accuracy']:.2f} % (cuts >= 10 mm: {100 * res['type_accuracy_cuts_ge_10mm']:.2f} %), "
            f"rotor {100 * res['rotor_accuracy']:.2f} % of windows ({100 * res['rotor_flight_accuracy']:.1f} % of flights), "
            f"MAE sum {res['mae_sum_mm']:.2f} mm, diff {res['mae_diff_mm']:.2f} mm, healthy {100 * res['healthy_right']:.1f} % none")


#: The paper's per-flight damage-type table (real flights, rotor 1): propeller label -> share of
#: its windows given none, sym/asym, longitudinal (the paper's Table "Performance in damage
#: estimation", classes C0, C1, C2, in percent).
PAPER_TYPE_TABLE: dict[str, tuple[float, float, float]] = {
    "none": (97.71, 0.89, 1.39),
    "symmetric:5:5@1": (34.85, 62.51, 2.64), "symmetric:10:10@1": (10.44, 86.97, 2.59),
    "symmetric:15:15@1": (0.88, 98.50, 0.62), "symmetric:20:20@1": (0.00, 99.62, 0.38),
    "symmetric:25:25@1": (0.22, 99.34, 0.44), "symmetric:30:30@1": (1.40, 96.69, 1.91),
    "symmetric:35:35@1": (0.13, 92.93, 6.94), "symmetric:40:40@1": (0.27, 99.47, 0.27),
    "asymmetric:0:5@1": (6.49, 42.92, 50.59), "asymmetric:0:10@1": (4.43, 93.98, 1.59),
    "asymmetric:0:15@1": (0.00, 98.28, 1.72), "asymmetric:10:15@1": (8.24, 81.26, 10.50),
    "asymmetric:10:20@1": (0.26, 99.74, 0.00),
    "longitudinal:10:10@1": (4.40, 2.88, 93.06), "longitudinal:20:20@1": (2.72, 1.99, 95.29),
    "longitudinal:30:30@1": (2.63, 4.00, 93.38), "longitudinal:40:40@1": (2.06, 1.96, 95.98),
}
_FAMILIES = ("none", "sym_asym", "longitudinal")


def against_paper(rows: list[dict]) -> dict:
    """Each propeller's simulated share of windows of its right type beside the paper's, the
    mean and largest distance in points, and each one's most frequent wrong type beside the
    paper's (its dominant confusion)."""
    out = []
    for r in rows:
        paper = PAPER_TYPE_TABLE.get(r["label"])
        if paper is None:
            continue
        sim = [100 * float(r["fractions"][f]) for f in _FAMILIES]
        right = _FAMILIES.index(DamageLabel.parse(r["label"]).family)
        wrong = [i for i in range(3) if i != right]
        out.append({
            "label": r["label"], "paper_right": paper[right], "sim_right": sim[right],
            "distance": abs(sim[right] - paper[right]),
            "paper_confusion": _FAMILIES[max(wrong, key=lambda i: paper[i])],
            "sim_confusion": _FAMILIES[max(wrong, key=lambda i: sim[i])],
        })
    d = [o["distance"] for o in out]
    return {"propellers": out, "mean_distance": float(np.mean(d)) if d else None, "max_distance": float(np.max(d)) if d else None}


#: The paper's split of its samples (train, validation, test); the validation share is unused here.
PAPER_SPLIT = (0.4, 0.3, 0.3)


def paper_protocol(duration: float, out: dict) -> None:
    """Section 9 of the module doc: per-propeller type shares under the paper's random window split."""
    t = time.perf_counter()
    flights = campaign("paper", rotors="1", duration=duration, seed=0, extra_healthy=0)
    vehicle = check_vehicles(flights)
    out["paper_protocol"] = {}
    for key, preset in (("paper", "paper"), ("default", "default")):
        c = Cascade(FeatureConfig(), preset)
        ds = build_dataset(flights, c.feature_config, c.augment)
        u = np.random.default_rng(0).random(len(ds))
        test = u >= 1.0 - PAPER_SPLIT[2]
        c.fit_dataset(ds.subset(np.flatnonzero(u < PAPER_SPLIT[0])), vehicle)
        family = c.predict_dataset(ds).family  # histories run over every window, as in a flight
        rows = []
        for i, f in enumerate(flights):
            sel = (ds.flight == i) & (ds.copy == 0) & test
            counts = np.bincount(family[sel], minlength=len(_FAMILIES)) / max(int(sel.sum()), 1)
            rows.append({"label": str(f.label), "fractions": dict(zip(_FAMILIES, counts.tolist(), strict=True))})
        a = against_paper(rows)
        out["paper_protocol"][key] = {"preset": preset, "windows": len(ds), "test_windows": int(test.sum()),
                                      "flights": len(flights), **a}
        print(f"[paper protocol, {preset} preset] {len(flights)} rotor-1 flights of {duration:g} s, {len(ds)} windows "
              f"(augmented), {int(test.sum())} test: against the paper's table mean {a['mean_distance']:.1f} points, "
              f"largest {a['max_distance']:.1f} (targets <= 6 and <= 20); {time.perf_counter() - t:.0f} s", flush=True)
        for o in a["propellers"]:
            print(f"    {o['label']:24s} paper {o['paper_right']:5.1f} %  simulated {o['sim_right']:5.1f} %  "
                  f"confusion paper {o['paper_confusion']}, simulated {o['sim_confusion']}", flush=True)


def per_propeller(rep: dict) -> list[dict]:
    """The first 18 flights (rotor 1): each propeller's type fractions and mean estimates."""
    rows = []
    for r in rep["type"]["per_flight"][:18]:
        e = next((p for p in rep["estimate"]["per_flight"] if p["flight"] == r["flight"]), None)
        rows.append({"label": r["label"], "fractions": r["fractions"],
                     "mean_sum": None if e is None else e["mean_sum"], "mean_diff": None if e is None else e["mean_diff"]})
    return rows


def simulated(duration: float, out: dict, skip_reference: bool, test_seed: int) -> list:
    t = time.perf_counter()
    train = campaign("paper", rotors="all", duration=duration, seed=0, extra_healthy=0)
    test = campaign("paper", rotors="all", duration=duration, seed=test_seed, extra_healthy=0)
    new_airframe = campaign("paper", rotors="all", duration=duration, seed=test_seed, airframe=1, extra_healthy=0)
    healthy_other = simulate("f450", "none", duration=duration, seed=777_000 + test_seed, airframe=1)
    print(f"simulated 3 x {len(train)} flights (test seed {test_seed}) in {time.perf_counter() - t:.0f} s", flush=True)
    out["simulated"] = {}
    for key, cfg, preset, what in MODELS:
        if key == "reference" and skip_reference:
            continue
        t = time.perf_counter()
        c = Cascade(cfg, preset).fit(train)
        res = {"what": what, "fit_s": time.perf_counter() - t, **summary(rep := evaluate(c, test))}
        res["other_airframe"] = summary(evaluate(c, new_airframe))
        if c.uses_trim_history:
            res["other_airframe_calibrated"] = summary(evaluate(copy.deepcopy(c).calibrate([healthy_other]), new_airframe))
        if key == "default":
            res["per_propeller"] = per_propeller(rep)
            res["against_paper"] = against_paper(res["per_propeller"])
            a = res["against_paper"]
            print(f"    against the paper's per-flight table: mean {a['mean_distance']:.1f} points, largest "
                  f"{a['max_distance']:.1f} (targets <= 6 and <= 20)", flush=True)
            t = time.perf_counter()
            res["logo_20_20"] = leave_one_group_out(c, train + test, "symmetric:20-20")
            res["logo_20_20"]["seconds"] = time.perf_counter() - t
        if key == "cross" and ULOG.is_file():
            res["real_ulog_rotor_probs"] = c.predict(read_log(ULOG)).rotor_probs.mean(axis=0).tolist()
        out["simulated"][key] = res
        print(f"[{what}] fit {res['fit_s']:.0f} s; {headline(res)}", flush=True)
        print(f"    other airframe: {headline(res['other_airframe'])}", flush=True)
        if "other_airframe_calibrated" in res:
            print(f"    other airframe, calibrated: {headline(res['other_airframe_calibrated'])}", flush=True)
        if "logo_20_20" in res:
            g = res["logo_20_20"]
            print(f"    LOGO symmetric 20-20: tips {g['d1']:.2f} / {g['d2']:.2f} mm, errors {g['error_d1']:+.2f} / "
                  f"{g['error_d2']:+.2f} mm", flush=True)
        if "real_ulog_rotor_probs" in res:
            print("    real F450 ULog (rotor 1 damaged): mean rotor probabilities "
                  + ", ".join(f"M{i + 1} {v:.2f}" for i, v in enumerate(res["real_ulog_rotor_probs"])), flush=True)
    return train


def readme_path(duration: float, out: dict, test_seed: int) -> None:
    """The campaign ``propwatch simulate --campaign paper --rotors all`` writes (with its extra
    healthy flights), ``propwatch train``, then every healthy flight of a campaign of another seed
    through the replay's decision layer."""
    train = campaign("paper", rotors="all", duration=duration, seed=0)
    test = campaign("paper", rotors="all", duration=duration, seed=test_seed)
    c = Cascade().fit(train)
    res = summary(evaluate(c, test))
    healthy = [f for f in test if not f.label.damaged]
    res["healthy_flights"] = len(healthy)
    res["healthy_declared"] = sum(analyse_flight(f, c).verdict != "healthy" for f in healthy)
    res["training_healthy_flights"] = sum(not f.label.damaged for f in train)
    out["readme_path"] = res
    print(f"[README path: {res['training_healthy_flights']} healthy training flights] {headline(res)}; "
          f"{res['healthy_declared']} of {res['healthy_flights']} healthy test flights not called healthy", flush=True)


#: Other vehicles, log rates and signals: (key, simulated vehicle, log rate in Hz, signals, cross
#: block, extra healthy flights: 0 for the paper's campaign, EXTRA_HEALTHY for the one
#: ``propwatch simulate --campaign paper`` writes).
_ALL = ("acc", "gyro", "torque", "thrust")
RATES = (
    ("hexa_180", "hexa", 180.0, _ALL, False, 0),
    ("hexa_180_cross", "hexa", 180.0, _ALL, True, 0),
    ("hexa_180_cross_healthy", "hexa", 180.0, _ALL, True, EXTRA_HEALTHY),
    ("f450_100", "f450", 100.0, _ALL, False, 0),
    ("f450_100_partial", "f450", 100.0, ("gyro", "acc_z", "torque", "thrust"), False, 0),
    ("f450_1000", "f450", 1000.0, _ALL, False, 0),
)
#: Longest flight of the rate campaigns (they are many: the hexa's has 103 flights).
RATES_DURATION = 60.0


def other_rates(duration: float, out: dict, test_seed: int) -> None:
    """Campaigns of other vehicles and log rates, trained at their flights' rate (``train --rate
    auto``) on seed 0 and tested on the test seed, default preset (with and without the cross
    block for the hexa, and with the CLI campaign's extra healthy flights)."""
    out["rates"] = {}
    flights: dict[tuple[str, float, int], tuple[list, list]] = {}
    for key, vehicle, rate, signals, cross, extra in RATES:
        t = time.perf_counter()
        if (vehicle, rate, extra) not in flights:
            flights[(vehicle, rate, extra)] = tuple(  # type: ignore[assignment]
                campaign("paper", rotors="all", vehicle=vehicle, duration=duration, seed=s, extra_healthy=extra, log_rate=rate)
                for s in (0, test_seed)
            )
        train, test = flights[(vehicle, rate, extra)]
        cfg = FeatureConfig.at_rate(slowest_rate(train, FeatureConfig(signals=signals).streams), signals=signals, cross=cross)
        c = Cascade(cfg).fit(train)
        res = {"vehicle": vehicle, "signals": ",".join(cfg.signals), "cross": cross, "log_rate_hz": rate,
               "rate_hz": cfg.fs, "bands": cfg.n_bands, "extra_healthy": extra, "duration_s": duration,
               "features": cfg.n_features,
               "aliased": c.vehicle.aliasing_note(cfg.fs) is not None, "seconds": time.perf_counter() - t,
               **summary(evaluate(c, test))}
        out["rates"][key] = res
        print(f"[{vehicle} logged at {rate:g} Hz, {res['signals']}{', cross block' if cross else ''}"
              f"{f', {extra} extra healthy flights' if extra else ''}: model at {cfg.fs:g} Hz, {cfg.n_bands} bands] "
              f"{headline(res)}", flush=True)


def symmetry_vs_rotation(duration: float, out: dict, pairs: int = 3) -> None:
    """Mean over seeds of the distance between a rotor-2 flight and each augmented copy of the
    rotor-1 flight of the same seed and airframe with the same damage (feature means,
    standardised by the rotor-2 windows' spread; band energies alone; the cross block). Same
    seed: the two flights differ only in the damaged rotor. The copies keep the airframe's trim,
    taken from a healthy flight of it, as the cascade's are."""
    cfg = FeatureConfig(cross=True)
    n_bands, n_cross = cfg.n_bands * len(cfg.channels), cfg.n_bands * len(cfg.cross_pairs)
    paper = np.r_[np.arange(n_bands), np.arange(n_bands + n_cross, cfg.n_features)]  # all but the cross block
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
            d = f_full[:, paper].mean(axis=0) - target.mean(axis=0)
            dc = cfg.correlations(f_full).mean(axis=0) - cfg.correlations(full).mean(axis=0)
            acc.setdefault(method, []).append(float(np.linalg.norm(d / scale)))
            acc.setdefault(f"{method}_bands", []).append(float(np.linalg.norm(d[:210])))
            acc.setdefault(f"{method}_cross", []).append(float(np.linalg.norm(dc)))
            acc.setdefault(f"{method}_torque_yaw_mean", []).append(float(f_full[:, paper][:, -4].mean()))
    res = {k: float(np.mean(v)) for k, v in acc.items()}
    out["symmetry_vs_rotation"] = res
    print(f"symmetry vs rotation ({pairs} seeds): all features standardised {res['symmetry']:.2f} / {res['rotation']:.2f}, "
          f"band energies {res['symmetry_bands']:.4f} / {res['rotation_bands']:.4f}, cross block "
          f"{res['symmetry_cross']:.2f} / {res['rotation_cross']:.2f}; mean yaw command rotor-2 flights "
          f"{res['rotor2_torque_yaw_mean']:+.4f}, copies {res['symmetry_torque_yaw_mean']:+.4f} / "
          f"{res['rotation_torque_yaw_mean']:+.4f}", flush=True)


#: Input blocks of the flight-against-flight test, by what they hold.
SEPARATION_BLOCKS = {"all": ("log_bands", "log_torque_spread", "torque_means"), "vibration": ("log_bands",),
                     "trim": ("torque_means",)}


def _separation(cfg: FeatureConfig, a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """How well two flights' windows are told apart, per input group: a shrunk linear
    discriminant fitted on the first half of each flight's windows and scored (balanced accuracy)
    on the second half, less the windows that overlap the first half's."""
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

    gap = cfg.window // cfg.stride
    res = {}
    for what, blocks in SEPARATION_BLOCKS.items():
        xa, xb = (StageInputs(cfg, f).stack(tuple(k for k in blocks if available(k, cfg, False))) for f in (a, b))
        if xa.shape[1] == 0:
            continue
        ha, hb = xa.shape[0] // 2, xb.shape[0] // 2
        lda = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")
        lda.fit(np.vstack([xa[:ha], xb[:hb]]), np.r_[np.zeros(ha), np.ones(hb)])
        res[what] = float((np.mean(lda.predict(xa[ha + gap:]) == 0) + np.mean(lda.predict(xb[hb + gap:]) == 1)) / 2)
    return res


def healthy_seeds(duration: float, out: dict, seeds: int = 4) -> None:
    """Are simulated healthy flights of one airframe more unlike each other than real flights of
    one vehicle are? Each flight against the first healthy flight: simulated healthy flights of
    other seeds and the smallest cuts (the campaign's flights of those propellers), and the real
    CrazyPAD E8 healthy recordings (one session and another) and its smallest cut."""
    res: dict = {"sim": [], "real": []}
    out["healthy_seeds"] = res

    def spec(seed: int, label: str) -> FlightSpec:  # the campaign's flight of that propeller
        return next(s for s in campaign_specs("paper", "1", 4, seed, extra_healthy=0) if str(s.label) == label)

    runs = [(f"healthy, seed {s}", spec(s, "none")) for s in range(seeds)]
    runs += [(f"{lab}, seed 1", spec(1, lab)) for lab in ("symmetric:5:5@1", "asymmetric:0:5@1")]
    flights = simulate_batch("f450", [r[1] for r in runs], duration)
    cfg = FeatureConfig()
    feats = [cfg.flight_features(f)[1] for f in flights]
    for (what, _), f in zip(runs[1:], feats[1:]):
        res["sim"].append({"flight": what, **_separation(cfg, feats[0], f)})
    cp = DATA / "crazypad" / "controller_data"
    if cp.is_dir():
        names = ["normal_flight/E8_log01", "normal_flight/E8_log03", "normal_flight/E8_log04",
                 "cut_propeller_M3_0.5mm_46.5mm/E8_log01", "cut_propeller_M3_1mm_0.5mm_45.5mm/E8_log00"]
        ref = read_log(cp / "normal_flight" / "E8_log00")
        signals = ("gyro", "acc_z", "torque", "thrust")
        ccfg = FeatureConfig.at_rate(slowest_rate([ref], FeatureConfig(signals=signals).streams), signals=signals)
        f0 = ccfg.flight_features(ref)[1]
        for n in names:
            res["real"].append({"flight": n, **_separation(ccfg, f0, ccfg.flight_features(read_log(cp / n))[1])})
    for side, rows in res.items():
        for r in rows:
            print(f"[{side}] {r['flight']} against the first healthy flight: windows told apart "
                  + ", ".join(f"{k} {_p(r[k])}" for k in SEPARATION_BLOCKS if k in r), flush=True)


def real_logs(out: dict) -> None:
    csv = DATA / "csv"
    flights = [
        read_log(csv / "carbonquad_M1_Hnominal_1000g_inertial.csv", label="none"),
        read_log(csv / "carbonquad_M1_Hasymm164_1000g_inertial.csv", label="asymmetric:severity=164code@1"),
    ]
    first, last = time_split(flights, 0.6)
    out["real_csv"] = {}
    for cross in (False, True):
        c = Cascade(FeatureConfig(signals=("acc", "gyro"), cross=cross)).fit(first)
        rep = evaluate(c, last)
        fr = [r["fractions"] for r in rep["type"]["per_flight"]]
        res = {"type_accuracy": rep["type"]["accuracy"], "healthy_right": fr[0]["none"], "damaged_right": fr[1]["sym_asym"]}
        out["real_csv"]["cross" if cross else "plain"] = res
        print(f"real carbon-quad CSVs (acc+gyro{', cross block' if cross else ''}, last 40 %): "
              f"{100 * res['type_accuracy']:.2f} % (healthy flight {100 * res['healthy_right']:.1f} % none, "
              f"damaged flight {100 * res['damaged_right']:.1f} % damaged)", flush=True)
    from propwatch.models.default import train_default

    t = time.perf_counter()
    model = train_default()
    row = analyse_flight(read_log(ULOG), model)
    out["default_model"] = {
        "fit_s": time.perf_counter() - t, "verdict": row.verdict, "rotor": row.rotor, "family": row.family,
        "cut_sum_mm": row.cut_sum_mm, "cut_sum_std": row.cut_sum_std, "cut_diff_mm": row.cut_diff_mm,
        "cut_diff_std": row.cut_diff_std, "first_detected_s": row.first_detected_s,
    }
    print(f"built-in model on the real F450 ULog (truth asymmetric 0/15 mm, rotor 1): {row.verdict}, rotor {row.rotor}, "
          f"{row.family}, cut sum {row.cut_sum_mm:.1f} mm (std {row.cut_sum_std:.1f}), difference {row.cut_diff_mm:.1f} mm "
          f"(std {row.cut_diff_std:.1f}), first detected at {row.first_detected_s:.1f} s", flush=True)


def crazypad(out: dict) -> None:
    """The shared CrazyPAD flights (Crazyflie 2.1, airframe E8, cuts on M3): trained on recordings
    ``E8_log00`` and ``E8_log01`` of each condition, tested on the others, at the logs' rate on the
    axes they have; the tape flights are not cuts and are reported apart."""
    files = find_logs(DATA / "crazypad" / "controller_data")
    train = [read_log(f) for f in files if f.name in ("E8_log00", "E8_log01")]
    test = [read_log(f) for f in files if f.name not in ("E8_log00", "E8_log01")]
    signals = ("gyro", "acc_z", "torque", "thrust")
    labelled = [f for f in train if f.label is not None]
    cfg = FeatureConfig.at_rate(slowest_rate(labelled, FeatureConfig(signals=signals).streams), signals=signals)
    t = time.perf_counter()
    rep = evaluate(Cascade(cfg).fit(labelled), test)
    flights = rep["type"]["per_flight"]
    healthy = [r["fractions"]["none"] for r in flights if r["true"] == "none"]
    damaged = [1 - r["fractions"]["none"] for r in flights if r["true"] != "none"]
    res = {
        "train_flights": len(labelled), "test_flights": len(flights), "rate_hz": cfg.fs, "bands": cfg.n_bands,
        "type_accuracy": rep["type"]["accuracy"], "mae_sum_mm": rep["estimate"]["mae_sum_mm"],
        "healthy_flights_right": healthy, "damaged_flights_detected": damaged,
        "damaged_flights_mostly_detected": sum(d > 0.5 for d in damaged), "healthy_flights_mostly_right": sum(h > 0.5 for h in healthy),
        "tape_damaged": [1 - u["fractions"]["none"] for u in rep["unscored"]], "seconds": time.perf_counter() - t,
    }
    out["crazypad"] = res
    print(f"[CrazyPAD E8, {res['train_flights']} training / {res['test_flights']} test flights, {cfg.fs:g} Hz, "
          f"{','.join(cfg.signals)}] type {100 * res['type_accuracy']:.1f} % of windows; damaged flights called damaged "
          f"on most windows {res['damaged_flights_mostly_detected']} of {len(damaged)}; healthy flights right on most "
          f"windows {res['healthy_flights_mostly_right']} of {len(healthy)} ({', '.join(f'{100 * h:.0f} %' for h in healthy)}); "
          f"cut sum MAE {res['mae_sum_mm']:.2f} mm; tape flights called damaged on "
          f"{', '.join(f'{100 * x:.0f} %' for x in res['tape_damaged'])} of windows", flush=True)


def _detection(rep: dict) -> dict:
    d = rep["detection"]
    return {k: d[k] for k in ("windows_balanced", "windows_healthy_right", "windows_damaged_right", "flights_balanced",
                              "flights_healthy_right", "flights_damaged_right", "healthy_flights_declared_damaged")}


def _say(what: str, d: dict) -> None:
    print(f"[{what}] healthy against damaged, balanced: {_p(d['windows_balanced'])} of windows (healthy "
          f"{_p(d['windows_healthy_right'])}, damaged {_p(d['windows_damaged_right'])}), {_p(d['flights_balanced'])} of "
          f"flights; healthy flights declared damaged: {d['healthy_flights_declared_damaged']}", flush=True)


def _healthy_splits(flights: list[Flight], healthy: list[Flight], k: int, cfg: FeatureConfig, first: dict) -> dict:
    """A healthy-only model for every choice of ``k`` of the ``healthy`` recordings, each tested on
    the other flights (tape flights unscored): how much the figure depends on which recordings a
    user happens to train on; and each healthy recording's mean roll command in the air (its trim).
    ``first``: the evaluation of the first choice (the first ``k`` recordings), already run."""
    splits: dict = {"train": [], "flights_balanced": [], "windows_balanced": [], "healthy_declared": []}
    for chosen in itertools.combinations(range(len(healthy)), k):
        train = [healthy[i] for i in chosen]
        rep = first if chosen == tuple(range(k)) else evaluate(
            Cascade(cfg).fit(train), [f for f in flights if all(f is not t for t in train)])
        d = _detection(rep)
        splits["train"].append([Path(healthy[i].source.path).name for i in chosen])
        splits["flights_balanced"].append(d["flights_balanced"])
        splits["windows_balanced"].append(d["windows_balanced"])
        splits["healthy_declared"].append(d["healthy_flights_declared_damaged"])
    splits["roll_trim"] = [float(np.mean(h.torque.values[h.thrust.values[:, 0] > np.median(h.thrust.values[:, 0]), 0]))
                           for h in healthy]
    return splits


def _verdicts(model: Cascade, flights: list[Flight]) -> list[dict]:
    rows = []
    for f in flights:
        r = analyse_flight(f, model)
        rows.append({"flight": f.source.path or str(f.label), "verdict": r.verdict, "damaged_fraction": r.damaged_fraction,
                     "change": r.change, "family": r.family, "rotor": r.rotor})
    return rows


def novelty(duration: float, out: dict, test_seed: int) -> None:
    """Healthy-only models and models carried to another vehicle (``propwatch calibrate``), on the
    real carbon-quad CSVs and CrazyPAD flights and on simulated vehicles; what they say about a
    payload, a moved centre of mass and tape on a propeller."""
    res: dict = {}
    out["novelty"] = res
    imu = FeatureConfig(signals=("acc", "gyro"))
    csv = DATA / "csv"
    carbon = None
    if csv.is_dir():
        carbon = [read_log(csv / "carbonquad_M1_Hnominal_1000g_inertial.csv", label="none"),
                  read_log(csv / "carbonquad_M1_Hasymm164_1000g_inertial.csv", label="asymmetric:severity=164code@1")]
        first, last = time_split(carbon, 0.6)
        m = Cascade(imu).fit([first[0]])
        res["carbon_healthy_only"] = _detection(evaluate(m, [last[0], carbon[1]]))
        _say("real carbon quad, healthy-only on the first 60 % of the healthy flight; the rest and the asymmetric flight",
             res["carbon_healthy_only"])
    if (DATA / "crazypad").is_dir():
        files = find_logs(DATA / "crazypad" / "controller_data")
        flights = [read_log(f) for f in files]
        healthy = [f for f, p in zip(flights, files) if p.parent.name == "normal_flight"]
        train = healthy[: len(healthy) // 2]
        test = [f for f in flights if all(f is not t for t in train)]
        signals = ("gyro", "acc_z", "torque", "thrust")
        cfg = FeatureConfig.at_rate(slowest_rate(train, FeatureConfig(signals=signals).streams), signals=signals)
        m = Cascade(cfg).fit(train)
        rep = evaluate(m, test)
        res["crazypad_healthy_only"] = {**_detection(rep), "train_flights": len(train),
                                        "tape": [1 - u["fractions"]["none"] for u in rep["unscored"]],
                                        "tape_verdicts": [r["verdict"] for r in _verdicts(m, [f for f in test if f.label is None])]}
        _say(f"CrazyPAD E8, healthy-only on {len(train)} of {len(healthy)} healthy recordings; the others and every cut",
             res["crazypad_healthy_only"])
        res["crazypad_splits"] = _healthy_splits(flights, healthy, len(train), cfg, first=rep)
        sp = res["crazypad_splits"]
        print(f"    every choice of {len(train)} training recordings ({len(sp['flights_balanced'])}): per flight balanced "
              f"median {_p(float(np.median(sp['flights_balanced'])))} (range {_p(min(sp['flights_balanced']))} to "
              f"{_p(max(sp['flights_balanced']))}); healthy recordings' mean roll command "
              + ", ".join(f"{v:+.3f}" for v in sp["roll_trim"]), flush=True)
        print(f"    tape on M3: damaged windows {', '.join(_p(x) for x in res['crazypad_healthy_only']['tape'])}; verdicts "
              f"{', '.join(res['crazypad_healthy_only']['tape_verdicts'])}", flush=True)
    t = time.perf_counter()
    f450 = campaign("paper", rotors="all", duration=duration, seed=0, extra_healthy=2)
    quad = campaign("paper", rotors="1", vehicle="carbon-quad", duration=duration, seed=test_seed, extra_healthy=2)
    quad_cal = simulate("carbon-quad", "none", duration=duration, seed=555_000 + test_seed)
    hexa_cal = simulate("hexa", "none", duration=duration, seed=555_000 + test_seed)
    print(f"simulated the F450 and carbon-quad campaigns in {time.perf_counter() - t:.0f} s", flush=True)
    res["transfer"] = {}
    for key, cfg in (("imu", imu), ("all", FeatureConfig())):
        t = time.perf_counter()
        model = Cascade(cfg).fit(f450)
        row: dict = {"fit_s": time.perf_counter() - t, "uncalibrated": _detection(evaluate(model, quad))}
        cal = copy.deepcopy(model).calibrate([quad_cal])
        row["calibration"] = {k: cal.summary_["calibration"][k] for k in ("rotor_hz", "trained_rotor_hz", "band_ratio", "rate_hz")}
        row["calibrated"] = _detection(evaluate(cal, quad + [quad_cal]))
        try:
            copy.deepcopy(model).calibrate([hexa_cal])
            row["hexa"] = "calibrated"
        except Exception as exc:  # noqa: BLE001 - the refusal is the result
            row["hexa"] = str(exc)
        if carbon is not None and key == "imu":
            real = copy.deepcopy(model).calibrate([first[0]])
            row["real_carbon"] = _detection(evaluate(real, [last[0], carbon[1]]))
            row["real_carbon_uncalibrated"] = _detection(evaluate(model, [last[0], carbon[1]]))
            row["real_calibration"] = {k: real.summary_["calibration"][k] for k in ("rotor_hz", "trained_rotor_hz", "band_ratio", "rate_hz")}
        if key == "all":
            loads = [simulate("f450", "none", duration=duration, seed=556_000 + i, payload_kg=p, com_offset_m=o)
                     for i, (p, o) in enumerate(((0.5, (0.0, 0.0)), (0.0, (0.03, 0.0)), (0.0, (0.0, 0.03))))]
            only = Cascade(cfg).fit([f for f in f450 if not f.label.damaged])
            row["loads"] = {"cascade": _verdicts(model, loads), "healthy_only": _verdicts(only, loads)}
        res["transfer"][key] = row
        c = row["calibration"]
        print(f"[F450 model, {','.join(cfg.signals)}] fit {row['fit_s']:.0f} s; carbon-quad rotor {c['rotor_hz']['hz']:.1f} Hz "
              f"({c['rotor_hz']['how']}) against {c['trained_rotor_hz']['hz']:.1f} Hz: bands x {c['band_ratio']:.3f} at "
              f"{c['rate_hz']:g} Hz", flush=True)
        _say("    simulated carbon quad, uncalibrated", row["uncalibrated"])
        _say("    simulated carbon quad, calibrated on one healthy flight", row["calibrated"])
        print(f"    simulated hexa: {row['hexa']}", flush=True)
        if "real_carbon" in row:
            _say("    real carbon quad, uncalibrated", row["real_carbon_uncalibrated"])
            _say("    real carbon quad, calibrated on the first 60 % of the healthy flight", row["real_carbon"])
        if "loads" in row:
            for who, rows in row["loads"].items():
                print(f"    {who} on a 0.5 kg payload, CoM 3 cm forward, 3 cm right: "
                      + "; ".join(f"{r['verdict']} ({_p(r['damaged_fraction'])} damaged windows"
                                  f"{', ' + r['change'] if r['change'] else ''})" for r in rows), flush=True)


# ---- docs/results.md ------------------------------------------------------------------------------
def _stamp(args: argparse.Namespace, seconds: float) -> str:
    return results_md.stamp(
        f"training seed 0, test seed {args.test_seed}, {args.duration:g} s flights, {seconds / 60:.0f} min in all"
    )


def _p(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f} %"


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f} mm"


#: The keys of ``out`` each part (``--only``) fills.
PARTS = {
    "real": ("real_csv", "default_model"), "crazypad": ("crazypad",), "symmetry": ("symmetry_vs_rotation",),
    "sim": ("simulated",), "readme": ("readme_path",), "rates": ("rates",), "novelty": ("novelty",),
    "paper": ("paper_protocol",), "seeds": ("healthy_seeds",),
}


def write_results(out: dict, path: Path, stamp: str, only: str | None) -> None:
    """Write each part's results as section ``check_models_PART`` of ``path``: a full run
    replaces every part's section, a partial run its own."""
    for part, keys in PARTS.items():
        if only in (None, part) and any(k in out for k in keys):
            _write_part({k: out[k] for k in keys if k in out}, path, stamp, part)


def _write_part(out: dict, path: Path, stamp: str, part: str) -> None:
    lines = [f"## Detection (check_models.py --only {part})", "", stamp, ""]
    sim = out.get("simulated")
    if sim:
        lines += [
            "### Simulated F450 paper campaign", "",
            "Trained on the paper's 18 propellers flown on every rotor (seed 0), evaluated on the campaign of the",
            "test seed, same airframe. Type: share of windows given the right damage family; rotor: share of",
            "damaged windows given the right rotor (and of flights, by their mean rotor probabilities); cut sum:",
            "mean absolute error over the windows typed right; healthy: share of the healthy flight's windows",
            "called healthy (the campaign has one healthy training flight).", "",
            "| model | type | type, cuts ≥ 10 mm | rotor (windows / flights) | cut sum | cut diff | healthy | fit |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in sim.values():
            lines.append(
                f"| {r['what']} | {_p(r['type_accuracy'])} | {_p(r['type_accuracy_cuts_ge_10mm'])} | "
                f"{_p(r['rotor_accuracy'])} / {_p(r['rotor_flight_accuracy'])} | {_mm(r['mae_sum_mm'])} | "
                f"{_mm(r['mae_diff_mm'])} | {_p(r['healthy_right'])} | {r['fit_s']:.0f} s |"
            )
        if "default" in sim and "reference" in sim:
            d = sim["default"]["type_accuracy"] - sim["reference"]["type_accuracy"]
            lines += ["", f"Fast minus reference extractor, type accuracy: {100 * d:+.2f} percentage points."]
        lines += [
            "", "#### Another airframe", "",
            "The same models on the campaign of another simulated airframe (its own centre of mass, motor tilt",
            "and tolerances), as trained and calibrated (`propwatch calibrate`) on one healthy flight of it.", "",
            "| model | | type, cuts ≥ 10 mm | rotor | cut sum | healthy |", "|---|---|---|---|---|---|",
        ]
        for r in sim.values():
            for tag, key in (("as trained", "other_airframe"), ("calibrated", "other_airframe_calibrated")):
                if key in r:
                    o = r[key]
                    lines.append(f"| {r['what']} | {tag} | {_p(o['type_accuracy_cuts_ge_10mm'])} | {_p(o['rotor_accuracy'])} "
                                 f"| {_mm(o['mae_sum_mm'])} | {_p(o['healthy_right'])} |")
        if "default" in sim:
            d = sim["default"]
            lines += ["", "#### Per propeller (default preset, rotor 1)", "",
                      "| propeller | none | sym/asym | longitudinal | mean cut sum | mean cut diff |", "|---|---|---|---|---|---|"]
            for r in d["per_propeller"]:
                fr = r["fractions"]
                lines.append(f"| {r['label']} | {_p(fr['none'])} | {_p(fr['sym_asym'])} | {_p(fr['longitudinal'])} | "
                             f"{_mm(r['mean_sum'])} | {_mm(r['mean_diff'])} |")
            if "against_paper" in d:
                a = d["against_paper"]
                lines += ["", "#### Against the paper's per-flight table", "",
                          "Share of each propeller's windows given its right type, simulated (rotor 1 of the test campaign) "
                          "beside the paper's real flights, and the most frequent wrong type of each "
                          f"(mean distance {a['mean_distance']:.1f} points, largest {a['max_distance']:.1f}; targets ≤ 6 and ≤ 20):",
                          "", "| propeller | paper | simulated | distance | paper's confusion | simulated confusion |",
                          "|---|---|---|---|---|---|"]
                for o in a["propellers"]:
                    lines.append(f"| {o['label']} | {o['paper_right']:.1f} % | {o['sim_right']:.1f} % | {o['distance']:.1f} | "
                                 f"{o['paper_confusion']} | {o['sim_confusion']} |")
            g = d["logo_20_20"]
            lines += ["", "#### Leave one group out", "",
                      f"Trained without the symmetric 20-20 mm propeller, its flights estimate tips of {g['d1']:.2f} / "
                      f"{g['d2']:.2f} mm (errors {g['error_d1']:+.2f} / {g['error_d2']:+.2f} mm)."]
        if "cross" in sim and "real_ulog_rotor_probs" in sim["cross"]:
            probs = ", ".join(f"M{i + 1} {v:.2f}" for i, v in enumerate(sim["cross"]["real_ulog_rotor_probs"]))
            lines += ["", f"The cross model, trained on simulated flights only, on the real F450 ULog (rotor 1 damaged): "
                          f"mean rotor probabilities {probs}."]
    if "readme_path" in out:
        r = out["readme_path"]
        lines += [
            "", "### The README's path", "",
            f"`propwatch simulate --campaign paper --rotors all` ({r['training_healthy_flights']} healthy flights) and "
            f"`propwatch train` (default preset), evaluated on the same campaign of the test seed: type "
            f"{_p(r['type_accuracy'])} ({_p(r['type_accuracy_cuts_ge_10mm'])} on cuts ≥ 10 mm), rotor "
            f"{_p(r['rotor_accuracy'])}, cut sum {_mm(r['mae_sum_mm'])}, healthy windows {_p(r['healthy_right'])}; "
            f"{r['healthy_declared']} of {r['healthy_flights']} healthy test flights not called healthy by the replay's "
            "decision layer.",
        ]
    if "rates" in out:
        rates_s = next(iter(out["rates"].values()))["duration_s"]
        lines += [
            "", "### Other vehicles and log rates", "",
            f"Campaigns of the paper's 18 propellers flown on every rotor, {rates_s:g} s flights logged at "
            "another rate, trained at the flights' own rate (`train --rate auto`) on seed 0 and tested on the test "
            f"seed (default preset, the signals listed; `train` gives the hexa the cross block, the row without it is "
            "`--no-cross`). Healthy flights: the paper's one, or with the {EXTRA_HEALTHY} "
            "more of the campaign `propwatch simulate --campaign paper` writes (a model that knows more healthy "
            "flights calls more of the smallest cuts healthy). Rotor: windows and, in brackets, flights. Where the "
            "1/rev lies above the log's Nyquist frequency, the rotor lines are seen aliased; where the log is faster "
            "than the model, the IMU is low-passed before resampling. The model's rate is the slowest stream's: the simulator logs commands at 333 Hz (as PX4 logs its setpoints at about 300 Hz), so the "
            "1 kHz campaign gets a 333 Hz model.", "",
            "| vehicle | log rate | signals | healthy flights | model rate | bands | 1/rev aliased | type | type, cuts ≥ 10 mm | rotor | cut sum | healthy windows |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in out["rates"].values():
            signals = r["signals"] + (", cross block" if r["cross"] else "")
            lines.append(f"| {r['vehicle']} | {r['log_rate_hz']:g} Hz | {signals} | {1 + r['extra_healthy']} | "
                         f"{r['rate_hz']:g} Hz | {r['bands']} | {'yes' if r['aliased'] else 'no'} | "
                         f"{_p(r['type_accuracy'])} | {_p(r['type_accuracy_cuts_ge_10mm'])} | {_p(r['rotor_accuracy'])} "
                         f"({_p(r['rotor_flight_accuracy'])}) | {_mm(r['mae_sum_mm'])} | {_p(r['healthy_right'])} |")
    if "symmetry_vs_rotation" in out:
        s = out["symmetry_vs_rotation"]
        lines += [
            "", "### Symmetry against rotation augmentation", "",
            "Distance between a rotor-2 flight's mean features and the augmented copy of the same seed's rotor-1",
            "flight (smaller is better):", "",
            "| | symmetry | rotation |", "|---|---|---|",
            f"| all features, standardised | {s['symmetry']:.2f} | {s['rotation']:.2f} |",
            f"| band energies | {s['symmetry_bands']:.4f} | {s['rotation_bands']:.4f} |",
            f"| cross block | {s['symmetry_cross']:.2f} | {s['rotation_cross']:.2f} |",
            f"| mean yaw command (rotor-2 flights {s['rotor2_torque_yaw_mean']:+.4f}) | {s['symmetry_torque_yaw_mean']:+.4f} "
            f"| {s['rotation_torque_yaw_mean']:+.4f} |",
        ]
    if "real_csv" in out:
        lines += ["", "### Real logs", "",
                  "Carbon-quad CSVs (acc and gyro; trained on the first 60 % of each flight, tested on the rest):", ""]
        for tag, r in out["real_csv"].items():
            lines.append(f"- {'with the cross block' if tag == 'cross' else 'default preset'}: {_p(r['type_accuracy'])} of "
                         f"windows right (healthy flight {_p(r['healthy_right'])}, damaged flight {_p(r['damaged_right'])}).")
    if "crazypad" in out:
        c = out["crazypad"]
        lines += ["", "### CrazyPAD (real Crazyflie flights)", "",
                  f"The shared CrazyPAD flights of airframe E8 (cuts of 0.5 to 4 mm on propeller M3): trained on recordings "
                  f"`E8_log00` and `E8_log01` of each condition ({c['train_flights']} flights), tested on the other "
                  f"{c['test_flights']}, at the logs' {c['rate_hz']:g} Hz ({c['bands']} bands) on gyro, acc z, torque and thrust. "
                  f"Type {_p(c['type_accuracy'])} of windows; {c['damaged_flights_mostly_detected']} of "
                  f"{len(c['damaged_flights_detected'])} damaged flights called damaged on most windows; "
                  f"{c['healthy_flights_mostly_right']} of {len(c['healthy_flights_right'])} healthy flights called healthy on most "
                  f"windows ({', '.join(_p(h) for h in c['healthy_flights_right'])}); cut sum MAE {_mm(c['mae_sum_mm'])}. "
                  f"Tape on propeller M3 (not a cut, not scored): called damaged on "
                  f"{', '.join(_p(x) for x in c['tape_damaged'])} of windows. One airframe, one damaged rotor and "
                  f"{len(c['healthy_flights_right'])} healthy test flights: read these as a first real check, not a rate."]
    if "default_model" in out:
        d = out["default_model"]
        lines += ["", f"The built-in model on the real F450 ULog (asymmetric 0/15 mm on rotor 1): {d['verdict']}, rotor "
                      f"{d['rotor']}, {d['family']}, cut sum {d['cut_sum_mm']:.1f} mm (std {d['cut_sum_std']:.1f}), difference "
                      f"{d['cut_diff_mm']:.1f} mm (std {d['cut_diff_std']:.1f}), first detected at {d['first_detected_s']:.1f} s."]
    nov = out.get("novelty")
    if nov:
        def row(what: str, d: dict, target: str) -> str:
            return (f"| {what} | {_p(d['windows_balanced'])} ({_p(d['windows_healthy_right'])} / {_p(d['windows_damaged_right'])}) | "
                    f"{_p(d['flights_balanced'])} | {d['healthy_flights_declared_damaged']} | {target} |")

        lines += [
            "", "### Healthy-only and carried-over models", "",
            "Healthy against damaged, balanced (the mean of the healthy and the damaged windows' rates; in brackets",
            "healthy windows called healthy / damaged windows called damaged), by windows (P(damage) >= 0.5) and by",
            "flights (the replay's verdict). Healthy-only: trained on healthy flights alone (the novelty stage).",
            "Carried over: an F450 model trained on the simulated paper campaign (every rotor, seed 0, 2 extra",
            "healthy flights) and calibrated (`propwatch calibrate`) on one healthy flight of the other vehicle.", "",
            "| model, flights | windows | flights | healthy flights declared damaged | target |", "|---|---|---|---|---|",
        ]
        if "carbon_healthy_only" in nov:
            lines.append(row("healthy-only, real carbon quad (first 60 % of the healthy flight; the rest and the asymmetric flight)",
                             nov["carbon_healthy_only"], "≥ 95 % of windows"))
        if "crazypad_healthy_only" in nov:
            c = nov["crazypad_healthy_only"]
            lines.append(row(f"healthy-only, CrazyPAD E8 ({c['train_flights']} healthy recordings; the other healthy and every cut)",
                             c, "≥ 90 % per flight"))
        for key, r in nov.get("transfer", {}).items():
            sig = "IMU only" if key == "imu" else "all signals"
            lines.append(row(f"F450 ({sig}) on the simulated carbon quad, uncalibrated", r["uncalibrated"], ""))
            lines.append(row(f"F450 ({sig}) on the simulated carbon quad, calibrated", r["calibrated"], "≥ 90 % per flight, 0 healthy declared"))
            if "real_carbon" in r:
                lines.append(row(f"F450 ({sig}) on the real carbon quad, uncalibrated", r["real_carbon_uncalibrated"], ""))
                lines.append(row(f"F450 ({sig}) on the real carbon quad, calibrated on the first 60 % of its healthy flight",
                                 r["real_carbon"], "≥ 90 % of windows"))
        if "crazypad_splits" in nov:
            sp = nov["crazypad_splits"]
            fb = sp["flights_balanced"]
            best = sp["train"][int(np.argmax(fb))]
            lines += ["", (f"The CrazyPAD figure depends on which healthy recordings the model learns: over every choice of "
                           f"{len(sp['train'][0])} of the {len(sp['roll_trim'])} ({len(fb)} choices), per flight balanced median "
                           f"{_p(float(np.median(fb)))}, from {_p(min(fb))} to {_p(max(fb))} (best: {', '.join(best)}); healthy "
                           f"flights declared damaged {min(sp['healthy_declared'])} to {max(sp['healthy_declared'])}. "
                           f"The healthy recordings' mean roll commands in the air "
                           f"({', '.join(f'{v:+.3f}' for v in sp['roll_trim'])}) differ between sessions as much as a "
                           "small cut moves them, and the rotors' 1/rev (about 250 Hz) reaches the 101 Hz log only folded and "
                           "low-passed by the firmware: a "
                           "healthy-only model trained on one session's trim learns that session, and one trained "
                           "across sessions learns a spread that hides the small cuts.")]
        for key, r in nov.get("transfer", {}).items():
            c = r["calibration"]
            lines.append("")
            lines.append(f"Calibrating the F450 model ({'IMU only' if key == 'imu' else 'all signals'}) on the simulated carbon quad: "
                         f"rotor frequency {c['rotor_hz']['hz']:.1f} Hz ({c['rotor_hz']['how']}) against the F450's "
                         f"{c['trained_rotor_hz']['hz']:.1f} Hz, bands scaled by {c['band_ratio']:.3f}, model rate {c['rate_hz']:g} Hz"
                         + (f"; on the real carbon quad {r['real_calibration']['rotor_hz']['hz']:.1f} Hz, bands x "
                            f"{r['real_calibration']['band_ratio']:.3f}" if "real_calibration" in r else "")
                         + f". On a simulated hexa it refuses: \"{r['hexa']}\"")
        loads = nov.get("transfer", {}).get("all", {}).get("loads")
        if loads:
            lines += ["", "#### Not every change is a cut", "",
                      "Healthy simulated F450 flights with a 0.5 kg payload, the centre of mass 3 cm forward, 3 cm right",
                      "(`simulate --payload 0.5`, `--com-offset 0.03,0`, `--com-offset 0,0.03`): what the F450 cascade",
                      "(all signals, uncalibrated) and a healthy-only model of the campaign's healthy F450 flights say.", "",
                      "| flight | cascade | healthy-only |", "|---|---|---|"]
            for what, a, b in zip(("payload 0.5 kg", "CoM 3 cm forward", "CoM 3 cm right"), loads["cascade"], loads["healthy_only"]):
                cell = lambda r: f"{r['verdict']}, {_p(r['damaged_fraction'])} of windows" + (f"; {r['change']}" if r["change"] else "")  # noqa: E731
                lines.append(f"| {what} | {cell(a)} | {cell(b)} |")
            if "crazypad_healthy_only" in nov:
                c = nov["crazypad_healthy_only"]
                lines += ["", (f"CrazyPAD's tape on propeller M3 (debris, not a cut), the healthy-only model: "
                               f"{', '.join(c['tape_verdicts'])} ({', '.join(_p(x) for x in c['tape'])} of windows damaged).")]
    if "paper_protocol" in out:
        lines += ["", "### The paper's protocol: per-propeller table", "",
                  ("The paper's 18 propellers flown on rotor 1 (seed 0) and augmented onto the other rotors, the windows "
                   "split at random 40/30/30 as the paper split its samples, trained on the 40 %; share of each "
                   "propeller's test windows (rotor 1) given its right type beside the paper's real flights, and the most "
                   "frequent wrong type of each. Test windows overlap training windows of the same flight, as the paper's did."), ""]
        for key, r in out["paper_protocol"].items():
            lines += [(f"{r['preset']} preset: mean distance {r['mean_distance']:.1f} points, largest {r['max_distance']:.1f} "
                       f"(targets ≤ 6 and ≤ 20); {r['test_windows']} test windows of {r['windows']}."), ""]
        props = {k: {o["label"]: o for o in r["propellers"]} for k, r in out["paper_protocol"].items()}
        keys = list(props)
        lines += ["| propeller | paper | " + " | ".join(f"{out['paper_protocol'][k]['preset']} preset" for k in keys)
                  + " | paper's confusion | " + " | ".join(f"{out['paper_protocol'][k]['preset']} preset's confusion" for k in keys) + " |",
                  "|---|---|" + "---|" * (2 * len(keys) + 1)]
        for label, o in props[keys[0]].items():
            lines.append(f"| {label} | {o['paper_right']:.1f} % | "
                         + " | ".join(f"{props[k][label]['sim_right']:.1f} %" for k in keys)
                         + f" | {o['paper_confusion']} | " + " | ".join(props[k][label]["sim_confusion"] for k in keys) + " |")
    if "healthy_seeds" in out:
        hs = out["healthy_seeds"]
        lines += ["### Healthy flights of another seed", "",
                  ("Each flight against the first healthy flight of its vehicle: a shrunk linear discriminant fitted on "
                   "the first half of both flights' windows, scored on the second halves (balanced; 50 % cannot tell "
                   "them apart, 100 % always can), on all the novelty stage's inputs, on the band energies alone "
                   "(vibration) and on the mean torque commands alone (trim). Simulated: F450, the campaign's "
                   "healthy flights of other seeds (same airframe) and its smallest cuts. Real: CrazyPAD's E8 "
                   "healthy recordings (`E8_log00` to `E8_log02` one session by their trims, `E8_log03` and "
                   "`E8_log04` another) and two small cuts."), "",
                  "| | flight | all | vibration | trim |", "|---|---|---|---|---|"]
        for side in ("sim", "real"):
            for r in hs[side]:
                lines.append(f"| {'simulated' if side == 'sim' else 'real'} | {r['flight']} | "
                             + " | ".join(_p(r[k]) if k in r else "-" for k in SEPARATION_BLOCKS) + " |")
    results_md.write_section(path, f"check_models_{part}", "\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--test-seed", type=int, default=1, help="seed of the test campaigns (training uses seed 0)")
    ap.add_argument("--skip-reference", action="store_true")
    ap.add_argument("--only", choices=tuple(PARTS))
    ap.add_argument("--json", type=Path)
    ap.add_argument("--write", type=Path, help="write the results as Markdown (docs/results.md)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    out: dict = {}
    if args.only in (None, "real") and DATA.is_dir():
        real_logs(out)
    if args.only in (None, "crazypad") and (DATA / "crazypad").is_dir():
        crazypad(out)
    if args.only in (None, "symmetry"):
        symmetry_vs_rotation(min(args.duration, 60.0), out)
    if args.only in (None, "sim"):
        simulated(args.duration, out, args.skip_reference, args.test_seed)
    if args.only in (None, "readme"):
        readme_path(min(args.duration, 60.0), out, args.test_seed)
    if args.only in (None, "rates"):
        other_rates(min(args.duration, RATES_DURATION), out, args.test_seed)
    if args.only in (None, "novelty"):
        novelty(min(args.duration, 60.0), out, args.test_seed)
    if args.only in (None, "paper"):
        paper_protocol(args.duration, out)
    if args.only in (None, "seeds"):
        healthy_seeds(args.duration, out)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1, default=str))
    if args.write:
        write_results(out, args.write, _stamp(args, time.perf_counter() - t0), args.only)


if __name__ == "__main__":
    main()
