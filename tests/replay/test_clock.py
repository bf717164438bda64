import pytest

from propwatch.errors import InvalidValueError
from propwatch.replay.clock import FakeClock, Pacer, RealClock, parse_speed


def test_fake_clock_jumps_forward_only():
    c = FakeClock(10.0)
    c.sleep_until(12.5)
    assert c.now() == 12.5
    c.sleep_until(11.0)  # in the past: no wait
    assert c.now() == 12.5 and c.waits == 1 and c.slept == pytest.approx(2.5)
    c.advance(0.25)
    assert c.now() == 12.75


@pytest.mark.parametrize("speed", [1.0, 4.0, 0.5])
def test_pacer_maps_log_time_to_wall_time(speed):
    c = FakeClock(100.0)
    p = Pacer(c, speed, t0=3.0)
    for t in (3.0, 3.144, 10.0, 65.5):
        p.wait(t)
        assert c.now() == pytest.approx(100.0 + (t - 3.0) / speed, abs=1e-9)


def test_pacer_does_not_accumulate_lateness():
    c = FakeClock(0.0)
    p = Pacer(c, 1.0, t0=0.0)
    p.wait(1.0)
    c.advance(0.3)  # processing took 0.3 s
    p.wait(2.0)
    assert c.now() == pytest.approx(2.0)  # the next target is absolute, not 1 s after the last


def test_pacer_at_max_speed_never_waits():
    c = FakeClock(5.0)
    p = Pacer(c, None, t0=0.0)
    for t in (1.0, 100.0, 1e6):
        p.wait(t)
    assert c.waits == 0 and c.now() == 5.0


def test_real_clock_sleeps_until_target():
    c = RealClock()
    target = c.now() + 0.02
    c.sleep_until(target)
    assert c.now() >= target


@pytest.mark.parametrize("text,value", [("max", None), ("MAX", None), ("1", 1.0), ("4", 4.0), ("0.5", 0.5), (2, 2.0), (None, None)])
def test_parse_speed(text, value):
    assert parse_speed(text) == value


@pytest.mark.parametrize("text", ["0", "-1", "fast", "inf", "nan", "1e-300", "1e300"])
def test_parse_speed_rejects_bad_values(text):
    with pytest.raises(InvalidValueError, match="speed must be 'max' or a factor from 0.001 to 10000"):
        parse_speed(text)
