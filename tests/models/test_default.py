"""The default model's cache: where it lives, reuse, and recovery from a corrupt file."""

from __future__ import annotations

import numpy as np

from propwatch.models import default
from propwatch.models.modelfile import save_model


def test_default_model_lives_in_the_cache_folder(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path / "c"))
    assert default.default_model_path().parent == tmp_path / "c"
    assert default.default_model_path().suffix == ".pwm"


def test_cached_file_is_used_then_kept_in_memory(monkeypatch, tmp_path, fitted) -> None:
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path))
    monkeypatch.setattr(default, "_memory", {})
    save_model(fitted, default.default_model_path())

    def no_training(progress=None):  # noqa: ANN001, ANN202
        raise AssertionError("must not train when a cached model exists")

    monkeypatch.setattr(default, "train_default", no_training)
    a = default.default_model()
    assert a.families == fitted.families
    np.testing.assert_array_equal(a.type_model_.coef, fitted.type_model_.coef)
    assert default.default_model() is a


def test_corrupt_cache_is_retrained_and_rewritten(monkeypatch, tmp_path, fitted) -> None:
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path))
    monkeypatch.setattr(default, "_memory", {})
    path = default.default_model_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"garbage")
    calls = []
    monkeypatch.setattr(default, "train_default", lambda progress=None: calls.append(1) or fitted)
    assert default.default_model() is fitted and calls == [1]
    assert path.read_bytes()[:2] == b"PK"  # replaced by a real model file
