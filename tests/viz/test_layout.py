"""What the viewer opens on: the moment, the verdict, readable spectra and an uncluttered layout."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from propwatch.viz import FlightRecording
from propwatch.viz import entities as ent
from propwatch.viz.blueprint import OPEN_S
from propwatch.viz.colors import damage_rgb, rotor_rgb

from .conftest import tone_flight
from .rrd import blueprint_components, read
from .test_recording import at

NS = 1e9
TABS, GRID = 1, 4  # ContainerBlueprint:container_kind


@pytest.fixture(scope="module")
def bp(replayed):
    return blueprint_components(replayed["rrd"])


@pytest.fixture(scope="module")
def rrd(replayed):
    return read(replayed["rrd"])


def first_declared(replayed) -> float:
    return next(ln["t"] for ln in replayed["lines"] if ln["kind"] == "event" and ln["event"] == "damage_declared")


def test_the_viewer_opens_at_the_first_damage_declared_on_flight_time(bp, replayed):
    panel = bp["/time_panel"]
    t, t0 = first_declared(replayed), replayed["flight"].t_start
    assert panel["TimePanelBlueprint:timeline"] == ent.TIMELINE
    events = read(replayed["rrd"])[ent.EVENTS]
    t_row = next(round(x * NS) for x, text in zip(events.times, events.columns["TextLog:text"]) if "DECLARED" in text[0])
    assert panel["TimePanelBlueprint:time_selection"]["min"] == t_row == round(t * NS)  # not a nanosecond before
    assert panel["TimePanelBlueprint:time_selection"]["max"] > t * NS
    assert panel["TimePanelBlueprint:play_state"] == 2 and panel["TimePanelBlueprint:loop_mode"] == 2  # playing, selection
    assert panel["TimePanelBlueprint:playback_speed"] == pytest.approx(max(1.0, (t - t0) / OPEN_S))
    assert len(blueprint_components.__globals__["RrdReader"](replayed["rrd"]).blueprints()) == 1


def test_a_flight_without_damage_opens_at_its_middle(tmp_path):
    flight = tone_flight("none", duration=4.0)
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight)
    rec.finish()
    sel = blueprint_components(tmp_path / "f.rrd")["/time_panel"]["TimePanelBlueprint:time_selection"]
    assert sel["min"] == pytest.approx((flight.t_start + flight.t_end) / 2 * NS, abs=1)


def test_estimate_plots_span_the_whole_flight(bp, replayed):
    flight = replayed["flight"]
    ranges = [c["TimeAxis:view_range"] for path, c in bp.items() if path.endswith("/TimeAxis")]
    assert len(ranges) == 3 + 5  # type, rotor, cut; four torque moments and the trim history
    for r in ranges:
        assert r["start"] == pytest.approx(flight.t_start * NS, abs=1) and r["end"] == pytest.approx(flight.t_end * NS, abs=1)


def test_the_verdict_follows_the_decision_layer_and_ends_with_the_summary(rrd, replayed):
    verdict = rrd[ent.VERDICT]
    assert verdict.static["TextDocument:media_type"] == ["text/markdown"]
    texts = verdict.latest("TextDocument:text")
    t_declared = first_declared(replayed)
    windows = [ln for ln in replayed["lines"] if ln["kind"] == "estimate"]
    before = [at(texts, w["t"])[0] for w in windows if w["t"] < t_declared - 1e-6]
    assert before and all(s.startswith("**healthy**") for s in before)
    after = [at(texts, w["t"])[0] for w in windows if t_declared - 1e-6 <= w["t"] < t_declared + 0.5]
    assert after and all("DAMAGE DECLARED on rotor 1" in s for s in after), after
    assert "mm (" in after[-1] and "P(damage)" in after[-1]
    assert replayed["summary"].sentence() in verdict.column("TextDocument:text")[-1][0]


def test_the_verdict_and_the_flight_description_have_views(bp):
    views = {c.get("ViewBlueprint:space_origin"): c.get("ViewBlueprint:display_name") for c in bp.values()}
    assert views[ent.VERDICT] == "Verdict" and views[ent.FLIGHT_INFO] == "Flight"


def test_rotors_have_distinct_colours_the_same_in_every_view(rrd, replayed):
    from .rrd import signal

    probs = rrd[ent.ROTOR_PROBS].static["SeriesLines:colors"]
    motors = signal(rrd, replayed["flight"], "motors")[2]["SeriesLines:colors"][-4:]  # motors come last
    assert probs == motors
    rgb = rotor_rgb(4).astype(float)
    assert np.linalg.norm(rgb[0] - rgb[2]) > 150  # rotor 1 and 3 apart
    for c in rgb:  # none looks like the healthy green or the damaged red
        assert min(np.linalg.norm(c - damage_rgb(np.array([p])).astype(float)) for p in (0.0, 1.0)) > 100


def test_legend_names_are_short(rrd):
    assert rrd[ent.TYPE_PROBS].static["SeriesLines:names"] == ["none", "sym/asym", "longit."]
    assert rrd[ent.TORQUE_MOMENTS].static["SeriesLines:names"] == ["roll", "pitch", "yaw"] * 4


def test_the_cut_axis_stops_near_the_trained_range_which_is_drawn(bp, rrd, replayed):
    top = max(replayed["model"].trained_max_sum_mm.values())
    line = np.array(rrd[ent.CUT_TRAINED_MAX].column("Scalars:scalars")).ravel()
    np.testing.assert_allclose(line, np.full(len(line), top))
    windows = [ln["t"] for ln in replayed["lines"] if ln["kind"] == "estimate"]
    t = rrd[ent.CUT_TRAINED_MAX].t  # from the flight's start to the last window, not past it
    assert t[0] == pytest.approx(replayed["flight"].t_start) and t[-1] == pytest.approx(windows[-1], abs=1e-6)
    axes = [c["ScalarAxis:range"] for c in bp.values() if "ScalarAxis:range" in c]
    assert [0.0, pytest.approx(1.3 * top)] in [list(r) for r in axes]


def test_no_grid_has_an_empty_cell_and_torque_statistics_share_one_tab_view(bp):
    grids = [c for c in bp.values() if c.get("ContainerBlueprint:container_kind") == GRID]
    assert grids
    for g in grids:
        assert len(g["ContainerBlueprint:contents"]) % g["ContainerBlueprint:grid_columns"] == 0
    tabs = [c for c in bp.values() if c.get("ContainerBlueprint:container_kind") == TABS]
    assert len(tabs) == 1 and len(tabs[0]["ContainerBlueprint:contents"]) == 5  # 4 moments + trim history


def _rotor_bars(tmp_path, flight, config) -> np.ndarray:
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight, config)
    rec.finish()
    return _marked(read(tmp_path / "f.rrd"))


def _marked(rrd) -> np.ndarray:
    """The frequencies the rotor bars mark (bars of non-zero height)."""
    static = rrd[ent.ROTOR_LINES].static
    at = np.array(static["BarChart:abscissa"][0]["buffer"])
    return at[np.array(static["BarChart:values"][0]["buffer"]) > 0]


def test_spectra_mark_the_measured_1_rev_line_and_its_harmonics(tmp_path, tiny_model):
    from propwatch.sim import sim_vehicle

    vehicle = sim_vehicle("f450")[0]
    flight = dataclasses.replace(tone_flight("none", duration=6.0), vehicle=vehicle)
    # the tone flight's rotors turn near 83.5 Hz, the F450's parameters say another hover speed
    bars = _rotor_bars(tmp_path, flight, tiny_model.feature_config)
    top = max(b[1] for b in tiny_model.feature_config.bands)
    assert bars[0] == pytest.approx(83.5, abs=0.6) and abs(bars[0] - vehicle.hover_rotor_hz) > 0.05
    np.testing.assert_allclose(bars, [k * bars[0] for k in range(1, len(bars) + 1)], rtol=1e-5)
    assert bars[-1] < top <= (len(bars) + 1) * bars[0]
    info = read(tmp_path / "f.rrd")[ent.FLIGHT_INFO].static["TextDocument:text"][0]
    assert f"{bars[0]:.1f} Hz (measured" in str(info)
    names = [c.get("ViewBlueprint:display_name") or "" for c in blueprint_components(tmp_path / "f.rrd").values()]
    assert f"Gyro bands Hz, 1/rev {bars[0]:.0f} white" in names


def test_without_a_1_rev_line_the_vehicle_parameters_mark_the_spectra(tmp_path, tiny_model):
    from propwatch.sim import sim_vehicle

    vehicle = sim_vehicle("f450")[0]
    flight = tone_flight("none", duration=6.0)
    rng = np.random.default_rng(3)
    noise = {s: dataclasses.replace(getattr(flight, s), values=rng.normal(0, 0.1, getattr(flight, s).values.shape))
             for s in ("acc", "gyro")}
    flight = dataclasses.replace(flight, vehicle=vehicle, **noise)
    bars = _rotor_bars(tmp_path, flight, tiny_model.feature_config)
    assert bars[0] == pytest.approx(vehicle.hover_rotor_hz, rel=1e-6)
    info = read(tmp_path / "f.rrd")[ent.FLIGHT_INFO].static["TextDocument:text"][0]
    assert "parameters' hover speed" in str(info)


def test_a_vehicle_without_rotor_parameters_gets_its_clearest_line_marked(rrd, replayed):
    bars = _marked(rrd)
    assert replayed["flight"].vehicle.hover_rotor_hz is None
    assert 83.0 < bars[0] < 90.0  # the tone flight's rotors (the damaged one a little faster)
    info = str(rrd[ent.FLIGHT_INFO].static["TextDocument:text"][0])
    assert "no rotor parameters" in info


def test_without_parameters_or_a_clear_line_there_is_no_marker(tmp_path, tiny_model):
    flight = tone_flight("none", duration=6.0)
    rng = np.random.default_rng(4)
    noise = {s: dataclasses.replace(getattr(flight, s), values=rng.normal(0, 0.1, getattr(flight, s).values.shape))
             for s in ("acc", "gyro")}
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(dataclasses.replace(flight, **noise), tiny_model.feature_config)
    rec.finish()
    assert ent.ROTOR_LINES not in read(tmp_path / "f.rrd")


def test_no_legend_covers_a_plot_the_titles_name_the_colours(bp):
    plots = [c for c in bp.values() if c.get("ViewBlueprint:class_identifier") in ("TimeSeries", "BarChart")]
    legends = {path: c for path, c in bp.items() if path.endswith("/PlotLegend")}
    assert len(legends) == len(plots) > 10
    assert all(c["PlotLegend:visible"] is False for c in legends.values())
    titles = [c.get("ViewBlueprint:display_name") for c in plots]
    assert "P(rotor damaged): 1 blue, 2 orange, 3 pink, 4 sky" in titles


def test_titles_show_whole_so_the_colour_keys_are_read(bp):
    from propwatch.viz.blueprint import GRID_TITLE_CHARS, PLOT_TITLE_CHARS, VEHICLE_TITLE

    plots = [c for c in bp.values() if c.get("ViewBlueprint:class_identifier") in ("TimeSeries", "BarChart", "Spatial2D")]
    in_grids = [c for c in plots if str(c.get("ViewBlueprint:space_origin")).startswith((ent.SIGNALS_ROOT, ent.SPECTRA_ROOT))]
    assert len(in_grids) == 4 + 4  # four raw plots and four spectra
    assert all(len(c["ViewBlueprint:display_name"]) <= GRID_TITLE_CHARS for c in in_grids)
    assert all(len(c["ViewBlueprint:display_name"]) <= PLOT_TITLE_CHARS for c in plots)
    assert len(VEHICLE_TITLE) <= PLOT_TITLE_CHARS + 10  # the left column is wider
    tabs = next(c for c in bp.values() if c.get("ContainerBlueprint:container_kind") == TABS)
    names = [bp[f"/view/{v.split('/')[-1]}"]["ViewBlueprint:display_name"] for v in tabs["ContainerBlueprint:contents"]]
    assert names[0] == "Torque mean: r red p green y blue"
    assert sum(map(len, names)) <= 80  # the tab strip shows every tab


def test_the_spectrogram_has_time_labels_and_a_frame_that_holds_every_label(bp, rrd, replayed):
    from propwatch.viz.spectra import time_ticks

    windows = [ln["t"] for ln in replayed["lines"] if ln["kind"] == "estimate"]
    time = rrd[ent.SPECTROGRAM_TIME].static
    x, labels = time_ticks(np.array(windows))
    assert time["Points2D:labels"] == labels and labels[:2] == ["2 s", "4 s"]  # a 10 s flight: every 2 s
    assert [p[0] for p in time["Points2D:positions"]] == pytest.approx(list(x))
    bounds = next(c["VisualBounds2D:range"] for c in bp.values() if "VisualBounds2D:range" in c)
    points = time["Points2D:positions"] + rrd[ent.SPECTROGRAM_LABELS].static["Points2D:positions"]
    for px, py in points:
        assert bounds["x_range"][0] < px < bounds["x_range"][1] and bounds["y_range"][0] < py < bounds["y_range"][1]


def test_time_ticks_are_round_seconds_at_most_eight():
    from propwatch.viz.spectra import time_ticks

    t = np.arange(1.15, 75.0, 0.144)
    x, labels = time_ticks(t)
    assert labels == ["10 s", "20 s", "30 s", "40 s", "50 s", "60 s", "70 s"]
    assert t[int(x[0])] >= 10.0 > t[int(x[0]) - 1]


def test_the_vehicle_is_drawn_without_its_heading_so_the_front_stays_up(tmp_path):
    from scipy.spatial.transform import Rotation

    from propwatch.flight import Stream

    flight = tone_flight("none", duration=2.0, motors=False)
    t = np.linspace(flight.t_start, flight.t_end, 101)
    euler = np.column_stack([np.linspace(0.0, 3.0, t.size), 0.2 * np.sin(t), -0.1 * np.cos(t)])  # yaw turns 3 rad
    xyzw = Rotation.from_euler("ZYX", euler).as_quat()
    flight = dataclasses.replace(flight, attitude=Stream(t, xyzw[:, [3, 0, 1, 2]]))
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight)
    rec.finish()
    shown = np.array([row[0] for row in read(tmp_path / "f.rrd")[ent.VEHICLE].column("Transform3D:quaternion")])
    step = round(50.0 / 25.0)  # the 50 Hz attitude thinned to 25 Hz
    assert len(shown) == len(t[::step])
    np.testing.assert_allclose(Rotation.from_quat(shown).as_euler("ZYX"), euler[::step] * [0, 1, 1], atol=1e-5)


@pytest.mark.parametrize("preset", ["paper-quad", "crazyflie"])
def test_the_camera_sits_behind_and_above_the_vehicle_at_a_distance_set_by_its_size(tmp_path, preset):
    from propwatch.vehicle import PRESETS
    from propwatch.viz.vehicle3d import extent

    vehicle = PRESETS[preset]
    flight = dataclasses.replace(tone_flight("none", duration=2.0), vehicle=vehicle)
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight)
    rec.finish()
    eye = next(c for p, c in blueprint_components(tmp_path / "f.rrd").items() if p.endswith("/EyeControls3D"))
    x, y, z = eye["EyeControls3D:position"]
    assert x < 0 and y == 0 and z < 0  # behind (FRD x forward) and above (z down)
    assert np.hypot(x, z) == pytest.approx(np.hypot(1.9, 1.5) * extent(vehicle), rel=1e-5)
    assert eye["EyeControls3D:look_target"] == [0.0, 0.0, 0.0] and eye["EyeControls3D:eye_up"] == [0.0, 0.0, -1.0]


def test_the_front_and_the_rotor_labels_read_on_light_and_dark_themes_and_scale_with_the_vehicle(rrd, replayed):
    from propwatch.viz.colors import pack_rgba
    from propwatch.viz.vehicle3d import extent, rotor_radius

    vehicle = replayed["flight"].vehicle
    nose = rrd[ent.NOSE].static
    mark = np.array([40, 120, 235])
    luminance = float(np.dot([0.2126, 0.7152, 0.0722], (mark / 255.0) ** 2.2))
    assert 3.5 < 0.92 / (luminance + 0.05) and 3.5 < (luminance + 0.05) / 0.065  # vs light and dark grey
    assert nose["Arrows3D:labels"] == ["FRONT"] and nose["Arrows3D:colors"] == [pack_rgba(mark)]
    assert nose["Arrows3D:vectors"][0][0] > np.max(vehicle.rotor_xy[:, 0]) + rotor_radius(vehicle)  # past the front discs
    assert nose["Arrows3D:radii"][0] == pytest.approx(0.025 * extent(vehicle), rel=1e-5)
    first = rrd[ent.ROTOR_LABELS].column("Points3D:labels")[0]
    assert first == ["1 ccw", "2 cw", "3 ccw", "4 cw"]
    assert rrd[ent.ROTOR_LABELS].column("Points3D:colors")[0] == [pack_rgba(mark)] * 4


def test_a_damage_declared_without_a_rotor_opens_the_recording_and_is_the_verdict(tmp_path, tiny_model):
    """Unfamiliar windows do not vote on rotor or type: the decision layer declares the damage
    without them. The recording opens there and the verdict says so, not "healthy"."""
    import math

    from propwatch.replay.events import Estimate, Event

    cfg = tiny_model.feature_config
    flight = tone_flight("asymmetric:0:15@1", duration=5.0)
    t, features = cfg.flight_features(flight)
    estimates = [
        Estimate(float(ti), i, {"none": 0.1, "sym_asym": 0.8, "longitudinal": 0.1}, math.nan, math.nan,
                 [0.4, 0.2, 0.2, 0.1], 1.0, f, unfamiliar=True)
        for i, (ti, f) in enumerate(zip(t, features))
    ]
    k = len(estimates) // 2
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight, cfg)
    rec.add_estimates(estimates[:k])
    rec.add_event(Event(estimates[k - 1].t, "damage_declared", None, None, None, None))
    rec.add_estimates(estimates[k:])
    rec.finish()
    sel = blueprint_components(tmp_path / "f.rrd")["/time_panel"]["TimePanelBlueprint:time_selection"]
    assert sel["min"] == round(estimates[k - 1].t * NS)
    texts = read(tmp_path / "f.rrd")[ent.VERDICT].latest("TextDocument:text")
    assert all(at(texts, e.t)[0].startswith("**DAMAGE DECLARED** at") for e in estimates[k:])
    assert all(at(texts, e.t)[0].startswith("**healthy**") for e in estimates[: k - 1])


PAPER_BANDS = tuple((1.0 + 5 * k, 6.0 + 5 * k) for k in range(21))


def test_frequency_rows_put_the_lowest_band_at_the_foot_of_each_block():
    from propwatch.viz.spectra import frequency_rows

    rows = frequency_rows(np.array([1.0, 3.5, 8.5, 106.0]), PAPER_BANDS)
    # 21 bands: 1 Hz is the foot (row 21), the first band's centre half a row up, the second's
    # centre one and a half, 106 Hz the block's top
    np.testing.assert_allclose(rows, [21.0, 20.5, 19.5, 0.0])


def test_the_spectrogram_ticks_the_rotor_lines_beside_every_block(tmp_path, tiny_model):
    from propwatch.sim import sim_vehicle
    from propwatch.viz.spectra import BLOCK_GAP, frequency_rows

    config = tiny_model.feature_config
    flight = dataclasses.replace(tone_flight("none", duration=6.0), vehicle=sim_vehicle("f450")[0])
    rec = FlightRecording(tmp_path / "f.rrd")
    rec.start(flight, config)
    windows = range(20)
    for w in windows:  # the frame is drawn around the windows the recording got
        rec._window_t.append(np.array([flight.t_start + 1.2 + 0.144 * w]))
        rec._energies.append(np.ones((1, config.n_bands, len(config.channels)), np.float32))
    rec.finish()
    rrd = read(tmp_path / "f.rrd")
    hz = _marked(rrd)[0]
    strips = rrd[ent.SPECTROGRAM_ROTOR].static["LineStrips2D:strips"]
    ys = sorted({round(float(s[0][1]), 3) for s in strips})
    top = config.bands[-1][1]
    harmonics = np.array([k * hz for k in range(1, 10) if k * hz < top])
    blocks = np.arange(len(config.channels))[:, None] * (config.n_bands + BLOCK_GAP)
    expected = np.sort(((blocks + frequency_rows(harmonics, config.bands)[None, :]) * rec._band_height).ravel())
    np.testing.assert_allclose(ys, expected, atol=2e-3)
    # right of the image (0 to one column per window), where no label is
    xs = np.array([[p[0] for p in s] for s in strips])
    assert np.all(xs.min(axis=1) >= len(windows)) and len(strips) == len(expected)


def test_the_spectra_axes_span_the_bands_before_the_first_window(rrd, replayed):
    """The rotor bars come with empty bars at the bands' ends, so a spectrum view holds the
    bands' range before any band energy is shown, not a zoom on the rotor line."""
    static = rrd[ent.ROTOR_LINES].static
    at = np.array(static["BarChart:abscissa"][0]["buffer"])
    heights = np.array(static["BarChart:values"][0]["buffer"])
    bands = replayed["model"].feature_config.bands
    assert at[0] == bands[0][0] and at[-1] == bands[-1][1] and heights[0] == heights[-1] == 0


def test_the_verdict_says_no_estimate_before_the_first_window(rrd, replayed):
    text = rrd[ent.VERDICT].latest("TextDocument:text")
    t0 = min(text)
    assert t0 == pytest.approx(replayed["flight"].t_start) and "no estimate yet" in str(text[t0])
