"""Format detection from content; the extension is only a hint."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from conftest import data_file
from converters.writers import uavfd_tables, write_uavfd_mat

from propwatch.converters import detect_format, read_log
from propwatch.errors import CorruptFileError, InputNotFoundError, UnsupportedFormatError
from propwatch.flightfile import write_flight
from propwatch.labels import DamageLabel

REAL = {
    "ulog/f450_prop13_asym_0_15mm.ulg": "ulog",
    "rosbag1/intel_aero_mavros_2018-07-18-17-07-09.bag": "rosbag",
    "tlog/arduplane_vtol_sitl.tlog": "tlog",
    "dataflash/arducopter_erle_7.BIN": "dataflash",
    "csv/f450_M2_H12_inertial.csv": "csv",
}


@pytest.mark.parametrize(("name", "fmt"), REAL.items())
def test_real_files(name, fmt):
    assert detect_format(data_file(name)) == fmt


@pytest.mark.parametrize(("name", "fmt"), REAL.items())
def test_content_wins_over_a_misleading_extension(tmp_path, name, fmt):
    renamed = tmp_path / "log.dat"
    renamed.symlink_to(data_file(name))
    assert detect_format(renamed) == fmt


def test_our_flight_files_and_uavfd_mat(tmp_path, signals):
    flight = read_log(data_file("ulog/px4_sitl_events.ulg"))
    path = write_flight(flight, tmp_path / "f.mcap")
    assert detect_format(path) == "mcap"
    back = read_log(path)
    assert back.source.format == "ulog" and len(back.acc) == len(flight.acc)
    assert back.label is None and read_log(path, label="none").label == DamageLabel.none()
    mat = write_uavfd_mat(tmp_path / "x.bin", uavfd_tables(signals, np.zeros((len(signals.t_imu), 4))))
    assert detect_format(mat) == "uavfd"


def test_text_dataflash_log_header(tmp_path):
    p = tmp_path / "00000001.log"
    p.write_text("FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n")
    assert detect_format(p) == "dataflash"


def test_unknown_empty_missing_and_mislabelled(tmp_path):
    (tmp_path / "a.xyz").write_bytes(b"\x00\x01\x02\x03" * 100)
    (tmp_path / "empty.ulg").write_bytes(b"")
    (tmp_path / "broken.ulg").write_bytes(b"\x00\x01\x02\x03" * 100)
    with pytest.raises(UnsupportedFormatError, match="unknown log format"):
        detect_format(tmp_path / "a.xyz")
    with pytest.raises(CorruptFileError, match="empty"):
        detect_format(tmp_path / "empty.ulg")
    with pytest.raises(CorruptFileError, match="not a ulog log"):
        detect_format(tmp_path / "broken.ulg")
    with pytest.raises(InputNotFoundError):
        detect_format(tmp_path / "nope.ulg")
    (tmp_path / "folder").mkdir()
    with pytest.raises(UnsupportedFormatError, match="not a ROS 2 bag"):
        detect_format(tmp_path / "folder")


def test_forced_format_mismatch_is_one_clear_error(tmp_path):
    shutil.copy(data_file("csv/carbonquad_M1_Hnominal_1000g_inertial.csv"), tmp_path / "x_inertial.csv")
    with pytest.raises(UnsupportedFormatError, match="not a PX4 ULog"):
        read_log(tmp_path / "x_inertial.csv", format="ulog")
    with pytest.raises(UnsupportedFormatError, match="unknown format 'xls'"):
        read_log(tmp_path / "x_inertial.csv", format="xls")
