"""The cache folder and the arrays kept in it: computed once, read after, recomputed when the
file is damaged, and never needed (only faster) when the folder cannot be written."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from propwatch.cache import cache_dir, cached_arrays

SHAPES = {"a": (3,), "b": (4,)}


def test_cache_dir_follows_env(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"
    monkeypatch.delenv("PROPWATCH_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "propwatch"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/path")  # not absolute: ignored, as the XDG spec says
    assert cache_dir() == Path.home() / ".cache" / "propwatch"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache_dir() == Path.home() / ".cache" / "propwatch"


def _counting(calls: list[int], value: float):
    def compute() -> dict[str, np.ndarray]:
        calls.append(1)
        return {"a": np.full(3, value), "b": np.arange(4)}

    return compute


def test_arrays_are_computed_once_then_read(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path))
    calls: list[int] = []
    first = cached_arrays("t", {"k": 1}, _counting(calls, 2.0), SHAPES)
    second = cached_arrays("t", {"k": 1}, _counting(calls, 5.0), SHAPES)  # the stored arrays, not these
    assert calls == [1]
    np.testing.assert_array_equal(second["a"], first["a"])
    np.testing.assert_array_equal(second["b"], np.arange(4))
    cached_arrays("t", {"k": 2}, _counting(calls, 5.0), SHAPES)  # another key: another file
    assert calls == [1, 1]
    assert len(list(tmp_path.glob("t-*.npz"))) == 2


def test_a_damaged_file_is_computed_again_and_replaced(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path))
    calls: list[int] = []
    cached_arrays("t", {"k": 1}, _counting(calls, 2.0), SHAPES)
    (path,) = tmp_path.glob("t-*.npz")
    path.write_bytes(path.read_bytes()[:40])  # truncated
    again = cached_arrays("t", {"k": 1}, _counting(calls, 3.0), SHAPES)
    assert calls == [1, 1] and again["a"][0] == 3.0
    with np.load(path) as z:
        assert z["a"][0] == 3.0


def test_a_file_of_other_arrays_is_computed_again_and_replaced(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("PROPWATCH_CACHE", str(tmp_path))
    calls: list[int] = []
    cached_arrays("t", {"k": 1}, _counting(calls, 2.0), SHAPES)
    (path,) = tmp_path.glob("t-*.npz")
    np.savez(path, a=np.zeros(5), b=np.arange(4))  # a stale or foreign file under the name
    again = cached_arrays("t", {"k": 1}, _counting(calls, 3.0), SHAPES)
    assert calls == [1, 1] and again["a"].shape == (3,)
    with np.load(path) as z:
        assert z["a"].shape == (3,) and z["a"][0] == 3.0


def test_an_unwritable_cache_only_costs_the_computation(monkeypatch, tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be\n")
    monkeypatch.setenv("PROPWATCH_CACHE", str(blocker / "cache"))
    calls: list[int] = []
    out = cached_arrays("t", {"k": 1}, _counting(calls, 2.0), SHAPES)
    assert calls == [1] and out["a"][0] == 2.0
    assert list(tmp_path.iterdir()) == [blocker]
