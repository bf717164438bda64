"""The replay and scan commands, in-process through the entry point's run path."""

import json

import pytest
from mcap.reader import make_reader

from propwatch.flight import Flight
from propwatch.flightfile import write_flight

from tone_flights import tone_flight


@pytest.fixture(scope="module")
def flight_file(tmp_path_factory):
    return write_flight(tone_flight("asymmetric:0:15@1", seed=70, duration=8.0), tmp_path_factory.mktemp("f") / "f.mcap")


def one_error(code, err, *fragments):
    lines = [x for x in err.splitlines() if x.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), (code, err)
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def test_replay_prints_a_verdict_and_writes_outputs(cli, flight_file, tiny_model_file, tmp_path):
    jl, mc, rrd = tmp_path / "r.jsonl", tmp_path / "r.mcap", tmp_path / "r.rrd"
    code, out, err = cli(
        "replay", flight_file, "--model", tiny_model_file, "--speed", "max", "--jsonl", jl, "--mcap-out", mc, "--rrd", rrd
    )
    assert code == 0, err
    assert rrd.read_bytes()[:4] == b"RRF2"  # a Rerun recording (its content is tested in tests/viz)
    assert "rotor " in out and "damage, cut sum" in out and "first detected at" in out
    last = json.loads(jl.read_text().splitlines()[-1])
    assert last["kind"] == "summary" and last["verdict"] == "damaged"
    with mc.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["/propwatch/estimate"] == len(jl.read_text().splitlines()) - 2  # minus event, summary
    assert counts["/propwatch/event"] == 1 and counts["/imu"] == 8 * 222


def test_replay_bad_inputs_give_one_error_line_and_no_output(cli, flight_file, tiny_model_file, tmp_path):
    jl = tmp_path / "r.jsonl"
    one_error(*cli("replay", tmp_path / "missing.mcap", "--model", tiny_model_file, "--jsonl", jl)[::2], "missing.mcap")
    one_error(*cli("replay", flight_file, "--model", tmp_path / "none.pwm", "--jsonl", jl)[::2], "none.pwm")
    bad_model = tmp_path / "bad.pwm"
    bad_model.write_bytes(b"PK\x03\x04 not really a zip")
    one_error(*cli("replay", flight_file, "--model", bad_model, "--jsonl", jl)[::2], "bad.pwm")
    one_error(*cli("replay", flight_file, "--model", tiny_model_file, "--speed", "fast")[::2], "speed")
    one_error(*cli("replay", flight_file, "--model", tiny_model_file, "--start", "1", "--end", "1.5", "--jsonl", jl)[::2], "window")
    f = tone_flight("none", seed=71, duration=4.0)
    no_torque = write_flight(Flight(acc=f.acc, gyro=f.gyro, thrust=f.thrust), tmp_path / "no_torque.mcap")
    one_error(*cli("replay", no_torque, "--model", tiny_model_file, "--jsonl", jl)[::2], "torque")
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(flight_file.read_bytes()[:4000])
    one_error(*cli("replay", truncated, "--model", tiny_model_file, "--jsonl", jl)[::2], "truncated")
    notes = tmp_path / "notes.txt"
    notes.write_text("hello\n")
    one_error(*cli("replay", notes, "--model", tiny_model_file, "--jsonl", jl)[::2], "notes.txt")
    one_error(*cli("replay", flight_file, "--model", tiny_model_file, "--jsonl", notes / "r.jsonl")[::2], "notes.txt is a file, not a folder")
    one_error(*cli("replay", flight_file, "--model", tiny_model_file, "--jsonl", tmp_path)[::2], "is a folder")
    one_error(*cli("replay", flight_file, "--model", tiny_model_file, "--jsonl", flight_file)[::2], "is the input")
    one_error(*cli("replay", flight_file, "--model", tiny_model_file, "--rrd", tiny_model_file)[::2], "is the input")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.pwm", "no_torque.mcap", "notes.txt", "truncated.mcap"]


def test_scan_lists_rows_and_failures(cli, flight_file, tiny_model_file, tmp_path):
    (tmp_path / "junk.bin").write_bytes(b"\x00\x01junk")
    write_flight(tone_flight("none", seed=72, duration=6.0), tmp_path / "ok.mcap")
    report = tmp_path / "report.csv"
    code, out, err = cli("scan", flight_file, tmp_path, "--model", tiny_model_file, "--jobs", "1", "--csv", report)
    assert code == 0, err
    assert "2 analysed, 1 failed" in out and "failed: " in out and "junk.bin" in out
    lines = report.read_text().splitlines()
    assert len(lines) == 4 and lines[0].startswith("path,verdict,rotor")


def test_scan_where_nothing_can_be_read(cli, tiny_model_file, tmp_path):
    (tmp_path / "junk.bin").write_bytes(b"\x00junk")
    code, out, err = cli("scan", tmp_path, "--model", tiny_model_file, "--jobs", "1")
    one_error(code, err, "none of the 1 files")
    assert "failed: " in out
    one_error(*cli("scan", tmp_path / "nope", "--model", tiny_model_file)[::2], "nope")
