"""The benchmark and check scripts parse: no test imports them (they run for minutes), so a
broken edit would otherwise surface only when someone next measures."""

from __future__ import annotations

from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).resolve().parents[1] / "benchmarks").glob("*.py"))


def test_there_are_scripts_to_check() -> None:
    assert len(SCRIPTS) >= 10


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_script_compiles(script: Path) -> None:
    compile(script.read_text(encoding="utf-8"), str(script), "exec")


def test_a_section_write_replaces_its_own_section_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(SCRIPTS[0].parent))
    import results_md

    path = tmp_path / "results.md"
    results_md.write_section(path, "zeta", "## z\nfirst")
    results_md.write_section(path, "alpha", "## a\nkept")
    results_md.write_section(path, "zeta", "## z\nsecond")
    text = path.read_text(encoding="utf-8")
    assert text.startswith(results_md.HEADER)
    assert "kept" in text and "second" in text and "first" not in text
    assert text.index("begin alpha") < text.index("begin zeta")  # sections in order of name
