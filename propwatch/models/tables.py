"""The training summary and the evaluation report as rich tables and lines, for the command line.

Built here, beside the models they describe, so the CLI only prints them.
"""

from __future__ import annotations

from typing import Any

from rich.table import Table

from propwatch.models.cascade import Cascade
from propwatch.models.features import wants_cross


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


def training_summary(cascade: Cascade) -> list[str | Table]:
    """What ``propwatch train`` prints about a fitted cascade: what it was trained on, a table of
    its stages, and what the user should know before trusting it."""
    s, cfg = cascade.summary_, cascade.feature_config
    extras = " with the cross block" if cfg.cross else ""
    how = ("healthy-only model" if cascade.detection_only else f"preset {cascade.design.name}")
    aug = "" if cascade.detection_only else f", augment {cascade.augment}"
    out: list[str | Table] = [
        f"trained on {s['flights']} flight{'s' * (s['flights'] != 1)}, {s['windows']} windows ({how}, "
        f"{cfg.extractor} features{extras}, {','.join(cfg.signals)}{aug})",
        f"features at {cfg.rate_summary}",
    ]
    table = Table("stage", "samples", "detail")
    nov = s.get("novelty")
    if nov:
        table.add_row(
            "novelty" if not cascade.detection_only else "healthy windows", str(s["windows"]),
            f"{nov['inputs']} inputs; threshold for {100 * nov['false_alarm']:g} % false alarms on "
            f"{nov['held_out_parts']} held-out {'flights' if s['flights'] > 1 else 'parts of the flight'}",
        )
    if not cascade.detection_only:
        table.add_row("damage type", str(s["type_samples"]), ", ".join(s["families"]))
    if s.get("family_samples"):
        table.add_row("damage family", str(s["family_samples"]), "damaged windows: " + ", ".join(f for f in s["families"] if f != "none"))
    for fam, r in s["rotor"].items():
        table.add_row(f"rotor ({fam})", str(r["samples"]), "rotors " + ",".join(map(str, r["rotors"])))
    for fam, e in s["estimators"].items():
        n = e["members"]
        mse = ", ".join(f"{v:.2f}" for v in e["val_mse_members_mm2"])
        table.add_row(f"size ({fam})", str(e["n_train"]), f"{n} MLP{'s' * (n != 1)}, val MSE {mse} mm²")
    out.append(table)
    if cascade.detection_only:
        out.append(
            "every training flight is healthy: this is a healthy-only model. It tells a window unlike these flights "
            "(P(damage)) and where it changed most, not the damage type, its size or the rotor"
        )
    elif s["missing_families"]:
        out.append(f"no training data for: {', '.join(s['missing_families'])} (the model never predicts them)")
    if s.get("rotor_hz", {}).get("hz"):
        out.append(f"rotor frequency of the training vehicle: {s['rotor_hz']['hz']:.1f} Hz ({s['rotor_hz']['how']})")
    if cascade.uses_trim_history and not cascade.detection_only:
        out.append(
            "the trim history is measured from these flights' healthy trim: before watching another airframe, "
            "run `propwatch calibrate` on a healthy flight of it"
        )
    if not cascade.detection_only and not cfg.cross and wants_cross(cascade.vehicle.n_rotors, cfg.channels):
        out.append(
            f"note: without --cross the rotor stage tells this {cascade.vehicle.n_rotors}-rotor vehicle's neighbouring rotors "
            "apart by the trims alone, which only the larger cuts move enough; --cross adds the phase of the 1/rev"
        )
    note = cascade.vehicle.aliasing_note(cfg.fs)
    if note:
        out.append(f"note: {note}")
    return out


def model_description(cascade: Cascade, path: str) -> list[str | Table]:
    """What ``propwatch info MODEL`` prints: what the model needs and what it was trained on."""
    cfg, s = cascade.feature_config, cascade.summary_
    table = Table(show_header=False)
    rows = [
        ("preset", "healthy-only" if cascade.detection_only else cascade.design.name),
        ("signals", ",".join(cfg.signals) + (" (with the cross block)" if cfg.cross else "")),
        ("features", f"{cfg.n_features} per window, {cfg.extractor} extractor"),
        ("rate and bands", cfg.rate_summary),
        ("vehicle", f"{cascade.vehicle.name} ({cascade.vehicle.n_rotors} rotors)"),
        ("families", "healthy only (P(damage); no type, size or rotor)" if cascade.detection_only else ", ".join(cascade.families)),
        ("novelty stage", "none (a model of propwatch 0.8 or older)" if cascade.novelty_ is None
         else f"{cascade.novelty_.mean.shape[0]} inputs, threshold for {100 * s.get('novelty', {}).get('false_alarm', 0.01):g} % false alarms"
         + ("; the calibrated vehicle's healthy windows: it decides healthy against damaged" if cascade.healthy_gate_ else "")),
        ("trim history", f"{cascade.trim_windows} windows" if cascade.uses_trim_history and not cascade.detection_only else "none"),
        ("family stage", "none (the type stage splits the damage families)" if cascade.family_model_ is None
         else f"{cascade.family_model_.n_features} inputs, with the log band energies averaged over the trim history"),
        ("trained on", f"{s.get('flights', '?')} flights, {s.get('windows', '?')} windows"),
    ]
    if s.get("rotor_hz", {}).get("hz"):
        rows.append(("rotor frequency", f"{s['rotor_hz']['hz']:.1f} Hz ({s['rotor_hz']['how']})"))
    if "calibration" in s:
        cal = s["calibration"]
        rows.append(("calibrated on", f"{cal.get('flights', '?')} flights" + (
            f" of {cal['vehicle']}, rotor frequency {cal['rotor_hz']['hz']:.1f} Hz, bands scaled by {cal['band_ratio']:.3f}"
            if "band_ratio" in cal else "")))
    note = cascade.vehicle.aliasing_note(cfg.fs)
    if note:
        rows.append(("note", note))
    for k, v in rows:
        table.add_row(k, str(v))
    return [f"model {path}", table]


def evaluation_report(rep: dict[str, Any]) -> list[str | Table]:
    """The paper's tables of an evaluation report (:func:`propwatch.models.evaluate.report`)."""
    out: list[str | Table] = []
    t = rep["type"]
    table = Table("flight", "label", *[f"{f} %" for f in t["labels"]], title="damage type per flight")
    for r in t["per_flight"]:
        table.add_row(r["flight"], r["label"], *[_pct(r["fractions"][f]) for f in t["labels"]])
    out += [table, f"damage-type accuracy: {_pct(t['accuracy'])} % of {rep['windows']} windows"]
    r = rep["rotor"]
    if r["confusion"] is not None:
        table = Table("true \\ predicted", *r["labels"], title="rotor localisation (% of each true rotor's windows)")
        for name, row in zip(r["labels"], r["confusion"]):
            total = max(sum(row), 1)
            table.add_row(name, *[f"{100 * c / total:.1f}" for c in row])
        right = sum(f["true"] == f["predicted"] for f in r["per_flight"])
        out += [
            table,
            f"rotor accuracy: {_pct(r['accuracy'])} % of windows; by flight (largest mean rotor probability "
            f"over its windows): {right} of {len(r['per_flight'])} flights",
        ]
    e = rep["estimate"]
    if e["per_flight"]:
        table = Table("flight", "label", "sum", "error", "std", "diff", "error", "std", title="cut estimates (mm)")
        for p in e["per_flight"]:
            table.add_row(
                p["flight"], p["label"], _num(p["mean_sum"]), _num(p["error_sum"]), _num(p["std_sum"]),
                _num(p["mean_diff"]), _num(p["error_diff"]), _num(p["std_diff"]),
            )
        out += [
            table,
            f"MAE sum {_num(e['mae_sum_mm'])} mm, diff {_num(e['mae_diff_mm'])} mm; "
            f"MSE sum {_num(e['mse_sum_mm2'])} mm², diff {_num(e['mse_diff_mm2'])} mm²",
        ]
    d = rep.get("detection")
    if d and d["windows_balanced"] is not None:
        out.append(
            f"healthy against damaged (balanced): {_pct(d['windows_balanced'])} % of windows, {_pct(d['flights_balanced'])} % "
            f"of flights by the replay's verdict; healthy flights declared damaged: {d['healthy_flights_declared_damaged']}"
        )
    if rep.get("unscored"):
        labels = rep["type"]["labels"]
        table = Table("flight", "condition", *[f"{f} %" for f in labels], title="not scored: flights without a damage label")
        for r in rep["unscored"]:
            table.add_row(r["flight"], r["condition"] or "", *[_pct(r["fractions"][f]) for f in labels])
        out.append(table)
    if "logo" in rep:
        g = rep["logo"]
        out.append(
            f"leave-one-out {g['group']}: sum {_num(g['mean_sum'])} mm, diff {_num(g['mean_diff'])} mm -> "
            f"tips {_num(g['d1'])} / {_num(g['d2'])} mm (errors {_num(g['error_d1'])} / {_num(g['error_d2'])} mm)"
        )
    return out
