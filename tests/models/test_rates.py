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


def _logged(fine, idx):
    """What a logger keeps of a ten-times-faster ``fine`` flight: its samples at indices ``idx``."""
    import dataclasses

    import numpy as np

    from propwatch.flight import Stream

    idx = np.unique(np.clip(idx, 0, len(fine.acc) - 1))
    return dataclasses.replace(fine, **{n: Stream(getattr(fine, n).t[idx], getattr(fine, n).values[idx])
                                        for n in ("acc", "gyro", "torque", "thrust")})


def test_jittered_flights_at_another_rate_are_read_at_their_nominal_rate_and_replay_like_batch() -> None:
    """A 180 Hz log with timing jitter (10 % of a period) and 5 % of its samples dropped keeps a
    nominal rate of 180 Hz (its mean rate is lower), so a 180 Hz model takes it; the resampler
    interpolates it onto the model's grid, the damage is still found, and a replay equals batch."""
    import numpy as np

    from propwatch.models.cascade import Cascade
    from propwatch.replay import FakeClock, Replayer

    train = [tone_flight(lab, seed=i, duration=10.0, fs=180.0)
             for i, lab in enumerate(("none", "none", "asymmetric:0:15@1", "asymmetric:0:10@2", "symmetric:20:20@3"))]
    model = Cascade(FeatureConfig.at_rate(slowest_rate(train, ("acc", "gyro"))), epochs=3, max_per_cut=100).fit(train)
    assert model.feature_config.fs == 180.0
    fine = tone_flight("asymmetric:0:15@1", seed=50, duration=12.0, fs=1800.0)
    rng = np.random.default_rng(0)
    base = np.arange(0, len(fine.acc), 10)
    keep = np.sort(rng.choice(base.size, int(base.size * 0.95), replace=False))
    jittered = _logged(fine, base[keep] + rng.integers(-1, 2, keep.size))
    assert jittered.acc.rate_hz < 172.0 and abs(jittered.acc.nominal_rate_hz - 180.0) < 0.5  # drops lower the mean
    p = model.predict(jittered)
    assert np.mean(p.family == 1) > 0.8 and np.mean(model.predict(_logged(fine, base)).family == 1) > 0.95

    class Keep:
        needs_samples = False

        def __init__(self):
            self.estimates = []

        def open(self, flight, model):
            pass

        def estimate(self, e):
            self.estimates.append(e)

        def event(self, e):
            pass

        def close(self, summary):
            pass

        def abort(self):
            pass

    keep_sink = Keep()
    Replayer(jittered, model, clock=FakeClock(), speed="max", sinks=[keep_sink]).run()
    assert len(keep_sink.estimates) == len(p)
    np.testing.assert_allclose([list(e.type_probs.values()) for e in keep_sink.estimates], p.type_probs, atol=1e-6)


def test_a_model_below_the_rotors_nyquist_says_it_rests_on_aliases(capsys, monkeypatch, tmp_path) -> None:
    """Simulated F450 flights logged at 100 Hz (1/rev near 83 Hz, above the 50 Hz Nyquist): the
    model trains at 100 Hz and says, in train's summary, info and a replay, that it sees the
    rotor lines aliased."""
    from propwatch.sim import campaign

    for i, f in enumerate(campaign("paper", rotors="1", duration=8.0, seed=0, extra_healthy=1, log_rate=100.0)):
        write_flight(f, tmp_path / "data" / f"f{i:02d}.mcap")
    model = tmp_path / "m.pwm"
    code, out, err = _cli(capsys, monkeypatch, "train", tmp_path / "data", "-o", model, "--epochs", "1")
    assert code == 0, err
    text = " ".join(out.split())
    assert "features at 100 Hz" in text and "lies above the Nyquist frequency of 100 Hz (50 Hz): it is seen aliased" in text
    code, out, _ = _cli(capsys, monkeypatch, "info", model)
    assert code == 0 and "seen aliased" in " ".join(out.split())
    flight = next((tmp_path / "data").glob("*.mcap"))
    code, out, err = _cli(capsys, monkeypatch, "replay", flight, "--model", model, "--speed", "max")
    assert code == 0 and "seen aliased" in " ".join(out.split()), err
