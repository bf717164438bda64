"""PX4 ULog: the real logs, and ULogs rewritten by pyulog without topics or with bad timestamps."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from pyulog import ULog

from conftest import data_file
from converters.conftest import F450

from propwatch.converters import read_log
from propwatch.converters.ulog import read
from propwatch.errors import CorruptFileError, MissingSignalError, UnsupportedFormatError


@pytest.fixture(scope="module")
def f450():
    return read_log(data_file(F450))


def test_f450_imu_at_222_hz_for_74_to_75_s(f450):
    assert f450.source.format == "ulog"
    assert 222.0 <= f450.acc.rate_hz <= 222.8 and 222.0 <= f450.gyro.rate_hz <= 222.8
    assert 74.0 <= f450.duration <= 75.0
    assert len(f450.acc) == 16644


def test_f450_torque_and_thrust_equal_pyulog_arrays_at_the_same_timestamps(f450, f450_ulog):
    t0 = f450_ulog.start_timestamp
    tq = f450_ulog.get_dataset("vehicle_torque_setpoint").data
    ac = f450_ulog.get_dataset("actuator_controls_0").data
    np.testing.assert_array_equal(f450.torque.t, (tq["timestamp"] - t0) / 1e6)
    for k in range(3):
        np.testing.assert_array_equal(f450.torque.values[:, k], tq[f"xyz[{k}]"].astype(np.float64))
    np.testing.assert_array_equal(f450.thrust.t, (ac["timestamp"] - t0) / 1e6)
    np.testing.assert_array_equal(f450.thrust.values[:, 0], ac["control[3]"].astype(np.float64))
    sc = f450_ulog.get_dataset("sensor_combined").data
    np.testing.assert_array_equal(f450.acc.values[:, 2], sc["accelerometer_m_s2[2]"].astype(np.float64))
    assert f450.source.topics["torque"] == "vehicle_torque_setpoint"


def test_f450_records_filter_parameters_and_profile(f450):
    params = f450.metadata["parameters"]
    assert params["IMU_GYRO_CUTOFF"] == 40.0 and params["IMU_ACCEL_CUTOFF"] == 30.0
    assert params["SDLOG_PROFILE"] == 8 and params["SYS_AUTOSTART"] == 4011
    assert f450.warnings == ()  # 222 Hz IMU, commands at ~285 Hz


def test_sitl_log_newer_topics_low_rate_warning_and_motors():
    flight = read_log(data_file("ulog/px4_sitl_events.ulg"))
    u = ULog(str(data_file("ulog/px4_sitl_events.ulg")), ["vehicle_thrust_setpoint", "actuator_motors"])
    th = u.get_dataset("vehicle_thrust_setpoint").data
    np.testing.assert_array_equal(flight.thrust.values[:, 0], -th["xyz[2]"].astype(np.float64))
    assert flight.source.topics["torque"] == "vehicle_torque_setpoint"
    assert abs(flight.torque.rate_hz - 50.0) < 1.0 and abs(flight.acc.rate_hz - 250.0) < 1.0
    assert any("50.0 Hz" in w and "torque" in w for w in flight.warnings)
    assert any("SDLOG_PROFILE=131" in w for w in flight.warnings)
    # 4 motors used of actuator_motors' 12 (unused are NaN) -> PX4 quad-x numbering
    assert flight.motors.values.shape[1] == 4 and flight.vehicle.name == "px4-quad-x"
    m = u.get_dataset("actuator_motors").data
    np.testing.assert_allclose(flight.motors.values[:, 2], np.clip(m["control[2]"], 0, 1))
    assert flight.source.topics["attitude"] == "vehicle_attitude"
    np.testing.assert_allclose(np.linalg.norm(flight.attitude.values, axis=1), 1.0, atol=1e-6)


def test_old_topic_set_takes_torque_and_thrust_from_actuator_controls():
    flight = read_log(data_file("ulog/px4_cubeorange_small.ulg"))
    assert flight.source.topics["torque"] == flight.source.topics["thrust"] == "actuator_controls_0"
    assert abs(flight.acc.rate_hz - 200.0) < 1.0
    assert any("below the built-in F450 model's 222 Hz" in w for w in flight.warnings)


def _rewrite(tmp_path, keep):
    """The real log rewritten by pyulog with only the ``keep`` topics."""
    u = ULog(str(data_file(F450)), list(keep))
    path = tmp_path / "rewritten.ulg"
    u.write_ulog(str(path))
    return path


def _with_backwards_imu_stamp(tmp_path, sample: int):
    """The real log with sensor_combined sample ``sample`` stamped like sample ``sample - 100``.

    pyulog's writer sorts messages by time, so the stamp is patched in the file's bytes: the
    data message ('D', then msg_id) whose payload starts with that sample's timestamp.
    """
    raw = bytearray(data_file(F450).read_bytes())
    ts = ULog(str(data_file(F450)), ["sensor_combined"]).get_dataset("sensor_combined").data["timestamp"]
    old, new = struct.pack("<Q", int(ts[sample])), struct.pack("<Q", int(ts[sample - 100]))
    pos = raw.find(old)
    while pos >= 0:
        if raw[pos - 3] == ord("D"):
            trial = bytearray(raw)
            trial[pos : pos + 8] = new
            path = tmp_path / "backwards.ulg"
            path.write_bytes(bytes(trial))
            got = ULog(str(path), ["sensor_combined"]).get_dataset("sensor_combined").data["timestamp"]
            if got[sample] == ts[sample - 100]:
                return path
        pos = raw.find(old, pos + 1)
    raise AssertionError("sensor_combined message not found")


def test_log_without_imu_is_a_missing_signal(tmp_path):
    path = _rewrite(tmp_path, ["vehicle_torque_setpoint", "actuator_controls_0"])
    with pytest.raises(MissingSignalError, match="sensor_combined"):
        read(path)


def test_log_without_commands_converts_imu_only_with_a_warning(tmp_path):
    flight = read(_rewrite(tmp_path, ["sensor_combined"]))
    assert flight.torque is None and flight.thrust is None
    assert len(flight.acc) == 16644
    assert any("IMU only" in w for w in flight.warnings)


def test_timestamps_going_backwards_is_corrupt(tmp_path):
    with pytest.raises(CorruptFileError, match="backwards at sample 500"):
        read(_with_backwards_imu_stamp(tmp_path, 500))


def test_empty_truncated_and_wrong_files(tmp_path):
    real = data_file(F450).read_bytes()
    (tmp_path / "empty.ulg").write_bytes(b"")
    (tmp_path / "head.ulg").write_bytes(real[:3000])  # ends inside the definitions
    (tmp_path / "short.ulg").write_bytes(real[:10])
    (tmp_path / "text.ulg").write_text("not a log\n")
    with pytest.raises(CorruptFileError, match="empty"):
        read(tmp_path / "empty.ulg")
    with pytest.raises(MissingSignalError, match="sensor_combined"):
        read(tmp_path / "head.ulg")
    with pytest.raises(CorruptFileError, match="truncated"):
        read(tmp_path / "short.ulg")
    with pytest.raises(UnsupportedFormatError, match="not a PX4 ULog"):
        read(tmp_path / "text.ulg")


def test_truncated_mid_data_converts_the_intact_part(tmp_path):
    real = data_file(F450).read_bytes()
    (tmp_path / "half.ulg").write_bytes(real[: len(real) // 2])
    flight = read(tmp_path / "half.ulg")
    assert 20.0 < flight.duration < 50.0
    assert abs(flight.acc.rate_hz - 222.4) < 0.5
