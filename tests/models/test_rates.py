"""The model's rate and bands come from its training data: bands for any rate, the paper's at 222 Hz,
``train --rate`` and ``--bands``, and flights slower than the model refused naming both rates."""

from __future__ import annotations

import sys

import pytest

from propwatch import cli
from propwatch.errors import IncompatibleFlightError, InvalidValueError
from propwatch.flightfile import write_flight
from propwatch.models.features import FeatureConfig, bands_for, parse_bands, slowest_rate
from propwatch.models.modelfile import load_model

from tone_flights import tone_flight


def test_bands_reach_one_band_width_below_nyquist() -> None:
    paper = tuple((1.0 + 5 * k, 6.0 + 5 * k) for k in range(21))  # the published code's [1, 6) ... [101, 106)
    assert bands_for(222.0) == paper
    assert FeatureConfig.at_rate(222.0) == FeatureConfig() and FeatureConfig().n_features == 222
    for fs in (100.0, 180.0, 400.0, 1000.0):
        b = bands_for(fs)
        assert b[0] == (1.0, 6.0) and b[-1][1] <= fs / 2 - 5 < b[-1][1] + 5, fs
    low = FeatureConfig.at_rate(100.0)
    assert (low.window, low.stride, low.n_bands) == (115, 14, 8)  # the paper's 1.15 s and 144 ms
    assert parse_bands("10:50:10", 222.0) == ((10.0, 20.0), (20.0, 30.0), (30.0, 40.0), (40.0, 50.0))
    with pytest.raises(InvalidValueError, match="rate is too low"):
        bands_for(10.0)
    with pytest.raises(InvalidValueError, match="LOW:HIGH:WIDTH"):
        parse_bands("1-106", 222.0)
    with pytest.raises(InvalidValueError, match="high < fs/2"):
        FeatureConfig.at_rate(100.0, bands=parse_bands("1:80:5", 100.0))


def _cli(capsys, monkeypatch, *args) -> tuple[int, str, str]:
    monkeypatch.setattr(sys, "argv", ["propwatch", *map(str, args)])
    try:
        cli.run()
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def slow_flights(tmp_path_factory):
    """Tone flights logged at 180 Hz and at 150 Hz."""
    d = tmp_path_factory.mktemp("rates")
    for fs in (180.0, 150.0):
        for i, lab in enumerate(("none", "none", "asymmetric:0:15@1", "symmetric:20:20@2")):
            write_flight(tone_flight(lab, seed=i, duration=8.0, fs=fs), d / f"r{fs:g}" / f"f{i}.mcap")
    return d


def test_train_at_the_slowest_flights_rate(capsys, monkeypatch, slow_flights, tmp_path) -> None:
    model = tmp_path / "m.pwm"
    code, out, err = _cli(capsys, monkeypatch, "train", slow_flights / "r180", "-o", model, "--epochs", "2")
    assert code == 0, err
    m = load_model(model)
    assert m.feature_config.fs == 180.0 and m.feature_config.bands == bands_for(180.0)
    assert "features at 180 Hz" in " ".join(out.split())
    code, out, _ = _cli(capsys, monkeypatch, "info", model)
    assert code == 0 and "180 Hz, windows of 208 samples" in " ".join(out.split())
    flights = [tone_flight("none", fs=180.0), tone_flight("none", fs=150.0)]
    assert slowest_rate(flights, ("acc", "gyro")) == 150.0
    with pytest.raises(IncompatibleFlightError, match="150.0 Hz, too low for features at 180 Hz"):
        m.predict(flights[1])


def test_rate_and_band_options_are_checked(capsys, monkeypatch, slow_flights, tmp_path) -> None:
    out = tmp_path / "m.pwm"
    for args, fragment in (
        (("--rate", "180"), "150.0 Hz, too low for features at 180 Hz"),
        (("--rate", "fast"), "--rate must be auto or a number"),
        (("--rate", "8"), "rate is too low"),
        (("--bands", "1:150:5"), "high < fs/2"),
    ):
        code, _, err = _cli(capsys, monkeypatch, "train", slow_flights, "-o", out, "--epochs", "1", *args)
        lines = [x for x in err.splitlines() if x.strip()]
        assert code == 2 and len(lines) == 1 and fragment in lines[0], (args, err)
        assert not out.exists()
