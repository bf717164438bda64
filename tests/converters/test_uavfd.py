"""UAV-FD fixtures in the dataset's layout (.mat via scipy.io.savemat, and CSV tables)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from converters.writers import uavfd_tables, write_uavfd_csv, write_uavfd_mat

from propwatch.converters import detect_format, read_log
from propwatch.converters.uavfd import label_from_name, read
from propwatch.errors import CorruptFileError, MissingSignalError
from propwatch.labels import DamageLabel


@pytest.fixture(scope="module")
def commands(signals):
    """Smooth roll/pitch/yaw/thrust commands at the IMU times, inside the mixer's 0..1 range."""
    t = signals.t_imu
    return np.column_stack([0.05 * np.sin(2 * t), 0.04 * np.cos(3 * t), 0.03 * np.sin(t), 0.5 + 0.05 * np.sin(0.5 * t)])


@pytest.fixture(scope="module")
def tables(signals, commands):
    return uavfd_tables(signals, commands)


def _check(flight, signals, commands):
    assert flight.vehicle.name == "ardupilot-hexa-x" and flight.motors.values.shape[1] == 6
    np.testing.assert_allclose(flight.gyro.values, signals.gyro, atol=1e-8)
    np.testing.assert_allclose(flight.acc.values, signals.acc, atol=1e-6)
    # PWM (C9..C14) -> motors -> torque and thrust through the hexa mixer's pseudo-inverse
    np.testing.assert_allclose(flight.torque.values, commands[:, :3], atol=1e-6)
    np.testing.assert_allclose(flight.thrust.values[:, 0], commands[:, 3], atol=1e-6)
    assert flight.metadata["torque_source"] == "motors through the mixer pseudo-inverse"


def test_mat_fixture_follows_the_dataset_layout(tmp_path, tables):
    path = write_uavfd_mat(tmp_path / "FAULT_M3_10.mat", tables)
    mat = scipy.io.loadmat(str(path))
    assert mat["IMU_0"].shape[1] == 12 and mat["IMU_0_label"].shape == (1, 12)
    assert str(mat["IMU_0_label"][0, 3][0]) == "GyrX" and str(mat["RCOU_label"][0, 10][0]) == "C9"


def test_mat_converts_with_label_six_rotors_and_mixer_torques(tmp_path, tables, signals, commands):
    path = write_uavfd_mat(tmp_path / "FAULT_M3_10.mat", tables)
    assert detect_format(path) == "uavfd"
    flight = read_log(path)
    _check(flight, signals, commands)
    assert flight.label == DamageLabel.parse("asymmetric:severity=10%@3")


def test_csv_tables_convert_the_same(tmp_path, tables, signals, commands):
    paths = write_uavfd_csv(tmp_path, "NO_FAULT2", tables)
    for p in paths:  # naming any table of the flight reads them all
        assert detect_format(p) == "uavfd"
        flight = read_log(p)
        _check(flight, signals, commands)
        assert flight.label == DamageLabel.none()


def test_columns_are_selected_by_name_not_position(tmp_path, tables, signals, commands):
    cols, data = tables["IMU_0"]
    order = [0, 1, 2, 6, 7, 8, 3, 4, 5, 9, 10, 11]  # acc columns before gyro
    shuffled = {"IMU_0": ([cols[i] for i in order], data[:, order]), "RCOU": tables["RCOU"]}
    _check(read(write_uavfd_mat(tmp_path / "FAULT_M1_5.mat", shuffled)), signals, commands)


def test_labels_from_file_names_and_override(tmp_path, tables):
    assert label_from_name("NO_FAULT6") == DamageLabel.none()
    assert label_from_name("FAULT_M6_5") == DamageLabel("asymmetric", None, 6, 5.0, "%")
    assert label_from_name("flight_12") is None
    path = write_uavfd_mat(tmp_path / "FAULT_M2_5.mat", tables)
    assert read(path, label="none").label == DamageLabel.none()


def test_missing_tables_and_bad_files(tmp_path, tables):
    only_rcou = {"RCOU": tables["RCOU"]}
    with pytest.raises(MissingSignalError, match="no IMU"):
        read(write_uavfd_mat(tmp_path / "NO_FAULT1.mat", only_rcou))
    flight = read(write_uavfd_mat(tmp_path / "NO_FAULT3.mat", {"IMU_0": tables["IMU_0"]}))
    assert flight.torque is None and any("IMU only" in w for w in flight.warnings)
    scipy.io.savemat(str(tmp_path / "NO_FAULT4.mat"), {"IMU_0": tables["IMU_0"][1]})  # no IMU_0_label
    with pytest.raises(MissingSignalError, match="IMU_0_label"):
        read(tmp_path / "NO_FAULT4.mat")
    raw = (tmp_path / "NO_FAULT3.mat").read_bytes()
    (tmp_path / "cut.mat").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CorruptFileError, match="cannot read MATLAB"):
        read(tmp_path / "cut.mat")
    (tmp_path / "empty.mat").write_bytes(b"")
    with pytest.raises(CorruptFileError, match="empty"):
        read(tmp_path / "empty.mat")


def test_time_going_backwards(tmp_path, tables):
    cols, data = tables["IMU_0"]
    data = data.copy()
    data[50, 1] = data[40, 1]
    with pytest.raises(CorruptFileError, match="backwards at sample 50"):
        read(write_uavfd_mat(tmp_path / "NO_FAULT5.mat", {"IMU_0": (cols, data)}))
