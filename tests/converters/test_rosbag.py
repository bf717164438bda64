"""ROS bags: ROS 2 (sqlite3, MCAP) and ROS 1 bags written by rosbags from the real ULog's data,
and the real mavros bag."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from conftest import data_file
from converters.writers import write_ros1_bag, write_ros2_bag

from propwatch.converters import detect_format, read_log
from propwatch.converters.rosbag import read
from propwatch.errors import CorruptFileError, MissingSignalError


def _assert_same_signals(flight, s):
    """The bag's streams are the ULog piece's: FRD again, same times from the first sample."""
    t0 = min(s.t_imu[0], s.t_cmd[0])
    np.testing.assert_allclose(flight.acc.t, s.t_imu - t0, atol=2e-9)
    np.testing.assert_allclose(flight.acc.values, s.acc, rtol=0, atol=1e-12)
    np.testing.assert_allclose(flight.gyro.values, s.gyro, rtol=0, atol=1e-12)
    np.testing.assert_allclose(flight.torque.t, s.t_cmd - t0, atol=2e-9)
    np.testing.assert_allclose(flight.torque.values, s.torque, atol=1e-7)  # float32 in the message
    np.testing.assert_allclose(flight.thrust.values[:, 0], s.thrust, atol=1e-7)
    assert flight.acc.values[:, 2].mean() < -9.0  # FRD: gravity reads negative z at hover


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bag_round_trip_with_px4_messages(tmp_path, signals, storage):
    # px4_msgs are unknown to rosbags' stores: they decode from the definitions in the bag
    assert "px4_msgs/msg/VehicleTorqueSetpoint" not in get_typestore(Stores.ROS2_HUMBLE).types
    bag = write_ros2_bag(tmp_path / f"bag_{storage}", signals, storage)
    assert detect_format(bag) == "rosbag"
    flight = read_log(bag)
    _assert_same_signals(flight, signals)
    assert flight.source.topics["torque"] == "/fmu/out/vehicle_torque_setpoint"
    assert flight.attitude is None  # orientation covariance[0] = -1


def test_ros2_mcap_storage_file_alone(tmp_path, signals):
    bag = write_ros2_bag(tmp_path / "bag", signals, "mcap")
    (storage_file,) = bag.glob("*.mcap")
    assert detect_format(storage_file) == "rosbag"  # an MCAP without propwatch metadata
    _assert_same_signals(read_log(storage_file), signals)


def test_ros1_bag_round_trip_with_mavros_actuator_control(tmp_path, signals):
    bag = write_ros1_bag(tmp_path / "f.bag", signals)
    flight = read_log(bag)
    _assert_same_signals(flight, signals)
    assert flight.source.topics["torque"] == "/mavros/target_actuator_control"


def test_ros1_bag_without_bag_suffix(tmp_path, signals):
    bag = write_ros1_bag(tmp_path / "f.bag", signals)
    renamed = bag.rename(tmp_path / "recording.dat")
    assert detect_format(renamed) == "rosbag"
    _assert_same_signals(read(renamed), signals)


def test_real_mavros_bag_motor_pwm_through_the_mixer():
    flight = read_log(data_file("rosbag1/intel_aero_mavros_2018-07-18-17-07-09.bag"))
    assert abs(flight.acc.rate_hz - 89.0) < 1.0 and 17.0 < flight.duration < 17.5
    assert flight.vehicle.name == "px4-quad-x"
    # RCOut is 1190 µs on all four motors for the whole bag: 0.19 of 1000-2000 µs
    np.testing.assert_allclose(flight.motors.values, 0.19)
    np.testing.assert_allclose(flight.thrust.values, 0.19)
    np.testing.assert_allclose(flight.torque.values, 0.0, atol=1e-12)
    assert any("mixer pseudo-inverse" in w for w in flight.warnings)
    assert any("below the built-in F450 model's 222 Hz: train a model at this rate" in w for w in flight.warnings)  # 89 Hz
    # FLU -> FRD: at rest the accelerometer reads -g on z in FRD
    assert -10.5 < flight.acc.values[:50, 2].mean() < -9.0
    # attitude: FRD body -> NED world is a unit quaternion
    np.testing.assert_allclose(np.linalg.norm(flight.attitude.values, axis=1), 1.0, atol=1e-9)


def test_pwm_range_option_scales_motor_outputs():
    flight = read_log(data_file("rosbag1/intel_aero_mavros_2018-07-18-17-07-09.bag"), pwm_range="1100:1900")
    np.testing.assert_allclose(flight.motors.values, (1190 - 1100) / 800)


def test_imu_topic_option(tmp_path, signals):
    bag = write_ros2_bag(tmp_path / "bag", signals, "sqlite3", imu_topic="/drone/imu")
    assert read(bag, imu_topic="/drone/imu").source.topics["acc"] == "/drone/imu"
    with pytest.raises(MissingSignalError, match="no topic '/imu/data'"):
        read(bag, imu_topic="/imu/data")
    with pytest.raises(MissingSignalError, match="not sensor_msgs/msg/Imu"):
        read(bag, imu_topic="/fmu/out/vehicle_torque_setpoint")


def test_bag_without_imu(tmp_path, signals):
    bag = write_ros2_bag(tmp_path / "bag", signals, "sqlite3", imu=False)
    with pytest.raises(MissingSignalError, match="no sensor_msgs/msg/Imu topic"):
        read(bag)


def test_bag_without_commands_is_imu_only(tmp_path, signals):
    bag = write_ros1_bag(tmp_path / "f.bag", signals, commands="none")
    flight = read(bag)
    assert flight.torque is None and len(flight.acc) == len(signals.t_imu)
    assert any("IMU only" in w for w in flight.warnings)


def test_imu_stamps_going_backwards(tmp_path, signals):
    bag = write_ros1_bag(tmp_path / "f.bag", signals, reverse_imu_at=300)
    with pytest.raises(CorruptFileError, match="backwards at sample 300"):
        read(bag)


def test_empty_and_truncated_bags(tmp_path, signals):
    bag = write_ros1_bag(tmp_path / "f.bag", signals)
    raw = bag.read_bytes()
    (tmp_path / "empty.bag").write_bytes(b"")
    (tmp_path / "cut.bag").write_bytes(raw[: len(raw) // 3])
    (tmp_path / "head.bag").write_bytes(raw[:20])
    with pytest.raises(CorruptFileError, match="empty"):
        read(tmp_path / "empty.bag")
    for name in ("cut.bag", "head.bag"):
        with pytest.raises(CorruptFileError, match="cannot read the bag"):
            read(tmp_path / name)
    ros2 = write_ros2_bag(tmp_path / "r2", signals, "sqlite3")
    (db,) = ros2.glob("*.db3")
    db.write_bytes(db.read_bytes()[:4096])
    with pytest.raises(CorruptFileError):
        read(ros2)


def test_bag_to_flight_file_end_to_end(tmp_path, signals):
    from cli_helpers import propwatch

    from propwatch.flightfile import read_flight

    bag = write_ros2_bag(tmp_path / "bag", signals, "mcap")
    r = propwatch("convert", bag, "-o", tmp_path / "f.mcap", "--label", "asymmetric:0:15@1")
    assert r.returncode == 0, r.stderr
    flight = read_flight(tmp_path / "f.mcap")
    _assert_same_signals(flight, signals)
    assert str(flight.label) == "asymmetric:0:15@1" and flight.source.format == "rosbag"
