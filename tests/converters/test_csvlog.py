"""CSV exports: the paper authors' real PX4 exports, an inertial/cont pair, generic CSVs."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import data_file

from propwatch.converters import read_log
from propwatch.converters.csvlog import read
from propwatch.errors import CorruptFileError, InvalidValueError, MissingSignalError


def _clock(t: np.ndarray, base: float = 3600 * 5 + 60 * 59 + 50) -> list[str]:
    """HH:MM:SS.ffffff strings, starting just before 06:00:00 (so minutes and hours roll over)."""
    out = []
    for s in base + t:
        h, rem = divmod(s, 3600)
        m, sec = divmod(rem, 60)
        out.append(f"{int(h):02d}:{int(m):02d}:{sec:09.6f}")
    return out


def _num(x: float) -> str:
    return repr(float(x))  # shortest text that reads back to the same float


def _write_pair(folder, s, name="flight"):
    inertial = folder / f"{name}_inertial.csv"
    rows = ["timestamp,accelerometer_m_s2_1,accelerometer_m_s2_2,accelerometer_m_s2_3,gyro_rad_1,gyro_rad_2,gyro_rad_3"]
    rows += [",".join([c, *map(_num, a), *map(_num, g)]) for c, a, g in zip(_clock(s.t_imu), s.acc, s.gyro)]
    inertial.write_text("\n".join(rows) + "\n")
    cont = folder / f"{name}_cont.csv"
    rows = ["Time,control_1,control_2,control_3,control_4"]
    rows += [",".join([c, *map(_num, q), _num(f)]) for c, q, f in zip(_clock(s.t_cmd), s.torque, s.thrust)]
    cont.write_text("\n".join(rows) + "\n")
    return inertial, cont


@pytest.mark.parametrize(
    ("name", "rate", "duration"),
    [
        ("csv/f450_M2_H12_inertial.csv", 222.4, 134.3),
        ("csv/carbonquad_M1_Hnominal_1000g_inertial.csv", 215.9, 115.4),
        ("csv/carbonquad_M1_Hasymm164_1000g_inertial.csv", 215.9, 97.5),
    ],
)
def test_real_exports_convert_imu_only(name, rate, duration):
    path = data_file(name)
    flight = read_log(path)
    assert flight.source.format == "csv"
    assert flight.acc.rate_hz == pytest.approx(rate, abs=0.1)
    assert flight.duration == pytest.approx(duration, abs=0.1)
    assert flight.torque is None and any("IMU only" in w for w in flight.warnings)
    with open(path) as f:
        f.readline()
        first = f.readline().strip().split(",")
    np.testing.assert_array_equal(flight.acc.values[0], [float(x) for x in first[1:4]])
    np.testing.assert_array_equal(flight.gyro.values[0], [float(x) for x in first[4:7]])


def test_inertial_and_cont_pair_read_as_one_flight(tmp_path, signals):
    inertial, cont = _write_pair(tmp_path, signals)
    for named in (inertial, cont):
        flight = read_log(named)
        t0 = min(signals.t_imu[0], signals.t_cmd[0])
        np.testing.assert_allclose(flight.acc.t, signals.t_imu - t0, atol=2e-6)  # µs clock strings
        np.testing.assert_array_equal(flight.acc.values, signals.acc)
        np.testing.assert_array_equal(flight.torque.values, signals.torque)
        np.testing.assert_array_equal(flight.thrust.values[:, 0], signals.thrust)
        assert flight.source.topics["torque"] == cont.name


def test_cont_without_inertial_is_missing_imu(tmp_path, signals):
    inertial, cont = _write_pair(tmp_path, signals)
    inertial.unlink()
    with pytest.raises(MissingSignalError, match="IMU file flight_inertial.csv"):
        read(cont)


def test_generic_csv_with_column_mapping(tmp_path, signals):
    path = tmp_path / "export.csv"
    header = "time_us,ax,ay,az,gx,gy,gz,roll,pitch,yaw,thr"
    cmd = np.column_stack([np.interp(signals.t_imu, signals.t_cmd, signals.torque[:, k]) for k in range(3)])
    thr = np.interp(signals.t_imu, signals.t_cmd, signals.thrust)
    data = np.column_stack([np.round(signals.t_imu * 1e6), signals.acc, signals.gyro, cmd, thr])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")
    columns = "t=time_us:us,acc_x=ax,acc_y=ay,acc_z=az,gyro_x=gx,gyro_y=gy,gyro_z=gz,torque_roll=roll,torque_pitch=pitch,torque_yaw=yaw,thrust=thr"
    flight = read_log(path, columns=columns)
    np.testing.assert_array_equal(flight.gyro.values, signals.gyro)
    np.testing.assert_array_equal(flight.torque.values[:, 1], cmd[:, 1])
    assert flight.acc.rate_hz == pytest.approx(222.4, abs=0.5)
    with pytest.raises(MissingSignalError, match="not the paper's inertial CSV layout"):
        read(path)  # without --columns
    partial = read(path, columns="t=time_us:us,acc_z=az,gyro_x=gx,gyro_y=gy,gyro_z=gz")  # a partial IMU
    assert partial.absent_channels == ("acc_x", "acc_y") and np.all(np.isnan(partial.acc.values[:, :2]))
    np.testing.assert_array_equal(partial.acc.values[:, 2], signals.acc[:, 2])
    assert any("a partial IMU: the log has no acc_x, acc_y" in w for w in partial.warnings)
    with pytest.raises(InvalidValueError, match="must map at least one gyro axis"):
        read(path, columns="t=time_us:us,acc_x=ax,acc_y=ay,acc_z=az")
    with pytest.raises(InvalidValueError, match="only torque_roll"):
        read(path, columns=columns.split(",torque_pitch")[0])
    with pytest.raises(MissingSignalError, match="no column 'gyro_q'"):
        read(path, columns=columns.replace("gyro_z=gz", "gyro_z=gyro_q"))
    with pytest.raises(InvalidValueError, match="bad time unit"):
        read(path, columns=columns.replace(":us", ":fortnight"))


def test_bad_csv_files(tmp_path, signals):
    inertial, cont = _write_pair(tmp_path, signals)
    text = inertial.read_text()
    (tmp_path / "empty_inertial.csv").write_text("")
    (tmp_path / "cut_inertial.csv").write_text(text[: len(text) // 2])  # ends mid-line
    (tmp_path / "header_inertial.csv").write_text(text.splitlines()[0] + "\n")
    lines = text.splitlines()
    lines[100] = lines[100].replace(lines[100].split(",")[2], "n/a", 1)
    (tmp_path / "nan_inertial.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(CorruptFileError, match="empty"):
        read(tmp_path / "empty_inertial.csv")
    cut = read(tmp_path / "cut_inertial.csv")  # a log cut short converts, says so, and drops the partial row
    assert any("ends inside a row: truncated" in w for w in cut.warnings)
    assert len(cut.acc) == text[: len(text) // 2].count("\n") - 1
    with pytest.raises(CorruptFileError, match="no data rows"):
        read(tmp_path / "header_inertial.csv")
    with pytest.raises(CorruptFileError, match="line 101, column 'accelerometer_m_s2_2'"):
        read(tmp_path / "nan_inertial.csv")
    (tmp_path / "bin_inertial.csv").write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(CorruptFileError, match="not a text CSV"):
        read(tmp_path / "bin_inertial.csv")


def test_csv_timestamps_going_backwards(tmp_path, signals):
    inertial, _ = _write_pair(tmp_path, signals, name="back")
    lines = inertial.read_text().splitlines()
    lines[201], lines[202] = lines[202], lines[201]  # data rows 200 and 201 swapped: 201 steps back
    inertial.write_text("\n".join(lines) + "\n")
    with pytest.raises(CorruptFileError, match="backwards at sample 201"):
        read(inertial)
