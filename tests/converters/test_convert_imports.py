"""`propwatch convert` of a ULog imports what converting a ULog needs: no model, viewer or
simulator package, and no other format's reader (each costs start-up time on every convert)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from converters.writers import write_ulog

#: Modules (and their submodules) the convert path of a ULog must not import.
HEAVY = (
    "torch", "sklearn", "scipy", "rerun", "pymavlink", "rosbags", "numpy.ma", "pydantic",
    "propwatch.models", "propwatch.viz", "propwatch.replay", "propwatch.sim", "propwatch.demo",
    "propwatch.converters.rosbag", "propwatch.converters.tlog", "propwatch.converters.dataflash",
    "propwatch.converters.uavfd", "propwatch.converters.crazyflie", "propwatch.converters.csvlog",
)
COMBINED_FIELDS = [("uint64_t", "timestamp"), ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
                   ("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2")]
CONVERT = """
import json, sys
from propwatch.cli import run
sys.argv = ["propwatch", "convert", sys.argv[1], "-o", sys.argv[2]]
try:
    run()
except SystemExit as exc:
    assert not exc.code, exc.code
print(json.dumps(sorted(sys.modules)))
"""


def test_converting_a_ulog_imports_no_heavy_module(tmp_path) -> None:
    t = np.arange(1, 2001, dtype=np.uint64) * 4000  # 8 s at 250 Hz
    log = write_ulog(tmp_path / "tiny.ulg", {"sensor_combined": (COMBINED_FIELDS, {
        "timestamp": t, "gyro_rad": np.zeros((t.size, 3)), "gyro_integral_dt": 4000,
        "accelerometer_timestamp_relative": 0, "accelerometer_m_s2": np.tile([0.0, 0.0, -9.8], (t.size, 1))})})
    out = tmp_path / "tiny.mcap"
    r = subprocess.run([sys.executable, "-c", CONVERT, str(log), str(out)], check=False, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert out.is_file()
    modules = json.loads(r.stdout.splitlines()[-1])
    imported = [m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY)]
    assert not imported, f"the convert path imports {', '.join(imported)}"
