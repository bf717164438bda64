"""Clocks and pacing. A :class:`Clock` tells the wall time and waits; :class:`Pacer` maps log
time to wall time at a speed factor. Tests inject :class:`FakeClock`, which never sleeps."""

from __future__ import annotations

import time
from typing import Protocol

from propwatch.errors import InvalidValueError

#: The last stretch of a wait is spun instead of slept: time.sleep overshoots by up to about a
#: millisecond on a loaded machine, and pacing at speed 1 should stay well under that.
_SPIN_S = 0.002


class Clock(Protocol):
    """Wall time in seconds (any origin) and a wait until a wall time."""

    def now(self) -> float: ...

    def sleep_until(self, wall: float) -> None: ...


class RealClock:
    """The monotonic wall clock (``time.perf_counter``)."""

    def now(self) -> float:
        return time.perf_counter()

    def sleep_until(self, wall: float) -> None:
        while True:
            left = wall - time.perf_counter()
            if left <= 0:
                return
            if left > _SPIN_S:
                time.sleep(left - _SPIN_S)


class FakeClock:
    """A clock that only moves when told: ``sleep_until`` jumps to the wall time asked for.

    ``waits`` counts the calls that had to move the clock forward, ``slept`` their total.
    """

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)
        self.waits = 0
        self.slept = 0.0

    def now(self) -> float:
        return self._now

    def advance(self, seconds: float) -> None:
        """Let ``seconds`` of wall time pass (e.g. to model processing time)."""
        self._now += float(seconds)

    def sleep_until(self, wall: float) -> None:
        if wall > self._now:
            self.waits += 1
            self.slept += wall - self._now
            self._now = float(wall)


#: Slowest and fastest paced replay (a slower one would take days; a faster one is ``max``).
MIN_SPEED, MAX_SPEED = 1e-3, 1e4


def parse_speed(text: str | float | None) -> float | None:
    """``"max"`` (or None) -> None (as fast as possible); a positive number -> that factor."""
    if text is None:
        return None
    if isinstance(text, str):
        if text.strip().lower() == "max":
            return None
        try:
            value = float(text)
        except ValueError:
            raise InvalidValueError(f"speed must be 'max' or a factor from {MIN_SPEED:g} to {MAX_SPEED:g}, got {text!r}") from None
    else:
        value = float(text)
    if not MIN_SPEED <= value <= MAX_SPEED:
        raise InvalidValueError(f"speed must be 'max' or a factor from {MIN_SPEED:g} to {MAX_SPEED:g}, got {text!r}")
    return value


class Pacer:
    """Holds log time ``t`` back until wall time ``wall0 + (t - t0) / speed``.

    Targets are absolute, so waits do not accumulate error. ``speed=None`` never waits.
    """

    def __init__(self, clock: Clock, speed: float | None, t0: float) -> None:
        if speed is not None and not speed > 0:
            raise InvalidValueError(f"speed must be positive, got {speed}")
        self.clock = clock
        self.speed = speed
        self.t0 = float(t0)
        self.wall0 = clock.now()

    def target(self, t: float) -> float:
        """The wall time at which log time ``t`` is due (``wall0`` at speed max)."""
        if self.speed is None:
            return self.wall0
        return self.wall0 + (float(t) - self.t0) / self.speed

    def wait(self, t: float) -> None:
        """Wait until log time ``t`` is due (returns at once at speed max or when late)."""
        if self.speed is not None:
            self.clock.sleep_until(self.target(t))
