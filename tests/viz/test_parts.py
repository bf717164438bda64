"""The pieces of a recording: Arrow bar-chart column, attitude, colours, spectrogram, moments."""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr

from propwatch.flight import Flight, Stream
from propwatch.vehicle import PRESETS
from propwatch.viz.arrow import TensorRows
from propwatch.viz.colors import damage_rgb, pack_rgba, viridis_rgb
from propwatch.viz.spectra import BLOCK_GAP, PALETTE, band_layout, spectrogram_levels, standardised_moments
from propwatch.viz.vehicle3d import attitude, rotor_centers, rotor_radius


def test_tensor_rows_equal_rerun_per_row_conversion():
    values = np.random.default_rng(0).random((7, 21)).astype(np.float32)
    expected = pa.concat_arrays(
        [rr.components.TensorDataBatch(rr.encodings.TensorData(array=v)).as_arrow_array() for v in values]
    )
    assert TensorRows(values).as_arrow_array().equals(expected)


def test_tensor_rows_refuse_other_shapes():
    with pytest.raises(ValueError, match=r"\(W, n\)"):
        TensorRows(np.zeros(5))


def _flight(gyro: np.ndarray, t: np.ndarray, att: Stream | None = None) -> Flight:
    return Flight(acc=Stream(t, np.zeros((t.size, 3))), gyro=Stream(t, gyro), attitude=att)


def test_attitude_integrates_the_gyro_when_the_log_has_none():
    fs = 200.0
    t = np.arange(int(2 * fs) + 1) / fs  # 2 s
    rate = np.tile([0.0, 0.0, 0.5], (t.size, 1))  # 0.5 rad/s yaw: 1 rad after 2 s
    ts, q, origin = attitude(_flight(rate, t))
    assert origin == "integrated gyro"
    assert ts[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(q[-1], [0.0, 0.0, math.sin(0.5), math.cos(0.5)], atol=1e-5)  # x, y, z, w


def test_attitude_uses_the_log_quaternion_reordered_to_xyzw():
    t = np.arange(100) / 50.0
    wxyz = np.tile([math.cos(0.2), math.sin(0.2), 0.0, 0.0], (t.size, 1))
    _, q, origin = attitude(_flight(np.zeros((t.size, 3)), t, Stream(t, wxyz)))
    assert origin == "log"
    np.testing.assert_allclose(q[0], [math.sin(0.2), 0.0, 0.0, math.cos(0.2)], atol=1e-6)


def test_attitude_is_thinned_to_about_25_hz():
    t = np.arange(2220) / 222.0
    ts, q, _ = attitude(_flight(np.zeros((t.size, 3)), t))
    assert len(ts) == -(-2220 // 9)  # every 9th sample: 24.7 Hz
    assert q.shape == (len(ts), 4)


def test_rotor_geometry_from_the_vehicle():
    v = PRESETS["paper-quad"]
    c = rotor_centers(v)
    np.testing.assert_allclose(c[:, :2], v.rotor_xy)
    assert np.all(c[:, 2] < 0)  # above the arms: up is -z in FRD
    spacing = 0.225 * math.sqrt(2)  # neighbouring rotors of a 450 mm quad
    assert rotor_radius(v) == pytest.approx(0.4 * spacing)


def test_damage_colours_run_green_amber_red():
    np.testing.assert_array_equal(damage_rgb(np.array([0.0, 0.5, 1.0])), [[46, 204, 113], [241, 196, 15], [231, 76, 60]])
    np.testing.assert_array_equal(damage_rgb(np.array([-1.0, np.nan, 2.0])), [[46, 204, 113], [46, 204, 113], [231, 76, 60]])
    assert pack_rgba(np.array([0x12, 0x34, 0x56])) == 0x123456FF


def test_spectrogram_puts_each_channel_in_its_block_low_bands_at_the_bottom():
    w, nb, c = 5, 4, 3
    e = np.zeros((w, nb, c), dtype=np.float32)
    e[:, 1, 2] = 1.0  # channel 2, band 1
    levels, step = spectrogram_levels(e)
    img = PALETTE[levels]
    assert step == 1
    assert img.shape == (c * nb + (c - 1) * BLOCK_GAP, w, 3)
    bright = img.sum(axis=2) == viridis_rgb(np.array(1.0)).sum()
    rows = np.flatnonzero(bright.all(axis=1))
    assert rows.tolist() == [2 * (nb + BLOCK_GAP) + (nb - 1 - 1)]


def test_spectrogram_of_a_long_flight_is_averaged_down():
    from propwatch.viz.spectra import MAX_SPECTROGRAM_COLUMNS

    e = np.ones((MAX_SPECTROGRAM_COLUMNS * 2 + 1, 2, 1), dtype=np.float32)
    levels, step = spectrogram_levels(e)
    img = PALETTE[levels]
    assert step == 3 and img.shape[1] == -(-(MAX_SPECTROGRAM_COLUMNS * 2 + 1) // 3)


def test_standardised_moments_of_known_values():
    stats = np.array([[[0.1, 4.0, 16.0, 48.0]]])  # mean, m2, m3, m4
    out = standardised_moments(stats)
    np.testing.assert_allclose(out[0, 0], [0.1, 4.0, 16.0 / 8.0, 48.0 / 16.0])
    assert np.isnan(standardised_moments(np.zeros((1, 1, 4)))[0, 0, 2])


def test_band_layout_puts_axes_side_by_side_inside_each_band():
    xs, width = band_layout(((1.0, 6.0), (6.0, 11.0)), 3)
    np.testing.assert_allclose([x[0] for x in xs], [3.5 - width, 3.5, 3.5 + width])
    assert 3 * width < 5.0


def _yaw_pitch_roll(q: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(q).as_euler("ZYX")


def test_heading_free_keeps_roll_and_pitch_and_takes_the_heading_out():
    from scipy.spatial.transform import Rotation

    from propwatch.viz.vehicle3d import heading_free

    euler = np.array([[1.2, 0.3, -0.2], [-2.9, -0.1, 0.4], [0.0, 0.0, 0.0]])  # yaw, pitch, roll
    q = Rotation.from_euler("ZYX", euler).as_quat()
    np.testing.assert_allclose(_yaw_pitch_roll(heading_free(q)), euler * [0, 1, 1], atol=1e-6)


def test_rotor_numbers_are_drawn_on_their_discs_in_seven_segments():
    from propwatch.viz.vehicle3d import ROTOR_HEIGHT, number_strokes

    v = PRESETS["paper-quad"]
    strips = number_strokes(v)
    assert len(strips) == 1 + 5 + 5 + 4  # the digits 1, 2, 3, 4
    c, r = rotor_centers(v), rotor_radius(v)
    for k, (start, end) in enumerate([(0, 1), (1, 6), (6, 11), (11, 15)]):
        pts = np.concatenate(strips[start:end])
        assert np.all(np.linalg.norm(pts[:, :2] - c[k, :2], axis=1) < r)  # inside rotor k+1's disc
        assert np.all(pts[:, 2] < -ROTOR_HEIGHT)  # above it
        assert np.ptp(pts[:, 0]) > 0.8 * r  # large: the digit is most of the disc tall


@pytest.mark.parametrize("preset", ["paper-quad", "hexa-x"])
def test_rotor_labels_sit_off_their_discs(preset):
    from propwatch.viz.vehicle3d import label_positions

    v = PRESETS[preset]
    d = np.linalg.norm(label_positions(v)[:, :2] - rotor_centers(v)[:, :2], axis=1)
    np.testing.assert_allclose(d, 1.6 * rotor_radius(v))
