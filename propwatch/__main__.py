"""``python -m propwatch``: the command line."""

from propwatch.cli import run

run()
