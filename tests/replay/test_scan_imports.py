"""`propwatch scan` imports what predicting needs: no filter design, training or viewer package
once the feature tables are cached (scipy.signal alone costs most of a short scan's start-up,
paid again by every worker of a scan)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from tone_flights import tone_flight

from propwatch.flightfile import write_flight

#: Modules (and their submodules) a scan with cached feature tables must not import.
HEAVY = (
    "torch", "sklearn", "scipy.signal", "scipy.sparse", "scipy.stats", "rerun",
    "propwatch.viz", "propwatch.demo", "propwatch.sim",
)
SCAN = """
import json, sys
from propwatch.cli import run
sys.argv = ["propwatch", "scan", *sys.argv[1:]]
try:
    run()
except SystemExit as exc:
    assert not exc.code, exc.code
from propwatch.models.default import default_model_path
default_model_path()  # the default model's cache key, which a scan without --model reads
print(json.dumps(sorted(sys.modules)))
"""


def test_scanning_with_cached_tables_imports_no_heavy_module(tmp_path, tiny_model_file) -> None:
    flight = write_flight(tone_flight("none", seed=63, duration=8.0), tmp_path / "f.mcap")
    env = {**os.environ, "PROPWATCH_CACHE": str(tmp_path / "cache")}
    runs = [
        subprocess.run(
            [sys.executable, "-c", SCAN, str(flight), "--model", str(tiny_model_file)],
            check=False,
            capture_output=True,
            text=True,
            timeout=120,
            env=env,
        )
        for _ in range(2)  # the first computes and caches the model's feature tables
    ]
    assert all(r.returncode == 0 for r in runs), runs[-1].stderr
    assert list((tmp_path / "cache").glob("features-*.npz"))
    first, second = (set(json.loads(r.stdout.splitlines()[-1])) for r in runs)
    assert "scipy.signal" in first  # the check sees the import where the tables are computed
    imported = sorted(m for m in second if any(m == h or m.startswith(h + ".") for h in HEAVY))
    assert not imported, f"a scan imports {', '.join(imported)}"
