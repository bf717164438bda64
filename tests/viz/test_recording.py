"""The .rrd a replay writes, read back with rerun.chunk.RrdReader and checked against the replay."""

from __future__ import annotations

import math

import numpy as np
import pytest

from propwatch.labels import FAMILIES
from propwatch.viz import entities as ent
from propwatch.viz.colors import pack_rgba

from .rrd import blueprint_texts, read, signal


@pytest.fixture(scope="module")
def rrd(replayed):
    return read(replayed["rrd"])


def at(rows: dict[float, list], t: float) -> list:
    """The row logged at time t (nanosecond timestamps: the nearest key)."""
    key = min(rows, key=lambda x: abs(x - t))
    assert abs(key - t) < 1e-6
    return rows[key]


def estimate_lines(replayed) -> list[dict]:
    return [line for line in replayed["lines"] if line["kind"] == "estimate"]


def test_every_entity_exists(rrd, replayed):
    cfg = replayed["model"].feature_config
    expected = {
        ent.FLIGHT_INFO, ent.EVENTS, ent.WORLD, ent.VEHICLE, ent.ARMS, ent.NOSE, ent.ROTORS, ent.LOCATED,
        ent.ROTOR_NUMBERS, ent.ROTOR_LABELS,
        ent.TYPE_PROBS, ent.ROTOR_PROBS, ent.CUT_SUM, ent.CUT_DIFF,
        ent.SPECTROGRAM_IMAGE, ent.SPECTROGRAM_LABELS, ent.SPECTROGRAM_CURSOR,
        *(slot.entity for slot in ent.signal_slots(replayed["flight"].streams()).values()),
        *(ent.spectrum_entity(c) for c in cfg.channels),
        ent.TORQUE_MOMENTS,
    }
    assert expected <= set(rrd), sorted(expected - set(rrd))


def test_raw_series_have_one_row_per_sample_with_the_flight_values_in_float32(rrd, replayed):
    flight = replayed["flight"]
    for name, stream in flight.streams().items():
        t, rows, _ = signal(rrd, flight, name)
        assert rows.shape == stream.values.reshape(len(stream.t), -1).shape, name
        np.testing.assert_allclose(rows, stream.values.reshape(rows.shape), rtol=1e-6, atol=1e-30)
        np.testing.assert_array_equal(rows, stream.values.reshape(rows.shape).astype(np.float32))
        np.testing.assert_allclose(t, stream.t, atol=1e-9)  # ns resolution
    slot = ent.signal_slots(flight.streams())["motors"]
    names = signal(rrd, flight, "motors")[2]["SeriesLines:names"]
    assert names[slot.start : slot.start + slot.width] == ["motor 1", "motor 2", "motor 3", "motor 4"]


def test_signals_logged_at_the_same_instants_share_one_entity_and_each_plot_shows_its_own(tmp_path):
    import dataclasses

    from propwatch.flight import Stream
    from propwatch.viz import FlightRecording

    from .conftest import tone_flight
    from .rrd import blueprint_components

    flight = tone_flight("none", duration=2.0)
    later = {k: Stream(s.t + 0.001, s.values) for k, s in flight.streams().items() if k in ("torque", "thrust", "motors")}
    flight = dataclasses.replace(flight, **later)  # the commands logged 1 ms after the IMU
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight)
    rec.finish()
    got = read(tmp_path / "f.rrd")
    assert {e for e in got if e.startswith(ent.SIGNALS_ROOT)} == {"/signals/acc_gyro", "/signals/torque_thrust_motors"}
    for name, stream in flight.streams().items():
        t, values, _ = signal(got, flight, name)
        np.testing.assert_allclose(t, stream.t, atol=1e-9)
        np.testing.assert_allclose(values, stream.values.reshape(values.shape), rtol=1e-6)
    shown = [c["SeriesLines:visible_series"] for path, c in blueprint_components(tmp_path / "f.rrd").items()
             if "SeriesLines:visible_series" in c and "/signals/" in path]
    assert sorted(shown) == sorted([
        [True] * 3 + [False] * 3, [False] * 3 + [True] * 3,  # acc, gyro
        [True] * 3 + [False] * 5, [False] * 3 + [True] * 5,  # torque; thrust and motors
    ])


def _nan(v):
    return math.nan if v is None else v


def test_estimate_series_have_one_row_per_window_equal_to_the_json_lines(rrd, replayed):
    lines = estimate_lines(replayed)
    assert len(lines) > 10
    t = np.array([line["t"] for line in lines])
    types = rrd[ent.TYPE_PROBS]
    np.testing.assert_allclose(types.t, t, atol=1e-9)
    np.testing.assert_allclose(
        np.array(types.column("Scalars:scalars")), [[line["type_probs"][f] for f in FAMILIES] for line in lines]
    )
    np.testing.assert_allclose(
        np.array(rrd[ent.ROTOR_PROBS].column("Scalars:scalars")), [line["rotor_probs"] for line in lines]
    )
    for path, key in ((ent.CUT_SUM, "cut_sum_mm"), (ent.CUT_DIFF, "cut_diff_mm")):
        got = np.array(rrd[path].column("Scalars:scalars"))
        assert got.shape == (len(lines), 3)
        np.testing.assert_allclose(got[:, 0], [_nan(line[key]) for line in lines])
        finite = ~np.isnan(got[:, 0])
        assert np.all(got[finite, 1] <= got[finite, 0] + 1e-9) or np.all(got[finite, 1] <= got[finite, 2])
    for path in [ent.ROTORS, ent.SPECTROGRAM_CURSOR, *(ent.spectrum_entity(c) for c in ("acc_x", "thrust"))]:
        assert len(rrd[path].t) >= len(lines), path


def test_spectra_are_the_model_band_energies(rrd, replayed):
    cfg = replayed["model"].feature_config
    flight = replayed["flight"]
    _, features = cfg.flight_features(flight)  # same windows as the replay (stride-aligned from the start)
    bars = rrd[ent.spectrum_entity("gyro_z")].column("BarChart:values")
    assert len(bars) == features.shape[0]
    k = cfg.channels.index("gyro_z")
    got = np.array([row[0]["buffer"] for row in bars])
    assert bars[0][0]["shape"] == [cfg.n_bands]
    expected = cfg.band_energies(features)[:, :, k]
    np.testing.assert_allclose(got, expected, rtol=1e-3, atol=1e-6)  # float16 bars: three digits


def test_rotor_colours_follow_the_damage_probabilities(rrd, replayed):
    lines = estimate_lines(replayed)
    colors = rrd[ent.ROTORS].latest("Cylinders3D:colors")
    assert len(colors) == len(lines) + 1  # plus the healthy look at the start
    for line in lines:
        row = at(colors, line["t"])
        damage = np.array(line["rotor_probs"])  # P(rotor k damaged), summing to P(damage)
        green = np.array([(c >> 16) & 0xFF for c in row])
        # the map runs green -> amber -> red: its green channel falls as the probability rises
        order = np.argsort(damage)
        assert np.all(np.diff(green[order]) <= 1), (damage, green)


def declared_rotor_at(replayed, t: float) -> int | None:
    """The rotor declared damaged at time t by the replay's events (None when none is)."""
    rotor = None
    for line in replayed["lines"]:
        if line["kind"] == "event" and line["t"] <= t + 1e-9:
            rotor = line["rotor"] if line["event"] == "damage_declared" else None
    return rotor


def latest_at(rows: dict[float, list], t: float) -> list:
    """What the viewer shows at t: the row logged last at or before t."""
    return rows[max(k for k in rows if k <= t + 1e-9)]


def test_the_declared_rotor_is_ringed_pinned_and_labelled_in_red_between_its_events(rrd, replayed):
    lines = estimate_lines(replayed)
    labels = rrd[ent.ROTOR_LABELS].latest("Points3D:labels")
    label_colors = rrd[ent.ROTOR_LABELS].latest("Points3D:colors")
    marks = rrd[ent.LOCATED].latest("LineStrips3D:strips")
    events = [line["t"] for line in replayed["lines"] if line["kind"] == "event"]
    assert sorted(labels) == sorted(marks) == pytest.approx([replayed["flight"].t_start, *events], abs=1e-9)  # at changes
    states = [declared_rotor_at(replayed, line["t"]) for line in lines]
    assert any(s is not None for s in states) and any(s is None for s in states), "fixture: healthy, then declared"
    red = pack_rgba(np.array([230, 50, 35]))
    for line, state in zip(lines, states):
        t = line["t"]
        names, strips, colors = latest_at(labels, t), latest_at(marks, t) or [], latest_at(label_colors, t)
        assert len(strips) == (2 if state is not None else 0), t  # the ring and the pin
        declared = [state == k + 1 for k in range(len(names))]
        assert [("DAMAGED" in n) for n in names] == declared, (t, names)
        assert [c == red for c in colors] == declared, t


def test_events_are_logged_at_warning_level(rrd, replayed):
    events = [line for line in replayed["lines"] if line["kind"] == "event"]
    e = rrd[ent.EVENTS]
    levels = [v[0] for v in e.column("TextLog:level")]
    texts = [v[0] for v in e.column("TextLog:text")]
    warn = [t for t, lv in zip(texts, levels) if lv == "WARN"]
    assert len(warn) == len(events)
    for ev, text in zip(events, warn):
        assert ("DAMAGE DECLARED" in text) == (ev["event"] == "damage_declared")
        if ev["rotor"] is not None:
            assert f"rotor {ev['rotor']}" in text
    assert texts[-1].startswith("summary: ") and replayed["summary"].sentence() in texts[-1]
    assert e.t[-1] == pytest.approx(estimate_lines(replayed)[-1]["t"], abs=1e-9)  # at the flight's end


def test_one_timeline_in_flight_seconds(replayed):
    from rerun.chunk import RrdReader

    timelines = {tl for c in RrdReader(replayed["rrd"]).stream() for tl in c.timeline_names}
    assert timelines == {ent.TIMELINE}


def test_default_blueprint_is_in_the_file(replayed):
    texts = blueprint_texts(replayed["rrd"])
    for view in ("Vehicle, front up (heading held): rotor colour = P(damaged)", "Events", "Verdict", "Flight",
                 "Type: none green, sym/asym red, longit. purple",
                 "Spectrogram 1-106 Hz upward; ticks: 1/rev 89 Hz",
                 "Acc m/s²: x red y green z blue",
                 "Acc bands Hz, 1/rev 89 white", "Torque statistics",
                 "Torque mean: r red p green y blue", "trim less healthy"):
        assert view in texts, view


def test_trim_history_is_the_models_one_window_per_row(rrd, replayed):
    """A model with a trim history (the tiny model has the default 50 windows): its running mean
    torque command less the healthy trim, one row per window, as a batch prediction gives it."""
    model = replayed["model"]
    assert model.uses_trim_history
    batch = model.predict(replayed["flight"]).trim
    e = rrd[ent.TRIM_HISTORY]
    np.testing.assert_allclose(e.t, [line["t"] for line in estimate_lines(replayed)], atol=1e-9)
    np.testing.assert_allclose(np.array(e.column("Scalars:scalars")), batch, rtol=1e-6, atol=1e-9)
    assert e.static["SeriesLines:names"] == ["roll", "pitch", "yaw"]


def read_palette_png(data: bytes) -> tuple[tuple[int, int], np.ndarray, np.ndarray]:
    """(width, height), palette (256, 3) and indices (height, width) of an unfiltered 8-bit
    palette PNG, as the recording writes it."""
    import struct
    import zlib

    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    chunks, pos = {}, 8
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        assert struct.unpack(">I", data[pos + 8 + n : pos + 12 + n])[0] == zlib.crc32(kind + body)
        chunks[kind] = chunks.get(kind, b"") + body
        pos += 12 + n
    w, h, depth, colour, _, _, _ = struct.unpack(">IIBBBBB", chunks[b"IHDR"])
    assert (depth, colour) == (8, 3)
    rows = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(h, w + 1)
    assert np.all(rows[:, 0] == 0)
    return (w, h), np.frombuffer(chunks[b"PLTE"], np.uint8).reshape(-1, 3), rows[:, 1:]


def test_spectrogram_covers_every_window_and_channel(rrd, replayed):
    cfg = replayed["model"].feature_config
    from propwatch.viz.spectra import PALETTE, spectrogram_levels

    image = rrd[ent.SPECTROGRAM_IMAGE].static
    assert image["EncodedImage:media_type"] == ["image/png"]
    size, palette, levels = read_palette_png(bytes(image["EncodedImage:blob"][0]))
    n_windows = len(estimate_lines(replayed))
    rows = len(cfg.channels) * (cfg.n_bands + 1) - 1
    assert size == (n_windows, rows)
    np.testing.assert_array_equal(palette, PALETTE)
    expected, _ = spectrogram_levels(cfg.band_energies(cfg.flight_features(replayed["flight"])[1]))
    assert np.mean(np.abs(levels.astype(int) - expected) <= 1) > 0.999  # the replay's windows, streamed
    labels = rrd[ent.SPECTROGRAM_LABELS].static["Points2D:labels"]
    assert labels == list(cfg.channels)
    cursor = rrd[ent.SPECTROGRAM_CURSOR].column("LineStrips2D:strips")
    assert [row[0][0][0] for row in cursor] == pytest.approx([i + 0.5 for i in range(n_windows)])


def test_a_flight_without_an_imu_is_viewable(tmp_path):
    """A log of motor outputs only (CrazyPAD's motor_data) gets a recording of what it has."""
    from propwatch.flight import Flight, Stream
    from propwatch.flightfile import write_flight
    from propwatch.viz.viewer import flight_rrd

    t = np.arange(400) / 100.0
    motors = np.column_stack([np.full(400, 0.5), np.full(400, 0.5), np.full(400, 0.7), np.full(400, 0.5)])
    src = write_flight(Flight(motors=Stream(t, motors), thrust=Stream(t, motors.mean(axis=1))), tmp_path / "m.mcap")
    entities = read(flight_rrd(src, tmp_path / "m.rrd"))
    assert len(entities[ent.signal_entity("thrust_motors")].t) == 400
    assert not any("acc" in e or "gyro" in e for e in entities)


def test_a_healthy_only_models_recording_has_no_rotor_stage(tmp_path):
    """A model fitted on healthy flights only: P(none), P(damaged); every rotor coloured by
    P(damage); a damage declared rings no rotor and labels none DAMAGED."""
    from propwatch.models.cascade import Cascade
    from propwatch.replay.engine import Replayer
    from propwatch.viz import RerunSink

    from .conftest import tone_flight

    model = Cascade().fit([tone_flight("none", seed=s, duration=20.0) for s in (1, 2, 3)])
    assert model.detection_only
    out = tmp_path / "h.rrd"
    summary = Replayer(tone_flight("asymmetric:0:15@1", seed=5, duration=8.0), model, speed="max",
                       sinks=[RerunSink(out)]).run()
    got = read(out)
    assert got[ent.TYPE_PROBS].static["SeriesLines:names"] == ["none", "damaged (type unknown)"]
    assert ent.ROTOR_PROBS not in got or "Scalars:scalars" not in got[ent.ROTOR_PROBS].columns
    p_damage = [row[1] for row in got[ent.TYPE_PROBS].column("Scalars:scalars")]
    colors = got[ent.ROTORS].column("Cylinders3D:colors")[1:]  # after the healthy look at the start
    assert len(colors) == len(p_damage) and all(len(set(row)) == 1 for row in colors)  # one colour for all rotors
    assert summary.verdict == "damaged"  # declared, yet no rotor is marked
    assert all(not row for row in got[ent.LOCATED].column("LineStrips3D:strips"))
    assert not any("DAMAGED" in label for row in got[ent.ROTOR_LABELS].column("Points3D:labels") for label in row)
    assert any("DAMAGE DECLARED" in row[0] for row in got[ent.VERDICT].column("TextDocument:text"))
    from .rrd import blueprint_components

    declared = next(t for t, row in zip(got[ent.EVENTS].times, got[ent.EVENTS].columns["TextLog:text"])
                    if "DECLARED" in row[0])
    sel = blueprint_components(out)["/time_panel"]["TimePanelBlueprint:time_selection"]
    assert sel["min"] == pytest.approx(declared * 1e9, abs=1)  # opens at the damage
