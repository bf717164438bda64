"""Model files: round trip, no pickle, version and corruption errors, inference without torch."""

from __future__ import annotations

import io
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from propwatch.errors import InputNotFoundError, ModelError
from propwatch.models.modelfile import FORMAT_VERSION, load_model, read_model_meta, save_model


@pytest.fixture(scope="module")
def model_path(fitted, tmp_path_factory) -> Path:
    return save_model(fitted, tmp_path_factory.mktemp("m") / "model.pwm")


def _rewrite(src: Path, dst: Path, member: str, data: bytes) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, data if item.filename == member else zin.read(item.filename))
    return dst


def test_round_trip_predicts_the_same(fitted, model_path, sim) -> None:
    loaded = load_model(model_path)
    flight = sim("symmetric:20:20@3", 77)
    a, b = fitted.predict(flight), loaded.predict(flight)
    np.testing.assert_array_equal(a.type_probs, b.type_probs)
    np.testing.assert_array_equal(a.cut_sum_mm, b.cut_sum_mm)
    np.testing.assert_array_equal(a.rotor_probs, b.rotor_probs)
    assert loaded.feature_config == fitted.feature_config
    assert loaded.vehicle == fitted.vehicle
    assert loaded.families == fitted.families
    assert loaded.trim_windows == fitted.trim_windows == 50
    np.testing.assert_array_equal(loaded.healthy_trim_, fitted.healthy_trim_)


def test_file_holds_no_pickle(model_path) -> None:
    with zipfile.ZipFile(model_path) as z:
        names = set(z.namelist())
        assert names == {"model.json", "arrays.npz"}
        with np.load(io.BytesIO(z.read("arrays.npz")), allow_pickle=False) as npz:
            assert all(npz[k].dtype != object for k in npz.files)  # loads without pickle
    meta = read_model_meta(model_path)
    assert meta["format_version"] == FORMAT_VERSION == 6 and meta["feature_config"]["extractor"] == "fast"


def test_other_version_is_refused(model_path, tmp_path) -> None:
    meta = read_model_meta(model_path)
    meta["format_version"] = 99
    bad = _rewrite(model_path, tmp_path / "v99.pwm", "model.json", json.dumps(meta).encode())
    with pytest.raises(ModelError, match="format version 99"):
        load_model(bad)


def test_version_2_files_still_load(fitted, model_path, sim, tmp_path) -> None:
    """Files of 0.2.0 (format 2) have no ``cross`` in their feature config: the paper's features."""
    meta = read_model_meta(model_path)
    meta["format_version"] = 2
    del meta["feature_config"]["cross"]
    old = load_model(_rewrite(model_path, tmp_path / "v2.pwm", "model.json", json.dumps(meta).encode()))
    assert not old.feature_config.cross
    flight = sim("symmetric:20:20@3", 77)
    np.testing.assert_array_equal(old.predict(flight).rotor_probs, fitted.predict(flight).rotor_probs)
    meta["format_version"] = 1
    with pytest.raises(ModelError, match="format version 1 .*reads versions 2, 3, 4, 5, 6"):
        load_model(_rewrite(model_path, tmp_path / "v1.pwm", "model.json", json.dumps(meta).encode()))


def test_version_3_files_have_the_paper_stage_inputs(synth_campaign, model_path, tmp_path) -> None:
    """Files of 0.3.0 (format 3) have no ``abs_trim``, ``log_energies`` or ``mlp_members`` and
    one MLP a family directly under ``mlp/<family>/``: they load as the paper's cascade and
    predict as before. A file whose stages do not match its parameters is refused."""
    from propwatch.models.cascade import Cascade

    paper = Cascade(
        epochs=5, max_per_cut=50, abs_trim=False, log_energies=False, mlp_members=1, log_classifiers=False, trim_windows=0
    ).fit(synth_campaign)
    assert paper.type_model_.n_features == 222
    src = save_model(paper, tmp_path / "paper.pwm")
    meta = read_model_meta(src)
    meta["format_version"] = 3
    for key in ("abs_trim", "log_energies", "mlp_members", "log_classifiers", "trim_windows"):
        del meta["params"][key]
    del meta["healthy_trim"]
    v3 = _rewrite(src, tmp_path / "v3-meta.pwm", "model.json", json.dumps(meta).encode())
    with zipfile.ZipFile(v3) as z, np.load(io.BytesIO(z.read("arrays.npz"))) as npz:
        arrays = {k.replace("/0/", "/"): npz[k] for k in npz.files}  # format 3's MLP layout
    assert "mlp/sym_asym/w0" in arrays
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    old = load_model(_rewrite(v3, tmp_path / "v3.pwm", "arrays.npz", buf.getvalue()))
    assert not old.abs_trim and not old.log_energies and old.mlp_members == 1
    assert {len(m.members) for m in old.estimators_.values()} == {1}
    flight = synth_campaign[4]
    a, b = old.predict(flight), paper.predict(flight)
    np.testing.assert_array_equal(a.type_probs, b.type_probs)
    np.testing.assert_array_equal(a.cut_sum_mm, b.cut_sum_mm)
    meta = read_model_meta(model_path)  # stages with the |roll/pitch trim| inputs
    meta["format_version"] = 3
    for key in ("abs_trim", "log_energies", "mlp_members", "log_classifiers", "trim_windows"):
        del meta["params"][key]
    with pytest.raises(ModelError, match=r"inconsistent: its type stage takes \[448\] inputs.* give 222"):
        load_model(_rewrite(model_path, tmp_path / "v3-abs.pwm", "model.json", json.dumps(meta).encode()))


def test_version_4_files_have_plain_classifier_inputs(synth_campaign, model_path, tmp_path) -> None:
    """Files of 0.4.0 (format 4) have no ``log_classifiers``: their type and rotor SVMs take the
    plain inputs, and they predict as before; a file whose rotor stage does not match is refused."""
    from propwatch.models.cascade import Cascade

    plain = Cascade(epochs=5, max_per_cut=50, log_classifiers=False, trim_windows=0).fit(synth_campaign)
    src = save_model(plain, tmp_path / "plain.pwm")
    meta = read_model_meta(src)
    meta["format_version"] = 4
    del meta["params"]["log_classifiers"], meta["params"]["trim_windows"], meta["healthy_trim"]
    old = load_model(_rewrite(src, tmp_path / "v4.pwm", "model.json", json.dumps(meta).encode()))
    assert not old.log_classifiers and old.type_model_.n_features == 224
    a, b = old.predict(synth_campaign[6]), plain.predict(synth_campaign[6])
    np.testing.assert_array_equal(a.type_probs, b.type_probs)
    np.testing.assert_array_equal(a.rotor_probs, b.rotor_probs)
    with zipfile.ZipFile(src) as z, np.load(io.BytesIO(z.read("arrays.npz"))) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["rotor/sym_asym/mean"] = arrays["rotor/sym_asym/mean"][:-1]
    arrays["rotor/sym_asym/scale"] = arrays["rotor/sym_asym/scale"][:-1]
    arrays["rotor/sym_asym/coef"] = arrays["rotor/sym_asym/coef"][..., :-1]
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with pytest.raises(ModelError, match=r"inconsistent: its rotor stage takes \[221, 222\] inputs.* give 222"):
        load_model(_rewrite(src, tmp_path / "v4-rotor.pwm", "arrays.npz", buf.getvalue()))


def test_version_5_files_have_no_trim_history(synth_campaign, model_path, tmp_path) -> None:
    """Files of 0.5.0 (format 5) have no ``trim_windows`` or ``healthy_trim``: they load without a
    trim history and predict as before; a file whose stages take the history's inputs but whose
    parameters lack it is refused."""
    from propwatch.models.cascade import Cascade

    before = Cascade(epochs=5, max_per_cut=50, trim_windows=0).fit(synth_campaign)
    assert before.trim_history() is None and before.summary_["healthy_trim"] is None
    src = save_model(before, tmp_path / "v5-src.pwm")
    meta = read_model_meta(src)
    meta["format_version"] = 5
    del meta["params"]["trim_windows"], meta["healthy_trim"]
    old = load_model(_rewrite(src, tmp_path / "v5.pwm", "model.json", json.dumps(meta).encode()))
    assert old.trim_windows == 0 and not old.uses_trim_history
    a, b = old.predict(synth_campaign[6]), before.predict(synth_campaign[6])
    np.testing.assert_array_equal(a.type_probs, b.type_probs)
    np.testing.assert_array_equal(a.cut_sum_mm, b.cut_sum_mm)
    np.testing.assert_array_equal(a.rotor_probs, b.rotor_probs)
    meta = read_model_meta(model_path)
    meta["format_version"] = 5
    del meta["params"]["trim_windows"], meta["healthy_trim"]
    with pytest.raises(ModelError, match=r"inconsistent: its type stage takes \[448\] inputs.* give 442"):
        load_model(_rewrite(model_path, tmp_path / "v5-trim.pwm", "model.json", json.dumps(meta).encode()))


def test_truncated_and_foreign_files(model_path, tmp_path) -> None:
    data = model_path.read_bytes()
    (tmp_path / "cut.pwm").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelError, match="truncated|corrupt"):
        load_model(tmp_path / "cut.pwm")
    (tmp_path / "text.pwm").write_text("hello")
    with pytest.raises(ModelError, match="not a propwatch model"):
        load_model(tmp_path / "text.pwm")
    with pytest.raises(InputNotFoundError):
        load_model(tmp_path / "absent.pwm")


def test_pickled_arrays_are_refused(model_path, tmp_path) -> None:
    buf = io.BytesIO()
    np.savez(buf, **{"type/classes": np.array([object()], dtype=object)})
    bad = _rewrite(model_path, tmp_path / "evil.pwm", "arrays.npz", buf.getvalue())
    with pytest.raises(ModelError, match="corrupt"):
        load_model(bad)


def test_inconsistent_arrays_are_refused(model_path, tmp_path) -> None:
    with zipfile.ZipFile(model_path) as z, np.load(io.BytesIO(z.read("arrays.npz"))) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["type/coef"] = arrays["type/coef"][:, :, :5]
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with pytest.raises(ModelError, match="inconsistent"):
        load_model(_rewrite(model_path, tmp_path / "bad.pwm", "arrays.npz", buf.getvalue()))


def test_inference_does_not_import_torch(model_path) -> None:
    code = (
        "import sys, numpy as np\n"
        "from propwatch.models.modelfile import load_model\n"
        f"m = load_model({str(model_path)!r})\n"
        "p = m.predict_windows(np.random.default_rng(0).normal(size=(4, 256, 10)))\n"
        "assert len(p) == 4\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
