"""Model files: round trip, no pickle, version and corruption errors, inference without torch."""

from __future__ import annotations

import copy
import io
import json
import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from propwatch.errors import InputNotFoundError, ModelError
from propwatch.models.cascade import Cascade
from propwatch.models.modelfile import FORMAT_VERSION, load_model, read_model_meta, save_model
from propwatch.models.presets import PRESETS, Design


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
    np.testing.assert_array_equal(loaded.family_model_.coef, fitted.family_model_.coef)
    assert loaded.trim_windows == fitted.trim_windows == 50
    np.testing.assert_array_equal(loaded.healthy_trim_, fitted.healthy_trim_)


def test_file_holds_no_pickle(model_path) -> None:
    with zipfile.ZipFile(model_path) as z:
        names = set(z.namelist())
        assert names == {"model.json", "arrays.npz"}
        with np.load(io.BytesIO(z.read("arrays.npz")), allow_pickle=False) as npz:
            assert all(npz[k].dtype != object for k in npz.files)  # loads without pickle
    meta = read_model_meta(model_path)
    assert meta["format_version"] == FORMAT_VERSION == 12 and meta["feature_config"]["extractor"] == "fast"


def test_other_version_is_refused(model_path, tmp_path) -> None:
    meta = read_model_meta(model_path)
    meta["format_version"] = 99
    bad = _rewrite(model_path, tmp_path / "v99.pwm", "model.json", json.dumps(meta).encode())
    with pytest.raises(ModelError, match="format version 99"):
        load_model(bad)


def _as_format(src: Path, dst: Path, version: int, flags: dict) -> Path:
    """A copy of a format-7 model file written as format ``version`` would have held it: the
    design as the flags of ``params`` (those the format had), no healthy trim before format 6, no
    family stage."""
    meta = read_model_meta(src)
    meta["format_version"] = version
    del meta["params"]["design"]
    meta.pop("family_model", None)
    meta["params"].update(flags)
    if version < 6:
        del meta["healthy_trim"]
    return _rewrite(src, dst, "model.json", json.dumps(meta).encode())


def _same_predictions(a, b, flight) -> None:
    pa, pb = a.predict(flight), b.predict(flight)
    for k in ("type_probs", "cut_sum_mm", "rotor_probs"):
        np.testing.assert_array_equal(getattr(pa, k), getattr(pb, k))


def test_version_2_files_still_load(fitted, model_path, sim, tmp_path) -> None:
    """Files of 0.2.0 (format 2) have no ``cross`` in their feature config: the paper's features."""
    meta = read_model_meta(model_path)
    flags = {"abs_trim": True, "log_energies": True, "mlp_members": 3, "log_classifiers": True, "trim_windows": 50}
    v6 = _as_format(model_path, tmp_path / "v6.pwm", 6, flags)
    meta = read_model_meta(v6)
    meta["format_version"] = 2
    del meta["feature_config"]["cross"]
    old = load_model(_rewrite(v6, tmp_path / "v2.pwm", "model.json", json.dumps(meta).encode()))
    assert not old.feature_config.cross and old.family_model_ is None and old.design.name == "default"
    without_family = copy.copy(fitted)
    without_family.family_model_ = None
    _same_predictions(old, without_family, sim("symmetric:20:20@3", 77))
    meta["format_version"] = 1
    with pytest.raises(ModelError, match="format version 1 .*reads versions 2, 3, 4, 5, 6, 7"):
        load_model(_rewrite(v6, tmp_path / "v1.pwm", "model.json", json.dumps(meta).encode()))


def test_version_3_files_are_the_paper_cascade(synth_campaign, model_path, tmp_path) -> None:
    """Files of 0.3.0 (format 3) have none of the design flags and one MLP a family directly
    under ``mlp/<family>/``: they load as the paper preset and predict as before. A file whose
    stages do not match its flags is refused."""
    paper = Cascade(preset="paper", epochs=5, max_per_cut=50).fit(synth_campaign)
    v3 = _as_format(save_model(paper, tmp_path / "paper.pwm"), tmp_path / "v3-meta.pwm", 3, {})
    with zipfile.ZipFile(v3) as z, np.load(io.BytesIO(z.read("arrays.npz"))) as npz:
        arrays = {k.replace("/0/", "/"): npz[k] for k in npz.files}  # format 3's MLP layout
    assert "mlp/sym_asym/w0" in arrays
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    old = load_model(_rewrite(v3, tmp_path / "v3.pwm", "arrays.npz", buf.getvalue()))
    assert old.design == paper.design and old.design.name == "paper"
    assert {len(m.members) for m in old.estimators_.values()} == {1}
    _same_predictions(old, paper, synth_campaign[4])
    # the default cascade's file called format 3: its stages take the additions' inputs
    with pytest.raises(ModelError, match=r"inconsistent: its type stage takes \[448\] inputs.* give 222"):
        load_model(_as_format(model_path, tmp_path / "v3-default.pwm", 3, {}))


def test_versions_4_to_6_map_their_flags_onto_blocks(synth_campaign, model_path, tmp_path) -> None:
    """Format 4 added the |trim| inputs, log band energies in the size stage and MLP members;
    5 log inputs to both SVMs (C 0.03); 6 the trim history. Each loads as the design its flags
    describe and predicts as the cascade it was written from."""
    v4_design = Design(
        "v4", ("bands", "torque_moments", "trim_size"), ("log_bands", "torque_moments", "trim_size"),
        ("bands", "cross", "torque_moments"), svm_c=0.1, mlp_members=3,
    )
    plain = {"abs_trim": True, "log_energies": True, "mlp_members": 3}
    cases = [
        (4, v4_design, plain),
        (5, "portable", {**plain, "log_classifiers": True}),
        (6, replace(PRESETS["default"], family_inputs=()), {**plain, "log_classifiers": True, "trim_windows": 50}),
    ]
    for version, preset, flags in cases:
        new = Cascade(preset=preset, epochs=5, max_per_cut=50).fit(synth_campaign)
        old = load_model(_as_format(save_model(new, tmp_path / f"{version}.pwm"), tmp_path / f"v{version}.pwm", version, flags))
        assert old.design.inputs("type") == new.design.inputs("type"), version
        assert (old.design.svm_c, old.trim_windows) == (new.design.svm_c, new.trim_windows)
        _same_predictions(old, new, synth_campaign[6])
    # a format-5 file (no trim history) whose stages take the history's inputs is refused
    flags = {**plain, "log_classifiers": True}
    with pytest.raises(ModelError, match=r"inconsistent: its type stage takes \[448\] inputs.* give 442"):
        load_model(_as_format(model_path, tmp_path / "v5-default.pwm", 5, flags))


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
    with pytest.raises(ModelError, match=r"array type/classes.npy is not numeric \(object\)"):
        load_model(bad)


def test_inconsistent_arrays_are_refused(model_path, tmp_path) -> None:
    with zipfile.ZipFile(model_path) as z, np.load(io.BytesIO(z.read("arrays.npz"))) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["type/coef"] = arrays["type/coef"][:, :, :5]
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with pytest.raises(ModelError, match="inconsistent"):
        load_model(_rewrite(model_path, tmp_path / "bad.pwm", "arrays.npz", buf.getvalue()))


def test_a_family_stage_that_does_not_fit_is_refused(model_path, tmp_path) -> None:
    """A family stage in a file whose design has none, one whose width is not its design's and
    one whose classes are not the model's damage families are each refused."""
    meta = read_model_meta(model_path)
    meta["params"]["design"]["family_inputs"] = []
    with pytest.raises(ModelError, match="family_model is not a flag of a cascade whose design has a family stage"):
        load_model(_rewrite(model_path, tmp_path / "no-stage.pwm", "model.json", json.dumps(meta).encode()))
    with zipfile.ZipFile(model_path) as z, np.load(io.BytesIO(z.read("arrays.npz"))) as npz:
        arrays = {k: npz[k] for k in npz.files}
    narrow = {k: arrays[k][..., :-3] for k in ("family/mean", "family/scale", "family/coef")}
    for change, match in (
        (narrow, r"inconsistent: its family stage takes \[\d+\] inputs"),
        ({"family/classes": arrays["family/classes"] - 1}, "family stage's classes are not damage families"),
    ):
        bad = {**arrays, **change}
        buf = io.BytesIO()
        np.savez(buf, **bad)
        with pytest.raises(ModelError, match=match):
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
