import io
import json
import math

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rich.console import Console

from propwatch.errors import InvalidValueError
from propwatch.flightfile import read_flight, write_flight
from propwatch.replay.decision import DecisionConfig, DecisionLayer
from propwatch.replay.sinks import ConsoleSink, JsonlSink, McapSink, Sink

from .helpers import estimate, irregular_flight

ESTIMATE_KEYS = {"kind", "t", "index", "type_probs", "cut_sum_mm", "cut_diff_mm", "rotor_probs", "latency_ms", "unfamiliar", "change"}
EVENT_KEYS = {"kind", "t", "event", "rotor", "family", "cut_sum_mm", "cut_diff_mm"}
SUMMARY_KEYS = {"kind", "verdict", "rotor", "family", "cut_sum_mm", "cut_sum_std", "cut_diff_mm", "cut_diff_std", "first_detected_s", "n_windows", "damaged_fraction", "cut_sum_trained_max_mm", "detection_only", "unfamiliar_fraction", "change", "from_unfamiliar"}


def drive(sink, flight, probs, model=None):
    """Feed estimates through a real decision layer into ``sink``, as the engine does."""
    layer = DecisionLayer(4, DecisionConfig(declare_windows=3, clear_windows=3))
    sink.open(flight, model)
    ests = []
    for i, p in enumerate(probs):
        e = estimate(1.15 + 0.144 * i, p, rotor=2, index=i, cut=(15.0, float("nan")) if i == 0 else (14.0, 13.0))
        ests.append(e)
        sink.estimate(e)
        for ev in layer.update(e):
            sink.event(ev)
    summary = layer.summary()
    sink.close(summary)
    return ests, layer.events, summary


def test_sinks_implement_the_protocol(tmp_path):
    for s in (JsonlSink(tmp_path / "a"), ConsoleSink(), McapSink(tmp_path / "b.mcap")):
        assert isinstance(s, Sink)


def test_jsonl_lines_and_keys(tmp_path):
    out = tmp_path / "r.jsonl"
    ests, events, summary = drive(JsonlSink(out), irregular_flight(3.0), [0.9] * 5 + [0.1] * 4)
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    kinds = [d["kind"] for d in lines]
    assert kinds == ["estimate"] * 3 + ["event"] + ["estimate"] * 5 + ["event"] + ["estimate"] + ["summary"]
    for d in lines:
        assert set(d) == {"estimate": ESTIMATE_KEYS, "event": EVENT_KEYS, "summary": SUMMARY_KEYS}[d["kind"]]
    first = lines[0]
    assert set(first["type_probs"]) == {"none", "sym_asym", "longitudinal"}
    assert first["t"] == pytest.approx(1.15) and first["cut_diff_mm"] is None  # NaN -> null
    assert first["rotor_probs"] == pytest.approx(ests[0].rotor_probs) and len(first["rotor_probs"]) == 4
    assert lines[3]["event"] == "damage_declared" and lines[3]["rotor"] == 2
    assert lines[9]["event"] == "damage_cleared"
    assert lines[-1]["verdict"] == summary.verdict and lines[-1]["first_detected_s"] == pytest.approx(1.15 + 0.288)
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left


def test_jsonl_abort_leaves_nothing(tmp_path):
    sink = JsonlSink(tmp_path / "r.jsonl")
    sink.open(irregular_flight(2.0), None)
    sink.estimate(estimate(1.0, 0.5))
    sink.abort()
    assert list(tmp_path.iterdir()) == []


def test_jsonl_into_a_new_folder_makes_it_and_removes_it_on_abort(tmp_path):
    sink = JsonlSink(tmp_path / "new" / "deeper" / "r.jsonl")
    sink.open(irregular_flight(2.0), None)
    sink.abort()
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "file").write_text("x")
    with pytest.raises(InvalidValueError, match="cannot write"):
        JsonlSink(tmp_path / "file" / "r.jsonl").open(irregular_flight(2.0), None)


def test_console_prints_events_and_a_verdict_table(tiny_model):
    buf = io.StringIO()
    sink = ConsoleSink(Console(file=buf, width=140, force_terminal=False), live=False)
    drive(sink, irregular_flight(2.0), [0.95] * 6, tiny_model)
    text = buf.getvalue()
    assert "0.29 s after the first window (stride 144 ms)" in text  # declared at the third window
    assert "damage declared: rotor 2" in text
    assert "replay summary" in text and "damaged" in text
    assert "rotor 2: asymmetric damage, cut sum 14.2 mm (std 0.4), difference 13.0 mm" in text


@pytest.mark.parametrize("cut,flagged", [(60.0, False), (120.0, True)])
def test_console_table_says_when_the_cut_is_beyond_the_training_range(tiny_model, cut, flagged):
    from propwatch.replay.events import Summary

    buf = io.StringIO()
    sink = ConsoleSink(Console(file=buf, width=160, force_terminal=False), live=False)
    sink.open(irregular_flight(2.0), tiny_model)
    sink.close(Summary("damaged", 2, "sym_asym", cut, 1.0, 10.0, 0.5, 1.2, 12, 0.8, cut_sum_trained_max_mm=80.0))
    text = buf.getvalue()
    assert f"{cut:.1f} mm (std 1.0)" in text
    assert ("above the 80 mm it was trained on" in text) is flagged


def read_mcap(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        counts: dict[str, int] = {}
        decoded: dict[str, list] = {"/propwatch/estimate": [], "/propwatch/event": []}
        for _, channel, message, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic in decoded:
                decoded[channel.topic].append((message.log_time, msg))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        profile = reader.get_header().profile
    return counts, decoded, meta, profile


@pytest.mark.parametrize("from_file", [True, False])
def test_mcap_copy_holds_flight_and_results(tmp_path, from_file):
    flight = irregular_flight(4.0)
    src = write_flight(flight, tmp_path / "f.mcap")
    out = tmp_path / "out.mcap"
    sink = McapSink(out, flight_file=src if from_file else None)
    assert sink.needs_samples is (not from_file)
    ests, events, summary = drive(sink, read_flight(src), [0.9] * 5)
    counts, decoded, meta, profile = read_mcap(out)
    src_counts, _, src_meta, _ = read_mcap(src)
    assert profile == "ros2"
    for topic, n in src_counts.items():
        assert counts[topic] == n
    assert counts["/propwatch/estimate"] == 5 and counts["/propwatch/event"] == 1
    assert meta["propwatch"] == src_meta["propwatch"]
    assert json.loads(meta["propwatch_replay"]["summary"])["verdict"] == "damaged"
    t0_ns = int(src_meta["propwatch"]["t0_ns"])
    for (log_ns, msg), e in zip(decoded["/propwatch/estimate"], ests):
        assert log_ns == t0_ns + round(e.t * 1e9)
        assert msg.p_none == pytest.approx(e.type_probs["none"]) and list(msg.rotor_probs) == pytest.approx(e.rotor_probs)
        assert (math.isnan(msg.cut_diff_mm) and math.isnan(e.cut_diff_mm)) or msg.cut_diff_mm == e.cut_diff_mm
    (_, ev), = decoded["/propwatch/event"]
    assert ev.event == "damage_declared" and ev.rotor == 2 and ev.family == "sym_asym"
    back = read_flight(out)  # still a propwatch flight file
    np.testing.assert_array_equal(back.gyro.values, read_flight(src).gyro.values)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.mcap", "out.mcap"]


def test_outputs_get_the_usual_permissions(tmp_path):
    import os
    import stat

    out = tmp_path / "r.jsonl"
    drive(JsonlSink(out), irregular_flight(2.0), [0.1])
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~umask
