"""`propwatch convert` through the real command line (subprocess)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_helpers import assert_one_error_line, propwatch
from conftest import data_file

from converters.conftest import F450
from converters.writers import uavfd_tables, write_uavfd_mat
from propwatch.flightfile import read_flight
from propwatch.labels import DamageLabel


def test_real_ulog_to_mcap_then_info(tmp_path, f450_ulog):
    out = tmp_path / "f450.mcap"
    r = propwatch("convert", data_file(F450), "-o", out, "--label", "asymmetric:0:15@1")
    assert r.returncode == 0, r.stderr
    info = propwatch("info", out, "--json")
    d = json.loads(info.stdout)
    assert 222.0 < d["streams"]["acc"]["rate_hz"] < 222.8 and 74.0 < d["duration_s"] < 75.0
    assert d["label"] == "asymmetric:0:15@1" and d["source"]["format"] == "ulog"
    flight = read_flight(out)
    tq = f450_ulog.get_dataset("vehicle_torque_setpoint").data
    np.testing.assert_array_equal(flight.torque.values[:, 0], tq["xyz[0]"].astype(np.float64))


def test_cut_by_percent_and_seconds(tmp_path):
    out = tmp_path / "cut.mcap"
    r = propwatch("convert", data_file(F450), "-o", out, "--start", "40%", "--end", "60%")
    assert r.returncode == 0, r.stderr
    f = read_flight(out)
    assert f.duration == pytest.approx(0.2 * 74.83, abs=0.05)
    r = propwatch("convert", data_file(F450), "-o", out, "--start", "10", "--end", "20.5")
    assert r.returncode == 0, r.stderr
    f = read_flight(out)
    assert 10.0 <= f.acc.t[0] < 10.01 and 20.49 < f.acc.t[-1] < 20.5


def test_batch_folder_jobs_2_table_and_failures(tmp_path, signals):
    src = tmp_path / "logs"
    (src / "px4").mkdir(parents=True)
    (src / "px4" / "sitl.ulg").symlink_to(data_file("ulog/px4_sitl_events.ulg"))
    (src / "px4" / "cube.ulg").symlink_to(data_file("ulog/px4_cubeorange_small.ulg"))
    (src / "px4" / "broken.ulg").write_bytes(b"ULog\x01\x12\x35\x01" + b"\x00" * 5)
    (src / "notes.txt").write_text("not a log")
    cmd = np.zeros((len(signals.t_imu), 4))
    cmd[:, 3] = 0.5
    write_uavfd_mat(src / "FAULT_M4_5.mat", uavfd_tables(signals, cmd))
    out = tmp_path / "mcap"
    r = propwatch("convert", src, "-o", out, "--jobs", "2")
    line = assert_one_error_line(r, "1 of 4 inputs failed")
    assert "broken.ulg" in r.stdout and "failed" in r.stdout and "3 converted, 1 failed" in r.stdout
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [
        "FAULT_M4_5.mcap", "px4", "px4/cube.mcap", "px4/sitl.mcap",
    ], line  # mirrors the input names; nothing for the broken file, no temp files left
    uav = read_flight(out / "FAULT_M4_5.mcap")
    assert uav.label == DamageLabel.parse("asymmetric:severity=5%@4") and uav.vehicle.n_rotors == 6


def test_labels_table_and_vehicle(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    (src / "a.ulg").symlink_to(data_file("ulog/px4_cubeorange_small.ulg"))
    (src / "b.ulg").symlink_to(data_file("ulog/px4_sitl_events.ulg"))
    table = tmp_path / "labels.csv"
    table.write_text("path,label\na.ulg,symmetric:10:10@2\nin/b.ulg,none\n")
    r = propwatch("convert", src, "-o", tmp_path / "out", "--labels", table, "--vehicle", "px4-quad-x")
    assert r.returncode == 0, r.stderr
    assert read_flight(tmp_path / "out" / "a.mcap").label == DamageLabel.parse("symmetric:10:10@2")
    b = read_flight(tmp_path / "out" / "b.mcap")
    assert b.label == DamageLabel.none() and b.vehicle.name == "px4-quad-x"
    table.write_text("path,label\na.ulg,broken:1\n")
    assert_one_error_line(propwatch("convert", src, "-o", tmp_path / "o2", "--labels", table), "labels.csv, line 2")
    assert not (tmp_path / "o2").exists()


@pytest.mark.parametrize(
    ("content", "fragments"),
    [
        (None, ("no such file or folder",)),
        (b"", ("empty",)),
        (b"this is a text file, not a log\n", ("not a ulog log",)),
        (b"ULog\x01\x12\x35\x01" + b"\x00" * 5, ("truncated",)),
    ],
)
def test_bad_single_input_one_error_line_no_output(tmp_path, content, fragments):
    src = tmp_path / "in.ulg"
    if content is not None:
        src.write_bytes(content)
    out = tmp_path / "out.mcap"
    assert_one_error_line(propwatch("convert", src, "-o", out), *fragments)
    assert list(tmp_path.iterdir()) == ([src] if content is not None else [])


def test_bad_options_one_error_line(tmp_path):
    assert_one_error_line(propwatch("convert", data_file(F450), "-o", tmp_path / "x.mcap", "--format", "xls"), "xls")
    assert_one_error_line(propwatch("convert", data_file(F450), "-o", tmp_path / "x.mcap", "--start", "abc"), "bad time")
    assert_one_error_line(propwatch("convert", data_file(F450), "-o", tmp_path / "x.mcap", "--label", "cut@9"), "bad damage label")
    assert not any(tmp_path.iterdir())


def test_low_rate_log_converts_with_warnings_on_stderr(tmp_path):
    out = tmp_path / "erle.mcap"
    r = propwatch("convert", data_file("dataflash/arducopter_erle_7.BIN"), "-o", out)
    assert r.returncode == 0, r.stderr
    assert "warning: IMU logged at 23.6 Hz: too low for spectral analysis" in r.stderr
    assert any("too low for spectral analysis" in w for w in read_flight(out).warnings)


@pytest.mark.parametrize(
    ("name", "content", "fragment"),
    [
        ("empty.bag", b"", "empty"),
        ("head.bag", b"#ROSBAG V2.0\nE\x00\x00\x00", "cannot read the bag"),
        ("cut.tlog", None, "MAVLink"),
        ("head.BIN", None, "no DataFlash messages"),
        ("FAULT_M1_5.mat", b"MATLAB 5.0 MAT-file" + b"\x00" * 150, "cannot read MATLAB"),
        ("cut_inertial.csv", b"timestamp,accelerometer_m_s2_1,accelerometer_m_s2_2\n00:00:01.0,1", "fields, the header has 3"),
    ],
)
def test_bad_input_of_each_format_one_error_line_no_output(tmp_path, name, content, fragment):
    if content is None:
        real = data_file("tlog/arduplane_vtol_sitl.tlog" if name.endswith("tlog") else "dataflash/arducopter_erle_7.BIN")
        content = real.read_bytes()[:30 if name.endswith("tlog") else 300]
    src = tmp_path / "in" / name
    src.parent.mkdir()
    src.write_bytes(content)
    assert_one_error_line(propwatch("convert", src, "-o", tmp_path / "out.mcap"), fragment)
    assert not (tmp_path / "out.mcap").exists() and not list(tmp_path.glob("*.tmp*"))
