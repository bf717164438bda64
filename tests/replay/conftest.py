"""Fixtures for the replay tests (the tiny real cascade lives in tests/conftest.py)."""

from __future__ import annotations

import pytest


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
