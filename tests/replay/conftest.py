"""A small real cascade, fitted once per session on tone flights (fast settings)."""

from __future__ import annotations

import pytest

from .helpers import tone_flight

TRAIN = ("none", "none", "asymmetric:0:15@1", "asymmetric:0:10@2", "symmetric:10:10@3", "asymmetric:5:20@4")


@pytest.fixture(scope="session")
def tiny_model():
    from propwatch.models.cascade import Cascade

    flights = [tone_flight(lab, seed=i, duration=15.0) for i, lab in enumerate(TRAIN)]
    return Cascade(augment="none", epochs=30, max_per_class=150, max_per_cut=40).fit(flights)


@pytest.fixture(scope="session")
def tiny_model_file(tiny_model, tmp_path_factory):
    from propwatch.models.modelfile import save_model

    return save_model(tiny_model, tmp_path_factory.mktemp("model") / "tiny.pwm")


@pytest.fixture
def cli(monkeypatch, capsys):
    """Run ``propwatch ARGS`` in-process through ``propwatch.cli.run`` (the entry point's path:
    user errors -> one ``error:`` line, exit 2); returns (exit code, stdout, stderr)."""
    import sys

    from propwatch import cli as cli_module

    def run(*args):
        monkeypatch.setattr(sys, "argv", ["propwatch", *map(str, args)])
        try:
            cli_module.run()
            code = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        out = capsys.readouterr()
        return code, out.out, out.err

    return run
