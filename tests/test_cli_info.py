import json

import pytest
from mcap.writer import Writer

from cli_helpers import assert_one_error_line, propwatch
from test_flightfile import make_flight

from propwatch.flightfile import write_flight


def test_version():
    r = propwatch("--version")
    assert r.returncode == 0 and r.stdout.strip().startswith("propwatch 0.")


def test_info_json_reports_streams_rates_and_label(tmp_path):
    path = write_flight(make_flight(2221, fs=222.0, cmd_fs=50.0), tmp_path / "f.mcap")
    r = propwatch("info", path, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["label"] == "asymmetric:0:15@1"
    assert d["vehicle"] == "paper-quad" and d["rotors"] == 4
    assert d["streams"]["acc"]["samples"] == 2221
    assert abs(d["streams"]["acc"]["rate_hz"] - 222.0) < 0.01
    assert abs(d["streams"]["torque"]["rate_hz"] - 50.0) < 0.01
    assert abs(d["duration_s"] - 10.0) < 0.01
    assert d["warnings"] == ["torque logged at 50 Hz"]
    assert d["source"]["format"] == "ulog"


def test_info_table(tmp_path):
    path = write_flight(make_flight(500), tmp_path / "f.mcap")
    r = propwatch("info", path)
    assert r.returncode == 0, r.stderr
    assert "asymmetric:0:15@1" in r.stdout and "222.0" in r.stdout and "torque logged at 50 Hz" in r.stdout


def test_info_bad_inputs_give_one_error_line_and_write_nothing(tmp_path):
    before = set(tmp_path.iterdir())
    assert_one_error_line(propwatch("info", tmp_path / "missing.mcap"), "missing.mcap")
    notes = tmp_path / "notes.txt"
    notes.write_text("hello, not a log\n")
    assert_one_error_line(propwatch("info", notes), "notes.txt")
    good = write_flight(make_flight(3000), tmp_path / "good.mcap")
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(good.read_bytes()[:5000])
    assert_one_error_line(propwatch("info", truncated), "truncated")
    foreign = tmp_path / "foreign.mcap"
    with foreign.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        w.finish()
    assert_one_error_line(propwatch("info", foreign), "foreign.mcap")
    assert set(tmp_path.iterdir()) - before == {notes, good, truncated, foreign}


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (("info", "--bogus"), ("No such option: --bogus", "propwatch info --help")),
        (("nosuchcommand",), ("No such command", "propwatch --help")),
        (("train",), ("Missing argument", "propwatch train --help")),
        (("simulate", "-o", "out", "--duration", "abc"), ("--duration",)),
    ],
)
def test_bad_command_lines_give_one_error_line(tmp_path, args, fragments):
    """Usage errors (typer's vendored click raises its own exception classes) are user errors:
    exit 2 and one line, not an 'internal error'."""
    result = propwatch(*args, cwd=tmp_path)
    assert_one_error_line(result, *fragments)
    assert "internal error" not in result.stderr
    assert not any(tmp_path.iterdir())
