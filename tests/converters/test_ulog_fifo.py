"""PX4's high-rate IMU logging: the FIFO topics' raw samples, the highest-rate IMU by default,
``--imu`` to pick another, and which IMU the flight came from."""

from __future__ import annotations

import numpy as np
import pytest

from converters.writers import write_ulog
from propwatch.converters import read_log
from propwatch.errors import MissingSignalError

FIFO_FIELDS = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("uint32_t", "device_id"), ("float", "dt"),
               ("float", "scale"), ("uint8_t", "samples"), ("int16_t[32]", "x"), ("int16_t[32]", "y"), ("int16_t[32]", "z")]
COMBINED_FIELDS = [("uint64_t", "timestamp"), ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
                   ("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2")]


def _signal(t: np.ndarray) -> np.ndarray:
    """(N, 3): an 85 Hz line on x, 300 Hz on y, a constant on z (gravity for acc)."""
    return np.column_stack([np.sin(2 * np.pi * 85 * t), 0.5 * np.sin(2 * np.pi * 300 * t), np.full(t.size, -9.8)])


def _fifo_topic(n_msgs: int, per_msg: int, dt_us: float, scale: float) -> dict:
    last = (np.arange(n_msgs) + 1) * per_msg * dt_us  # timestamp_sample: the last sample of each message
    cols = {"timestamp": last.astype(np.uint64) + 100, "timestamp_sample": last.astype(np.uint64), "device_id": 1,
            "dt": dt_us, "scale": scale, "samples": per_msg}
    k = np.arange(per_msg)
    t = (last[:, None] - (per_msg - 1 - k[None, :]) * dt_us) / 1e6
    raw = np.rint(_signal(t.ravel()) / scale).reshape(n_msgs, per_msg, 3)
    for a, name in enumerate("xyz"):
        col = np.zeros((n_msgs, 32), dtype=np.int16)
        col[:, :per_msg] = raw[:, :, a]
        cols[name] = col
    return cols


@pytest.fixture
def fifo_log(tmp_path):
    n = 500  # 10 s of 20 samples per message at 1 kHz
    t = np.arange(0, 10.0, 1 / 250)
    combined = {"timestamp": (t * 1e6).astype(np.uint64) + 1000, "gyro_rad": _signal(t), "gyro_integral_dt": 4000,
                "accelerometer_timestamp_relative": 0, "accelerometer_m_s2": _signal(t)}
    return write_ulog(tmp_path / "fifo.ulg", {
        "sensor_combined": (COMBINED_FIELDS, combined),
        "sensor_gyro_fifo": (FIFO_FIELDS, _fifo_topic(n, 20, 1000.0, 1e-3)),
        "sensor_accel_fifo": (FIFO_FIELDS, _fifo_topic(n, 20, 1000.0, 1e-2)),
    })


def test_the_fifo_imu_is_read_sample_by_sample_and_preferred(fifo_log) -> None:
    flight = read_log(fifo_log)
    assert flight.metadata["imu"] == "fifo" and flight.source.topics["gyro"] == "sensor_gyro_fifo"
    assert abs(flight.gyro.nominal_rate_hz - 1000.0) < 1.0 and len(flight.gyro) == 500 * 20
    t = flight.gyro.t + flight.start_time * 0  # seconds from the log's start (0)
    np.testing.assert_allclose(flight.gyro.values, _signal(t), atol=1e-3)  # int16 with scale 1e-3
    np.testing.assert_allclose(flight.acc.values, _signal(flight.acc.t), atol=1e-2)


def test_imu_picks_another_and_a_missing_one_is_refused(fifo_log, tmp_path) -> None:
    combined = read_log(fifo_log, imu="combined")
    assert combined.metadata["imu"] == "combined" and abs(combined.gyro.nominal_rate_hz - 250.0) < 1.0
    only = write_ulog(tmp_path / "only.ulg", {"sensor_combined": (COMBINED_FIELDS, {
        "timestamp": np.arange(1, 501, dtype=np.uint64) * 4000, "gyro_rad": np.zeros((500, 3)), "gyro_integral_dt": 4000,
        "accelerometer_timestamp_relative": 0, "accelerometer_m_s2": np.zeros((500, 3))})})
    assert read_log(only).metadata["imu"] == "combined"
    with pytest.raises(MissingSignalError, match="no fifo IMU .*the log has combined"):
        read_log(only, imu="fifo")


def test_convert_imu_option(fifo_log, tmp_path) -> None:
    from cli_helpers import assert_one_error_line, propwatch

    from propwatch.flightfile import read_flight

    r = propwatch("convert", fifo_log, "-o", tmp_path / "c.mcap", "--imu", "combined")
    assert r.returncode == 0, r.stderr
    assert read_flight(tmp_path / "c.mcap").metadata["imu"] == "combined"
    assert_one_error_line(propwatch("convert", fifo_log, "-o", tmp_path / "x.mcap", "--imu", "imu9"), "unknown IMU 'imu9'")
    assert not (tmp_path / "x.mcap").exists()
