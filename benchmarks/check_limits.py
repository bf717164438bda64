"""Where the missed accuracy targets come from: the cascade against variants that are not the paper's.

Same setup as ``check_models.py`` (train on the seed-0 paper campaign flown on every rotor, test
on seed 1, 120 s flights, fast extractor, the paper's features). Each line changes one thing:

1. Damage type on flights with no damage or cuts of 10 mm or more (target 95 %):
   - the cascade's stage (linear SVM on K-means-balanced windows, with |roll/pitch trim|, the
     logs of the band energies, torque moments and trims, and the trim history);
   - the same without the trim history (the ``portable`` preset);
   - the same without the logs either (``NO_LOGS``: the paper's features and |roll/pitch trim|);
   - the paper's cascade (the ``paper`` preset: 222 features only, one MLP a family);
   - a nonlinear classifier (scikit-learn's HistGradientBoosting) on the same balanced windows
     of the paper's features: how much a better classifier could get out of them;
   - the linear stage trained with 4 and 12 extra healthy flights of other seeds: the campaign
     has one healthy flight, so its healthy class is narrow (the default model adds 12).
2. Cut sum (target MAE 3 mm over windows typed right): the per-window error against the error of
   each flight's mean estimate (how much is window noise), for the cascade (log band energies,
   three MLPs averaged, trim history), the same with one MLP of seed 0, 1 and 2 (the
   training-seed spread), without the trim history, and the paper's cascade, each on the
   windows the seed-0 cascade typed right.
Takes about 13 minutes on 2 cores.
Usage: .venv/bin/python benchmarks/check_limits.py [--duration 120]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from propwatch.labels import FAMILIES
from propwatch.models.balance import kmeans_balance
from propwatch.models.cascade import Cascade
from propwatch.models.dataset import Dataset, build_dataset
from propwatch.models.features import FeatureConfig
from propwatch.models.presets import PRESETS, Design
from propwatch.sim import campaign, simulate_batch
from propwatch.sim.campaign import campaign_specs

#: The portable preset without its log inputs (the type stage of propwatch 0.4).
NO_LOGS = Design(
    "no-logs", ("bands", "torque_moments", "trim_size"), ("log_bands", "torque_moments", "trim_size"),
    ("bands", "cross", "torque_moments"), svm_c=0.1, mlp_members=3,
)


def big_cut(ds: Dataset) -> np.ndarray:
    """(W,) True for windows of healthy flights and of flights with a cut of 10 mm or more."""
    return np.array([not lab.damaged or max(lab.cut_mm) >= 10 for lab in ds.labels])[ds.flight]


def type_line(name: str, predicted: np.ndarray, test: Dataset) -> None:
    big = big_cut(test)
    ok = predicted == test.family
    conf = np.zeros((3, 3), dtype=np.int64)
    np.add.at(conf, (test.family[big], predicted[big]), 1)
    print(f"  {name:44s} all {100 * ok.mean():5.2f} %, cuts >= 10 mm {100 * ok[big].mean():5.2f} %; "
          f"confusion (rows none/sym_asym/longitudinal) {conf.tolist()}")


def predicted_family(c: Cascade, test: Dataset) -> np.ndarray:
    return c.predict_dataset(test).family


def type_stage(
    train_flights: list, train: Dataset, test: Dataset, extra: list, cfg: FeatureConfig
) -> tuple[Cascade, Cascade, Cascade]:
    from sklearn.ensemble import HistGradientBoostingClassifier

    print("damage type:")
    vehicle = train_flights[0].vehicle
    cascade = Cascade(cfg).fit_dataset(train, vehicle)
    type_line("cascade (linear SVM, K-means balanced)", predicted_family(cascade, test), test)
    no_history = Cascade(cfg, "portable").fit_dataset(train, vehicle)
    type_line("without the trim history", predicted_family(no_history, test), test)
    plain = Cascade(cfg, NO_LOGS, epochs=1).fit_dataset(train, vehicle)  # type stage only
    type_line("without the log inputs either", predicted_family(plain, test), test)
    paper = Cascade(cfg, "paper").fit_dataset(train, vehicle)
    type_line("the paper's features only", predicted_family(paper, test), test)
    x, y = kmeans_balance(train.features, train.family, cascade.max_per_class, cascade.seed)
    hgb = HistGradientBoostingClassifier(max_iter=300, random_state=0).fit(x, y)
    type_line("HistGradientBoosting, paper's features", hgb.predict(test.features), test)
    for k in (4, 12):
        ds = build_dataset(train_flights + extra[:k], cfg, "symmetry")
        c = Cascade(cfg, epochs=1).fit_dataset(ds, vehicle)  # the type stage is all that is used
        type_line(f"cascade + {k} extra healthy flights", predicted_family(c, test), test)
    return cascade, no_history, paper


def size_stage(first: Cascade, no_history: Cascade, paper: Cascade, train: Dataset, test: Dataset, vehicle) -> None:
    print("cut sum (windows of damaged flights typed right by the seed-0 cascade):")
    one = replace(PRESETS["default"], name="one-mlp", mlp_members=1)
    singles = [Cascade(first.feature_config, one, seed=s).fit_dataset(train, vehicle) for s in (0, 1, 2)]
    right = (predicted_family(first, test) == test.family) & np.isfinite(test.cut_sum) & (test.family > 0)

    def estimates(c: Cascade) -> np.ndarray:
        e = np.full(len(test), np.nan)
        trim = c.dataset_trim(test)
        for name in c.estimators_:
            sel = right & (test.family == FAMILIES.index(name))
            e[sel] = c.estimate(name, test.features[sel], None if trim is None else trim[sel])[:, 0]
        return e[right]

    truth, flight = test.cut_sum[right], test.flight[right]
    rows = [(f"cascade ({first.design.mlp_members} MLPs)", estimates(first))]
    rows += [(f"one MLP, seed {c.seed}", estimates(c)) for c in singles]
    rows += [("no trim history", estimates(no_history)), ("paper's cascade", estimates(paper))]
    for label, e in rows:
        bias = [abs(e[flight == f].mean() - truth[flight == f][0]) for f in np.unique(flight)]
        print(f"  {label:18s} MAE per window {np.abs(e - truth).mean():.2f} mm; |error of a flight's mean| "
              f"mean {np.mean(bias):.2f}, median {np.median(bias):.2f} mm")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=120.0)
    args = ap.parse_args()
    cfg = FeatureConfig()
    train_flights = campaign("paper", rotors="all", duration=args.duration, seed=0, extra_healthy=0)
    test_flights = campaign("paper", rotors="all", duration=args.duration, seed=1, extra_healthy=0)
    extra = simulate_batch("f450", campaign_specs("paper", "1", 4, 0, extra_healthy=12)[-12:], args.duration)
    train = build_dataset(train_flights, cfg, "symmetry")
    test = build_dataset(test_flights, cfg, "none")
    cascade, no_history, paper = type_stage(train_flights, train, test, extra, cfg)
    size_stage(cascade, no_history, paper, train, test, train_flights[0].vehicle)


if __name__ == "__main__":
    main()
