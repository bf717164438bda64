"""Planning a batch: input -> output paths, folder scans, labels tables, time cuts."""

from __future__ import annotations

import pytest

from converters.writers import write_ros2_bag
from propwatch.converters.batch import Job, convert_many, load_labels, parse_time, plan
from propwatch.converters.discover import find_logs
from propwatch.errors import InputNotFoundError, InvalidValueError


def _touch(path, text="FMT, x\n"):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_folder_scan_mirrors_names_and_skips_companions(tmp_path, signals):
    src = tmp_path / "src"
    _touch(src / "a" / "one.ulg")
    _touch(src / "a" / "run_inertial.csv", "timestamp,accelerometer_m_s2_1\n")
    _touch(src / "a" / "run_cont.csv", "Time,control_1\n")  # read with run_inertial.csv
    _touch(src / "FAULT_M1_5_IMU_0.csv", "LineNo,TimeUS,GyrX\n")
    _touch(src / "FAULT_M1_5_RCOU.csv", "LineNo,TimeUS,C9\n")  # read with the IMU table
    _touch(src / "table.csv", "path,label\n")  # not a log layout
    _touch(src / "notes.log", "just text\n")  # .log that is not DataFlash
    _touch(src / "flight.log")  # DataFlash text log
    _touch(src / "README.md", "# hi\n")
    write_ros2_bag(src / "bags" / "run.2024", signals, "sqlite3", commands=False)
    jobs = plan([src], tmp_path / "out")
    got = {j.name: j.output.relative_to(tmp_path / "out").as_posix() for j in jobs}
    assert got == {
        "FAULT_M1_5_IMU_0.csv": "FAULT_M1_5_IMU_0.mcap",
        "a/one.ulg": "a/one.mcap",
        "a/run_inertial.csv": "a/run_inertial.mcap",
        "bags/run.2024": "bags/run.2024.mcap",
        "flight.log": "flight.mcap",
    }
    assert any(p.name == "table.csv" for p in find_logs(src, any_csv=True))


def test_single_input_to_a_file_or_a_folder(tmp_path, signals):
    f = _touch(tmp_path / "x.ulg")
    assert plan([f], tmp_path / "y.mcap") == [Job(f, tmp_path / "y.mcap", None, str(f))]
    assert plan([f], tmp_path / "outdir")[0].output == tmp_path / "outdir" / "x.mcap"
    bag = write_ros2_bag(tmp_path / "bag", signals, "mcap", commands=False)
    assert plan([bag], tmp_path / "b.mcap")[0].output == tmp_path / "b.mcap"
    g = _touch(tmp_path / "z.tlog")
    with pytest.raises(InvalidValueError, match="must be a folder"):
        plan([f, g], tmp_path / "y.mcap")


def test_plan_refuses_collisions_missing_inputs_and_self_overwrite(tmp_path):
    a, b = _touch(tmp_path / "a" / "f.ulg"), _touch(tmp_path / "b" / "f.tlog")
    with pytest.raises(InvalidValueError, match="would both be written"):
        plan([a, b], tmp_path / "out")
    with pytest.raises(InputNotFoundError, match="no such file or folder"):
        plan([tmp_path / "nope.ulg"], tmp_path / "out")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputNotFoundError, match="no logs found"):
        plan([tmp_path / "empty"], tmp_path / "out")
    m = _touch(tmp_path / "c.mcap")
    with pytest.raises(InvalidValueError, match="is the input .*c.mcap: it would be overwritten"):
        plan([m], m)
    (tmp_path / "link.mcap").hardlink_to(m)
    with pytest.raises(InvalidValueError, match="is the input"):
        plan([m], tmp_path / "link.mcap")


def test_labels_table(tmp_path):
    f = _touch(tmp_path / "logs" / "x.ulg")
    table = _touch(tmp_path / "labels.csv", "path,label\nlogs/x.ulg,asymmetric:0:15@1\ny.ulg,none\n")
    labels = load_labels(table)
    assert plan([f], tmp_path / "o.mcap", labels)[0].label == "asymmetric:0:15@1"
    assert labels["y.ulg"] == "none"
    _touch(table, "file,damage\nx.ulg,none\n")
    with pytest.raises(InvalidValueError, match="columns 'path' and 'label'"):
        load_labels(table)
    with pytest.raises(InputNotFoundError):
        load_labels(tmp_path / "nope.csv")


def test_parse_time_seconds_and_percent():
    class F:
        t_start, duration = 2.0, 100.0

    assert parse_time("12.5", F, 0.0) == 12.5
    assert parse_time("40%", F, 0.0) == 42.0
    assert parse_time(None, F, 7.0) == 7.0
    for bad in ("abc", "140%", "-5%"):
        with pytest.raises(InvalidValueError, match="bad time"):
            parse_time(bad, F, 0.0)


def test_convert_many_reports_each_failure_and_keeps_going(tmp_path):
    good = _touch(tmp_path / "g_inertial.csv", "timestamp,accelerometer_m_s2_1,accelerometer_m_s2_2,accelerometer_m_s2_3,gyro_rad_1,gyro_rad_2,gyro_rad_3\n"
                  + "".join(f"00:00:{i * 0.0045:09.6f},0,0,-9.8,0,0,0\n" for i in range(500)))
    bad = _touch(tmp_path / "b.ulg", "")
    jobs = plan([bad, good], tmp_path / "out")
    seen = []
    results = convert_many(jobs, workers=2, progress=lambda step, f: seen.append((step, f)))
    assert [r.ok for r in results] == [False, True] and seen == [("convert", 0.5), ("convert", 1.0)]
    assert "empty" in results[0].error
    assert (tmp_path / "out" / "g_inertial.mcap").is_file() and not (tmp_path / "out" / "b.mcap").exists()
    with pytest.raises(InvalidValueError, match="at least 1"):
        convert_many(jobs, workers=0)
