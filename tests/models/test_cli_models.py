"""`propwatch train` and `propwatch evaluate` on small synthetic flight files."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from propwatch import cli
from propwatch.flightfile import write_flight

REPORT_KEYS = {"windows", "type", "rotor", "estimate"}


def run_cli(capsys, monkeypatch, *args: str | Path) -> tuple[int, str, str]:
    """The real entry point (cli.run) in-process: (exit code, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["propwatch", *map(str, args)])
    code = 0
    try:
        cli.run()
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def one_error(err: str, *fragments: str) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for f in fragments:
        assert f in lines[0], (f, lines[0])


@pytest.fixture(scope="module")
def data_dir(synth, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("flights")
    labels = ["none", "none", "symmetric:20:20@1", "symmetric:30:30@2", "asymmetric:0:10@3", "asymmetric:10:20@4"]
    for i, lab in enumerate(labels):
        write_flight(synth(lab, seed=i, duration=6.0), d / f"f{i}.mcap")
    return d


def test_train_then_evaluate_with_json_and_logo(capsys, monkeypatch, data_dir, tmp_path) -> None:
    model = tmp_path / "m.pwm"
    code, out, err = run_cli(capsys, monkeypatch, "train", data_dir, "-o", model, "--epochs", "5", "--seed", "1")
    assert code == 0, err
    assert model.is_file() and "trained on 6 flights" in out and "longitudinal" in out  # missing family named
    report = tmp_path / "r.json"
    code, out, err = run_cli(capsys, monkeypatch, "evaluate", model, data_dir, "--json", report, "--logo", "20-20")
    assert code == 0, err
    rep = json.loads(report.read_text())
    assert REPORT_KEYS <= set(rep)
    assert rep["windows"] == sum(r["windows"] for r in rep["type"]["per_flight"])
    assert rep["type"]["labels"] == ["none", "sym_asym", "longitudinal"]
    assert len(rep["type"]["confusion"]) == 3 and {"flight", "true", "fractions"} <= set(rep["type"]["per_flight"][0])
    assert 0 <= rep["type"]["accuracy"] <= 1 and 0 <= rep["rotor"]["accuracy"] <= 1
    assert len(rep["rotor"]["confusion"]) == 4
    assert rep["estimate"]["mae_sum_mm"] >= 0
    keys = {"flight", "true_sum", "mean_sum", "std_sum", "true_diff", "mean_diff", "std_diff"}
    assert keys <= set(rep["estimate"]["per_flight"][0])
    assert len(rep["estimate"]["per_flight"]) == 4  # the damaged flights
    assert rep["logo"]["group"] == "20-20" and rep["logo"]["flights"] == 1 and rep["logo"]["true_sum"] == 40
    assert "damage type per flight" in out and "leave-one-out 20-20" in out


def test_train_presets_and_cross_are_stored(capsys, monkeypatch, data_dir, tmp_path) -> None:
    from propwatch.models.modelfile import load_model

    model = tmp_path / "cross.pwm"
    code, out, err = run_cli(capsys, monkeypatch, "train", data_dir, "-o", model, "--epochs", "2", "--cross")
    assert code == 0, err
    assert "(preset default, fast features with the cross block, acc,gyro,torque,thrust" in " ".join(out.split())
    assert "3 MLPs" in out and "propwatch calibrate" in out
    loaded = load_model(model)
    assert loaded.feature_config.cross and loaded.feature_config.n_features == 390
    # the type stage: the paper's 222 features and |roll/pitch trim| after their logs, no cross
    # block, then the trim history's size and its log; the rotor stage gets the signed history
    # and the averaged cross block (21 bands x 8 pairs)
    assert loaded.rotor_models_["sym_asym"].n_features == 390 + 3 + 168
    assert loaded.type_model_.n_features == 224 + 210 + 6 + 2 + 6
    args = ("train", data_dir, "-o", model, "--epochs", "2", "--preset", "paper")
    code, out, err = run_cli(capsys, monkeypatch, *args)
    assert code == 0, err
    assert "(preset paper, fast features, acc,gyro,torque,thrust" in " ".join(out.split())
    assert "1 MLP," in out and "propwatch calibrate" not in out
    loaded = load_model(model)
    assert loaded.design.name == "paper" and loaded.type_model_.n_features == loaded.feature_config.n_features == 222
    assert {len(m.members) for m in loaded.estimators_.values()} == {1} and loaded.trim_windows == 0


def test_train_gives_a_many_rotor_vehicle_the_cross_block(capsys, monkeypatch, synth, tmp_path) -> None:
    """A hexa's damaged flights get the cross block unless --no-cross or the paper preset says
    otherwise; its healthy flights alone (no rotor stage) and a quad's flights do not."""
    from propwatch.models.modelfile import load_model
    from propwatch.vehicle import PRESETS

    hexa = tmp_path / "hexa"
    for i, lab in enumerate(("none", "symmetric:20:20@1", "asymmetric:0:15@3")):
        write_flight(dataclasses.replace(synth(lab, seed=i, duration=6.0), vehicle=PRESETS["hexa-x"]), hexa / f"f{i}.mcap")
    model = tmp_path / "m.pwm"

    def trained(*args: str | Path) -> tuple[bool, str]:
        code, out, err = run_cli(capsys, monkeypatch, "train", *args, "-o", model, "--epochs", "1")
        assert code == 0, err
        return load_model(model).feature_config.cross, " ".join(out.split())

    cross, out = trained(hexa)
    assert cross and "the cross block is on for this 6-rotor vehicle (--no-cross leaves it out)" in out
    cross, out = trained(hexa, "--no-cross")
    assert not cross and "without --cross the rotor stage" in out and "the cross block is on" not in out
    assert not trained(hexa, "--preset", "paper")[0]  # exactly the paper's cascade
    assert not trained(hexa / "f0.mcap")[0]  # healthy only
    fast = tmp_path / "hexa-1k"  # bands that only a rate above 222 Hz supports
    for i, lab in enumerate(("none", "asymmetric:0:15@3")):
        flight = synth(lab, seed=i, duration=6.0, fs=1000.0)
        write_flight(dataclasses.replace(flight, vehicle=PRESETS["hexa-x"]), fast / f"f{i}.mcap")
    assert trained(fast, "--rate", "1000", "--bands", "1:300:10")[0]
    quad = tmp_path / "quad"
    for i, lab in enumerate(("none", "symmetric:20:20@1")):
        write_flight(synth(lab, seed=i, duration=6.0), quad / f"f{i}.mcap")
    cross, out = trained(quad)
    assert not cross and "the cross block is on" not in out


def test_train_errors(capsys, monkeypatch, data_dir, tmp_path, synth) -> None:
    healthy = tmp_path / "healthy"
    healthy.mkdir()
    write_flight(synth("none", seed=5, duration=1.0), healthy / "a.mcap")
    code, _, err = run_cli(capsys, monkeypatch, "train", healthy, "-o", tmp_path / "m.pwm", "--epochs", "1")
    assert code == 2
    one_error(err, "1.00 s long", "a window needs 1.15 s")
    assert not (tmp_path / "m.pwm").exists()
    code, _, err = run_cli(capsys, monkeypatch, "train", tmp_path / "absent", "-o", tmp_path / "m.pwm")
    assert code == 2
    one_error(err, "absent")
    code, _, err = run_cli(capsys, monkeypatch, "train", data_dir, "-o", tmp_path / "m.pwm", "--signals", "acc,baro")
    assert code == 2
    one_error(err, "baro")
    code, _, err = run_cli(capsys, monkeypatch, "train", data_dir, "-o", tmp_path / "m.pwm", "--signals", "torque,thrust", "--cross")
    assert code == 2
    one_error(err, "cross block", "none of its pairs")
    assert not (tmp_path / "m.pwm").exists()
    code, _, err = run_cli(capsys, monkeypatch, "train", data_dir, "-o", tmp_path / "m.pwm", "--preset", "fancy")
    assert code == 2
    one_error(err, "unknown cascade preset 'fancy'", "paper, default, portable")
    assert not (tmp_path / "m.pwm").exists()
    no_torque = tmp_path / "nt"
    no_torque.mkdir()
    f = dataclasses.replace(synth("none", seed=5, duration=4.0), torque=None)
    write_flight(f, no_torque / "a.mcap")
    write_flight(synth("symmetric:20:20@1", seed=6, duration=4.0), no_torque / "b.mcap")
    code, _, err = run_cli(capsys, monkeypatch, "train", no_torque, "-o", tmp_path / "m.pwm", "--epochs", "1")
    assert code == 2
    one_error(err, "torque")


def test_evaluate_errors(capsys, monkeypatch, data_dir, tmp_path) -> None:
    bad = tmp_path / "bad.pwm"
    bad.write_bytes(b"PK\x03\x04 truncated")
    code, _, err = run_cli(capsys, monkeypatch, "evaluate", bad, data_dir, "--json", tmp_path / "r.json")
    assert code == 2
    one_error(err, "bad.pwm")
    assert not (tmp_path / "r.json").exists()
    code, _, err = run_cli(capsys, monkeypatch, "evaluate", tmp_path / "none.pwm", data_dir)
    assert code == 2
    one_error(err, "none.pwm")


def test_calibrate_moves_the_healthy_trim_to_the_watched_vehicle(capsys, monkeypatch, data_dir, tmp_path, synth) -> None:
    from propwatch.models.modelfile import load_model

    model = tmp_path / "m.pwm"
    code, out, err = run_cli(capsys, monkeypatch, "train", data_dir, "-o", model, "--epochs", "2")
    assert code == 0 and "run `propwatch calibrate` on a healthy flight" in " ".join(out.split()), err
    # another airframe: the same flight with a steady torque offset (centre of mass off)
    flight = synth("none", seed=9, duration=8.0)
    offset = np.array([0.02, -0.01, 0.005])
    other = dataclasses.replace(flight, torque=dataclasses.replace(flight.torque, values=flight.torque.values + offset))
    (tmp_path / "vehicle").mkdir()
    write_flight(other, tmp_path / "vehicle" / "healthy.mcap")
    out_model = tmp_path / "calibrated.pwm"
    code, out, err = run_cli(capsys, monkeypatch, "calibrate", model, tmp_path / "vehicle", "-o", out_model)
    assert code == 0, err
    before, after = load_model(model), load_model(out_model)
    # the vehicle's healthy trim is measured and mapped onto the training vehicle's
    np.testing.assert_allclose(after.adapter_.torque_mean, other.torque.values.mean(axis=0), atol=2e-3)
    assert np.linalg.norm(after.adapter_.torque_mean - after.adapter_.trained_mean) > 0.015
    assert after.summary_["calibration"]["flights"] == 1 and "healthy trim" in " ".join(out.split())
    # the same vehicle layout and rotor speed: the bands stay
    assert after.summary_["calibration"]["band_ratio"] == 1.0 and after.feature_config.bands == before.feature_config.bands
    assert not after.healthy_gate_  # the training vehicle's own stages still tell healthy from damaged
    # the calibrated model sees the offset vehicle's healthy flight at its healthy trim
    assert np.abs(after.predict(other).trim).mean() < np.abs(before.predict(other).trim).mean() / 3


def test_calibrate_errors(capsys, monkeypatch, data_dir, tmp_path, synth) -> None:
    model, out_model = tmp_path / "m.pwm", tmp_path / "out.pwm"
    assert run_cli(capsys, monkeypatch, "train", data_dir, "-o", model, "--epochs", "1")[0] == 0
    code, _, err = run_cli(capsys, monkeypatch, "calibrate", model, data_dir / "f2.mcap", "-o", out_model)
    assert code == 2
    one_error(err, "is labelled symmetric:20:20@1", "healthy propellers")
    no_torque = tmp_path / "nt.mcap"
    write_flight(dataclasses.replace(synth("none", seed=5, duration=4.0), torque=None), no_torque)
    code, _, err = run_cli(capsys, monkeypatch, "calibrate", model, no_torque, "-o", out_model)
    assert code == 2
    one_error(err, "torque")
    from propwatch.vehicle import PRESETS

    hexa = tmp_path / "hexa.mcap"
    write_flight(dataclasses.replace(synth("none", seed=5, duration=4.0), vehicle=PRESETS["hexa-x"], motors=None), hexa)
    code, _, err = run_cli(capsys, monkeypatch, "calibrate", model, hexa, "-o", out_model)
    assert code == 2
    one_error(err, "4-rotor vehicle", "6 rotors")
    code, _, err = run_cli(capsys, monkeypatch, "calibrate", tmp_path / "absent.pwm", data_dir / "f0.mcap", "-o", out_model)
    assert code == 2
    one_error(err, "absent.pwm")
    code, _, err = run_cli(capsys, monkeypatch, "calibrate", model, tmp_path / "nothing", "-o", out_model)
    assert code == 2
    one_error(err, "nothing")
    two = tmp_path / "two"
    two.mkdir()
    write_flight(synth("none", seed=5, duration=4.0), two / "a.mcap")
    write_flight(dataclasses.replace(synth("none", seed=6, duration=4.0), vehicle=PRESETS["px4-quad-x"], motors=None), two / "b.mcap")
    code, _, err = run_cli(capsys, monkeypatch, "calibrate", model, two, "-o", out_model)
    assert code == 2
    one_error(err, "of vehicle 'px4-quad-x'", "'paper-quad'")
    short = tmp_path / "short.mcap"
    write_flight(synth("none", seed=5, duration=1.0), short)
    code, _, err = run_cli(capsys, monkeypatch, "calibrate", model, short, "-o", out_model)
    assert code == 2
    one_error(err, "a window needs 1.15 s")
    assert not out_model.exists()


def test_train_leaves_unlabelled_flights_out_with_a_warning(capsys, monkeypatch, data_dir, tmp_path, synth) -> None:
    import shutil

    mixed = tmp_path / "mixed"
    shutil.copytree(data_dir, mixed)
    tape = dataclasses.replace(synth("none", seed=9, duration=4.0), label=None, metadata={"condition": "tape on propeller M3"})
    write_flight(tape, mixed / "tape.mcap")
    code, out, err = run_cli(capsys, monkeypatch, "train", mixed, "-o", tmp_path / "m.pwm", "--epochs", "1")
    assert code == 0, err
    assert [line for line in err.splitlines() if "left out of training" in line] == [
        f"warning: {mixed / 'tape.mcap'}: left out of training (tape on propeller M3)"
    ]
    assert "trained on 6 flights" in out
    only = tmp_path / "only"
    only.mkdir()
    write_flight(tape, only / "tape.mcap")
    code, _, err = run_cli(capsys, monkeypatch, "train", only, "-o", tmp_path / "n.pwm", "--epochs", "1")
    assert code == 2
    one_error(err, "no damage label")
    assert not (tmp_path / "n.pwm").exists()
