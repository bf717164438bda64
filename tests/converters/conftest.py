"""Fixtures for the converter tests: a 12 s piece of the real F450 flight as plain arrays."""

from __future__ import annotations

import numpy as np
import pytest
from pyulog import ULog

from conftest import data_file
from converters.writers import Signals

F450 = "ulog/f450_prop13_asym_0_15mm.ulg"
PIECE_S = (10.0, 22.0)  # seconds of the log used for the written fixtures


@pytest.fixture(scope="session")
def f450_ulog() -> ULog:
    return ULog(str(data_file(F450)))


@pytest.fixture(scope="session")
def signals(f450_ulog: ULog) -> Signals:
    """IMU, torque (vehicle_torque_setpoint) and thrust (actuator_controls_0 control[3]) of the
    real log in [10 s, 22 s), times in seconds from the log's start."""
    t0 = f450_ulog.start_timestamp
    sc = f450_ulog.get_dataset("sensor_combined").data
    tq = f450_ulog.get_dataset("vehicle_torque_setpoint").data
    ac = f450_ulog.get_dataset("actuator_controls_0").data
    t_imu = (sc["timestamp"] - t0) / 1e6
    t_cmd = (tq["timestamp"] - t0) / 1e6
    i = (t_imu >= PIECE_S[0]) & (t_imu < PIECE_S[1])
    j = (t_cmd >= PIECE_S[0]) & (t_cmd < PIECE_S[1])
    return Signals(
        t_imu=t_imu[i],
        acc=np.column_stack([sc[f"accelerometer_m_s2[{k}]"] for k in range(3)])[i].astype(np.float64),
        gyro=np.column_stack([sc[f"gyro_rad[{k}]"] for k in range(3)])[i].astype(np.float64),
        t_cmd=t_cmd[j],
        torque=np.column_stack([tq[f"xyz[{k}]"] for k in range(3)])[j].astype(np.float64),
        thrust=ac["control[3]"][j].astype(np.float64),  # same message count, stamps a few µs apart
    )
