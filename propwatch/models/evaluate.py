"""Evaluation: the paper's tables as one JSON-ready report, and leave-one-group-out.

Report keys (used by automated checks): ``windows``; ``type.accuracy``, ``type.labels``,
``type.confusion`` (rows true, columns predicted, window counts), ``type.per_flight[]``
(``flight``, ``true``, ``fractions``); ``rotor.accuracy``, ``rotor.confusion`` (over windows of
damaged flights, null when there are none), ``rotor.flight_accuracy`` and ``rotor.per_flight[]``
(``flight``, ``true``, ``predicted``: the rotor of the largest mean probability over the flight's
windows; a replay's verdict averages only the windows it declared damaged); ``estimate.mae_sum_mm``, ``estimate.mae_diff_mm``
(over windows of damaged flights with cuts in mm that the type stage put in the right family,
so the family's estimator answered, as the paper evaluates its networks; ``mae_sum_all_mm``
counts every window, a window classified healthy estimating 0 mm),
``estimate.per_flight[]`` (``flight``, ``true_sum``, ``mean_sum``, ``std_sum``, ``true_diff``,
``mean_diff``, ``std_diff``); ``detection`` (healthy against damaged whatever the type:
``windows_balanced``, ``flights_balanced``, ``healthy_flights_declared_damaged``,
``per_flight[]`` with ``damaged_windows`` and the replay's ``verdict``). Numbers that do not
exist (no windows) are null.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from propwatch.atomic import atomic_write
from propwatch.errors import InvalidValueError
from propwatch.flight import Flight
from propwatch.labels import FAMILIES, DamageLabel
from propwatch.models.cascade import Cascade, Predictions
from propwatch.models.dataset import flight_name
from propwatch.progress import Progress, notify


def _num(x: float) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def predict_all(
    cascade: Cascade, flights: Sequence[Flight], progress: Progress | None = None
) -> list[Predictions]:
    """Predictions for each flight."""
    out = []
    for i, f in enumerate(flights):
        out.append(cascade.predict(f))
        notify(progress, "predict", i + 1, len(flights))
    return out


def _fractions(p: Predictions) -> dict[str, float | None]:
    """The share of a flight's windows given each damage family (none and damaged for a
    healthy-only model)."""
    counts = np.bincount(p.family, minlength=len(p.classes))
    return {f: _num(counts[i] / max(len(p), 1)) for i, f in enumerate(p.classes)}


def detection(predictions: Sequence[Predictions], labels: Sequence[DamageLabel], names: Sequence[str]) -> dict[str, Any]:
    """Healthy against damaged, whatever the type: per window (P(damage) >= 0.5) and per flight
    (the replay's verdict), each as balanced accuracy (the mean of the healthy and the damaged
    flights' rates, so neither class outweighs the other)."""
    from propwatch.replay.engine import summarise

    rows = []
    for p, lab, name in zip(predictions, labels, names, strict=True):
        damaged = 1.0 - p.type_probs[:, 0] >= 0.5
        rows.append({"flight": name, "label": str(lab), "damaged": lab.damaged, "windows": len(p),
                     "damaged_windows": _num(damaged.mean()) if len(p) else None, "verdict": summarise(p).verdict})

    def rate(want: bool, key: str) -> float | None:
        mine = [r for r in rows if r["damaged"] == want and r["windows"]]
        if not mine:
            return None
        if key == "windows":
            hits = sum((r["damaged_windows"] if want else 1 - r["damaged_windows"]) * r["windows"] for r in mine)
            return hits / sum(r["windows"] for r in mine)
        return float(np.mean([(r["verdict"] == "damaged") == want for r in mine]))

    out: dict[str, Any] = {"per_flight": rows}
    for key in ("windows", "flights"):
        h, d = rate(False, key), rate(True, key)
        out[f"{key}_healthy_right"], out[f"{key}_damaged_right"] = h, d
        out[f"{key}_balanced"] = None if h is None or d is None else (h + d) / 2
    out["healthy_flights_declared_damaged"] = sum(1 for r in rows if not r["damaged"] and r["verdict"] == "damaged")
    return out


def report(
    predictions: Sequence[Predictions], labels: Sequence[DamageLabel], names: Sequence[str], n_rotors: int
) -> dict[str, Any]:
    """The evaluation report of per-flight predictions against their labels (a healthy-only
    model's: its type table is none against damaged, and there is no rotor or size)."""
    classes = predictions[0].classes if predictions else FAMILIES
    n_f = len(classes)
    conf = np.zeros((n_f, n_f), dtype=np.int64)
    rconf = np.zeros((n_rotors, n_rotors), dtype=np.int64)
    per_type, per_est, per_rotor = [], [], []
    err_sum: list[np.ndarray] = []
    err_diff: list[np.ndarray] = []
    err_all: list[np.ndarray] = []
    for p, lab, name in zip(predictions, labels, names):
        true_f = FAMILIES.index(lab.family) if classes == FAMILIES else int(lab.damaged)
        fam = p.family
        np.add.at(conf, (np.full(len(p), true_f), fam), 1)
        per_type.append(
            {
                "flight": name,
                "true": lab.family,
                "label": str(lab),
                "windows": len(p),
                "fractions": _fractions(p),
            }
        )
        if p.detection_only:
            continue
        if lab.damaged and lab.rotor is not None and lab.rotor <= n_rotors:
            np.add.at(rconf, (np.full(len(p), lab.rotor - 1), p.rotor - 1), 1)
            # the flight's rotor: the largest mean probability over all its windows (a replay
            # averages only the windows its decision layer declared damaged)
            mean_probs = np.asarray(p.rotor_probs).mean(axis=0) if len(p) else np.zeros(n_rotors)
            per_rotor.append({"flight": name, "true": lab.rotor, "predicted": int(np.argmax(mean_probs)) + 1})
        if lab.damaged and lab.cut_sum_mm is not None:
            right = fam == true_f
            s, d = p.cut_sum_mm[right], p.cut_diff_mm[right]
            fs, fd = s[np.isfinite(s)], d[np.isfinite(d)]
            err_sum.append(fs - lab.cut_sum_mm)
            err_diff.append(fd - lab.cut_diff_mm)
            every = p.cut_sum_mm[np.isfinite(p.cut_sum_mm)]
            err_all.append(every - lab.cut_sum_mm)
            per_est.append(
                {
                    "flight": name,
                    "label": str(lab),
                    "windows": int(fs.size),
                    "true_sum": lab.cut_sum_mm,
                    "mean_sum": _num(fs.mean()) if fs.size else None,
                    "std_sum": _num(fs.std()) if fs.size else None,
                    "error_sum": _num(fs.mean() - lab.cut_sum_mm) if fs.size else None,
                    "true_diff": lab.cut_diff_mm,
                    "mean_diff": _num(fd.mean()) if fd.size else None,
                    "std_diff": _num(fd.std()) if fd.size else None,
                    "error_diff": _num(fd.mean() - lab.cut_diff_mm) if fd.size else None,
                }
            )
    total = int(conf.sum())
    es = np.concatenate(err_sum) if err_sum else np.empty(0)
    ed = np.concatenate(err_diff) if err_diff else np.empty(0)
    r_total = int(rconf.sum())
    return {
        "windows": total,
        "flights": len(names),
        "type": {
            "accuracy": _num(np.trace(conf) / total) if total else None,
            "labels": list(classes),
            "confusion": conf.tolist(),
            "per_flight": per_type,
        },
        "rotor": {
            "accuracy": _num(np.trace(rconf) / r_total) if r_total else None,
            "labels": [f"M{i + 1}" for i in range(n_rotors)],
            "confusion": rconf.tolist() if r_total else None,
            "flight_accuracy": _num(np.mean([r["true"] == r["predicted"] for r in per_rotor])) if per_rotor else None,
            "per_flight": per_rotor,
        },
        "estimate": {
            "mae_sum_mm": _num(np.abs(es).mean()) if es.size else None,
            "mae_diff_mm": _num(np.abs(ed).mean()) if ed.size else None,
            "mse_sum_mm2": _num((es**2).mean()) if es.size else None,
            "mse_diff_mm2": _num((ed**2).mean()) if ed.size else None,
            "mae_sum_all_mm": _num(np.abs(np.concatenate(err_all)).mean()) if err_all else None,
            "per_flight": per_est,
        },
        "detection": detection(predictions, labels, names),
    }


def evaluate(cascade: Cascade, flights: Sequence[Flight], progress: Progress | None = None) -> dict[str, Any]:
    """Predict every flight and build the report of the labelled ones. A flight without a damage
    label (a condition that is not a cut, such as CrazyPAD's tape on a propeller) is not scored:
    ``report["unscored"]`` lists the share of its windows given each type, and its condition."""
    names = [flight_name(f, i) for i, f in enumerate(flights)]
    if all(f.label is None for f in flights):
        raise InvalidValueError(
            f"none of the {len(flights)} flights has a damage label; evaluation needs labelled flights "
            "(set one when converting: --label none, --label asymmetric:0:15@1)"
        )
    preds = predict_all(cascade, flights, progress)
    scored = [i for i, f in enumerate(flights) if f.label is not None]
    rep = report([preds[i] for i in scored], [flights[i].label for i in scored], [names[i] for i in scored],  # type: ignore[misc]
                 cascade.vehicle.n_rotors)
    rep["unscored"] = [
        {
            "flight": names[i],
            "condition": f.metadata.get("condition"),
            "windows": len(preds[i]),
            "fractions": _fractions(preds[i]),
        }
        for i, f in enumerate(flights) if f.label is None
    ]
    return rep


_GROUP = re.compile(r"^(?:(?P<type>[a-z]+):)?(?P<c1>[0-9.]+)-(?P<c2>[0-9.]+)$")


def parse_group(text: str) -> tuple[str | None, tuple[float, float]]:
    """``20-20`` or ``symmetric:20-20`` -> (type or None, (20.0, 20.0))."""
    m = _GROUP.match(text.strip().lower())
    if not m:
        raise InvalidValueError(f"bad leave-one-out group {text!r}: expected CUT1-CUT2 such as 20-20 (or TYPE:20-20)")
    return m["type"], (float(m["c1"]), float(m["c2"]))


def in_group(label: DamageLabel | None, group: tuple[str | None, tuple[float, float]]) -> bool:
    kind, cut = group
    if label is None or label.cut_mm is None or (kind is not None and label.type != kind):
        return False
    return sorted(label.cut_mm) == sorted(cut)


def leave_one_group_out(
    template: Cascade, flights: Sequence[Flight], group: str, progress: Progress | None = None
) -> dict[str, Any]:
    """Retrain ``template``'s configuration without the flights of one damage and estimate it.

    As in the paper's baseline comparison, the left-out flights' windows all go through the
    estimator of their damage family (whatever the type stage says); the report gives the
    mean sum and difference and the implied tips d1 >= d2 with their errors. A group without a
    type that matches two families (``20-20``: the paper's symmetric and longitudinal
    propellers) is refused: one family's estimator would answer for the other's flights.
    """
    g = parse_group(group)
    out_f = [f for f in flights if in_group(f.label, g)]
    train = [f for f in flights if not in_group(f.label, g)]
    if not out_f:
        raise InvalidValueError(f"no flight has damage {group}; nothing to leave out")
    if len({f.label.family for f in out_f if f.label is not None}) > 1:
        kinds = sorted({f.label.type for f in out_f if f.label is not None})
        raise InvalidValueError(
            f"group {group} matches {' and '.join(kinds)} flights; name one type, e.g. {kinds[-1]}:{group}"
        )
    family = out_f[0].label.family  # type: ignore[union-attr]
    cascade = Cascade.from_params(template.feature_config, template.params()).fit(train, progress)
    if family not in cascade.estimators_:
        raise InvalidValueError(f"without {group} the training flights have no {family} damage to learn sizes from")
    sums, diffs, fam_counts = [], [], np.zeros(len(FAMILIES))
    for f in out_f:
        p = cascade.predict(f)
        e = cascade.estimate(family, p.features, p.trim)
        sums.append(e[:, 0])
        if e.shape[1] > 1:
            diffs.append(np.minimum(e[:, 1], e[:, 0]))
        fam_counts += np.bincount(p.family, minlength=len(FAMILIES))
    s = np.concatenate(sums)
    d = np.concatenate(diffs) if diffs else np.zeros_like(s)
    true = out_f[0].label
    c_hi, c_lo = max(true.cut_mm), min(true.cut_mm)  # type: ignore[arg-type,union-attr]
    ms, md = float(s.mean()), float(d.mean())
    d1, d2 = (ms + md) / 2, (ms - md) / 2
    return {
        "group": group,
        "family": family,
        "flights": len(out_f),
        "train_flights": len(train),
        "windows": int(s.size),
        "true_sum": c_hi + c_lo,
        "true_diff": c_hi - c_lo,
        "mean_sum": ms,
        "std_sum": float(s.std()),
        "mean_diff": md if diffs else None,
        "std_diff": float(d.std()) if diffs else None,
        "d1": d1,
        "d2": d2,
        "error_d1": d1 - c_hi,
        "error_d2": d2 - c_lo,
        "type_fractions": {f: float(fam_counts[i] / fam_counts.sum()) for i, f in enumerate(FAMILIES)},
    }


def write_report(rep: dict[str, Any], path: str | Path) -> Path:
    """Write a report as JSON (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w", encoding="utf-8") as fh:
        json.dump(rep, fh, indent=1)
    return path
