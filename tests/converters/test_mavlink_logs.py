"""MAVLink .tlog (pymavlink's encoder) and ArduPilot DataFlash (binary layout) logs: the real ones,
fixtures built from the real ULog's data, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_file
from converters.writers import write_dataflash, write_tlog

from propwatch.converters import dataflash, detect_format, read_log, tlog
from propwatch.errors import CorruptFileError, MissingSignalError, UnsupportedFormatError

TLOG = "tlog/arduplane_vtol_sitl.tlog"
DATAFLASH = "dataflash/arducopter_erle_7.BIN"


def test_real_tlog_converts_with_low_rate_warning():
    flight = read_log(data_file(TLOG))
    assert flight.source.format == "tlog" and flight.source.topics["acc"] == "SCALED_IMU2"
    assert 3.0 < flight.acc.rate_hz < 5.0 and 200.0 < flight.duration < 215.0
    assert any("too low for spectral analysis" in w for w in flight.warnings)
    # one message arrived late over the link: sorted, not an error
    assert any("out of order" in w for w in flight.warnings)
    # SCALED_IMU2 is in mG: about -1000 mG on z -> -9.8 m/s^2
    assert -10.3 < np.median(flight.acc.values[:, 2]) < -9.3
    assert flight.start_time == pytest.approx(1533737161.9, abs=1.0)


def test_real_dataflash_converts_imu_rate_and_rcou():
    flight = read_log(data_file(DATAFLASH))
    assert flight.source.format == "dataflash"
    assert 23.0 < flight.acc.rate_hz < 24.5 and 100.0 < flight.duration < 130.0
    assert flight.source.topics["torque"] == "RATE.ROut/POut/YOut"
    assert 9.0 < flight.motors.rate_hz < 10.0 and flight.motors.values.shape[1] == 4
    assert any("too low for spectral analysis" in w for w in flight.warnings)
    assert flight.metadata["parameters"]["INS_GYRO_FILTER"] == 20.0
    assert -10.3 < np.median(flight.acc.values[:50, 2]) < -9.3


@pytest.mark.parametrize("imu", ["HIGHRES_IMU", "SCALED_IMU"])
def test_tlog_fixture_round_trip(tmp_path, signals, imu):
    path = write_tlog(tmp_path / "f.tlog", signals, imu=imu)
    assert detect_format(path) == "tlog"
    flight = tlog.read(path)
    t0 = min(signals.t_imu[0], signals.t_cmd[0])
    if imu == "HIGHRES_IMU":  # float32 SI units, µs times
        np.testing.assert_allclose(flight.acc.values, signals.acc, atol=1e-5)
        np.testing.assert_allclose(flight.acc.t, signals.t_imu - t0, atol=1e-6)
    else:  # integer mG and mrad/s, ms times
        np.testing.assert_allclose(flight.acc.values, signals.acc, atol=9.81e-3)
        np.testing.assert_allclose(flight.gyro.values, signals.gyro, atol=1e-3)
    np.testing.assert_allclose(flight.torque.values, signals.torque, atol=1e-6)
    np.testing.assert_allclose(flight.thrust.values[:, 0], signals.thrust, atol=1e-6)
    assert flight.source.topics["torque"] == "ACTUATOR_CONTROL_TARGET"


def test_tlog_raw_imu_of_an_unknown_autopilot_is_refused(tmp_path, signals):
    from pymavlink.dialects.v20 import ardupilotmega as mav

    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(tmp_path / "raw.tlog", "wb") as f:
        for i, t in enumerate(signals.t_imu[:50]):
            msg = enc.raw_imu_encode(int(t * 1e6), 1, 2, 1000, 3, 4, 5, 0, 0, 0) if i else enc.heartbeat_encode(2, 12, 0, 0, 0)
            f.write(int(1.7e15 + t * 1e6).to_bytes(8, "big") + msg.pack(enc))
    with pytest.raises(MissingSignalError, match="RAW_IMU"):
        tlog.read(tmp_path / "raw.tlog")


def test_tlog_ardupilot_raw_imu_is_in_mg_and_mrad_per_s(tmp_path, signals):
    from pymavlink.dialects.v20 import ardupilotmega as mav

    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(tmp_path / "raw.tlog", "wb") as f:
        f.write(int(1.7e15).to_bytes(8, "big") + enc.heartbeat_encode(2, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0).pack(enc))
        for t in signals.t_imu[:50]:
            msg = enc.raw_imu_encode(int(t * 1e6), 10, -20, -1000, 5, -6, 7, 0, 0, 0)
            f.write(int(1.7e15 + t * 1e6).to_bytes(8, "big") + msg.pack(enc))
    flight = tlog.read(tmp_path / "raw.tlog")
    np.testing.assert_allclose(flight.acc.values[0], np.array([10, -20, -1000]) * 9.80665e-3)
    np.testing.assert_allclose(flight.gyro.values[0], [0.005, -0.006, 0.007])


def test_tlog_without_imu_and_without_commands(tmp_path, signals):
    path = write_tlog(tmp_path / "imu_only.tlog", signals, commands=False)
    flight = tlog.read(path)
    assert flight.torque is None and any("IMU only" in w for w in flight.warnings)
    from pymavlink.dialects.v20 import ardupilotmega as mav

    enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(tmp_path / "no_imu.tlog", "wb") as f:
        for t in signals.t_imu[:20]:
            f.write(int(1.7e15 + t * 1e6).to_bytes(8, "big") + enc.heartbeat_encode(2, 3, 0, 0, 0).pack(enc))
    with pytest.raises(MissingSignalError, match="no IMU messages"):
        tlog.read(tmp_path / "no_imu.tlog")


def test_tlog_clock_jumping_back_is_corrupt(tmp_path, signals):
    # a reboot-like jump of 8 s, beyond the out-of-order tolerance
    path = write_tlog(tmp_path / "back.tlog", signals, commands=False, clock_back=(400, 8.0))
    with pytest.raises(CorruptFileError, match="backwards at sample 400"):
        tlog.read(path)


def test_tlog_empty_truncated_wrong(tmp_path, signals):
    (tmp_path / "empty.tlog").write_bytes(b"")
    (tmp_path / "head.tlog").write_bytes(data_file(TLOG).read_bytes()[:30])
    (tmp_path / "text.tlog").write_text("hello world, not mavlink\n")
    with pytest.raises(CorruptFileError, match="empty"):
        tlog.read(tmp_path / "empty.tlog")
    with pytest.raises(CorruptFileError):
        tlog.read(tmp_path / "head.tlog")
    with pytest.raises(UnsupportedFormatError, match="not a MAVLink"):
        tlog.read(tmp_path / "text.tlog")
    cut = write_tlog(tmp_path / "cut.tlog", signals)
    raw = cut.read_bytes()
    cut.write_bytes(raw[: len(raw) // 2 + 7])  # ends inside a frame
    flight = tlog.read(cut)
    assert 4.0 < flight.duration < 8.0


def test_dataflash_fixture_round_trip(tmp_path, signals):
    path = write_dataflash(tmp_path / "f.bin", signals)
    assert detect_format(path) == "dataflash"
    flight = dataflash.read(path)
    np.testing.assert_allclose(flight.gyro.values, signals.gyro, atol=1e-6)
    np.testing.assert_allclose(flight.acc.values, signals.acc, atol=1e-5)
    np.testing.assert_allclose(flight.torque.values, signals.torque, atol=1e-6)
    np.testing.assert_allclose(flight.thrust.values[:, 0], signals.thrust, atol=1e-6)
    assert flight.warnings == ()  # 222 Hz IMU: no rate warning


def test_dataflash_rcou_motors_to_torque_via_the_mixer(tmp_path, signals):
    from propwatch.vehicle import PRESETS

    quad = PRESETS["px4-quad-x"]
    cmd = np.column_stack([signals.torque, signals.thrust])
    motors = np.clip(cmd @ quad.mixer.T, 0.0, 1.0)
    pwm = np.column_stack([np.round(1000 + 1000 * motors), np.zeros((len(cmd), 10))])
    path = write_dataflash(tmp_path / "m.bin", signals, rate=False, rcou=pwm, t_rcou=signals.t_cmd)
    flight = dataflash.read(path)
    assert flight.vehicle.name == "px4-quad-x"
    ok = np.all((cmd @ quad.mixer.T > 0) & (cmd @ quad.mixer.T < 1), axis=1)  # unclipped samples
    np.testing.assert_allclose(flight.torque.values[ok], signals.torque[ok], atol=2e-3)  # 1 µs PWM steps
    np.testing.assert_allclose(flight.thrust.values[ok, 0], signals.thrust[ok], atol=2e-3)


def test_dataflash_without_imu_and_without_commands(tmp_path, signals):
    with pytest.raises(MissingSignalError, match="no IMU"):
        dataflash.read(write_dataflash(tmp_path / "a.bin", signals, imu=False))
    flight = dataflash.read(write_dataflash(tmp_path / "b.bin", signals, rate=False))
    assert flight.torque is None and any("IMU only" in w for w in flight.warnings)


def test_dataflash_time_going_backwards(tmp_path, signals):
    from dataclasses import replace

    t = signals.t_imu.copy()
    t[700] -= 1.0  # written in file order: the IMU's TimeUS steps back at sample 700
    path = write_dataflash(tmp_path / "u.bin", replace(signals, t_imu=t), rate=False, keep_order=True)
    with pytest.raises(CorruptFileError, match="backwards at sample 700"):
        dataflash.read(path)


def test_dataflash_empty_truncated_wrong(tmp_path, signals):
    (tmp_path / "empty.bin").write_bytes(b"")
    (tmp_path / "head.bin").write_bytes(data_file(DATAFLASH).read_bytes()[:300])
    (tmp_path / "text.bin").write_bytes(b"\x00\x01garbage" * 20)
    with pytest.raises(CorruptFileError, match="empty"):
        dataflash.read(tmp_path / "empty.bin")
    with pytest.raises(CorruptFileError, match="no DataFlash messages"):
        dataflash.read(tmp_path / "head.bin")
    with pytest.raises(UnsupportedFormatError, match="not an ArduPilot DataFlash"):
        dataflash.read(tmp_path / "text.bin")
    cut = data_file(DATAFLASH).read_bytes()
    (tmp_path / "cut.bin").write_bytes(cut[: len(cut) // 2 + 5])
    flight = dataflash.read(tmp_path / "cut.bin")
    assert 30.0 < flight.duration < 90.0
