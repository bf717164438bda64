"""Shared fixtures: the real logs in ../shared/data (tests skip when it is absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real flight logs; skips the test when it is absent."""
    if not DATA.is_dir():
        pytest.skip(f"real flight logs not available: {DATA} is absent")
    return DATA


def data_file(relative: str) -> Path:
    """One real log by its path under ../shared/data; skips the test when it is absent."""
    path = DATA / relative
    if not path.is_file():
        pytest.skip(f"real flight log not available: {path} is absent")
    return path


@pytest.fixture(scope="session")
def tiny_model():
    """A small real Cascade fitted once per session on tone flights (see tests/tone_flights.py)."""
    from tone_flights import fit_tiny_model

    return fit_tiny_model()


@pytest.fixture(scope="session")
def tiny_model_file(tiny_model, tmp_path_factory):
    from propwatch.models.modelfile import save_model

    return save_model(tiny_model, tmp_path_factory.mktemp("model") / "tiny.pwm")
