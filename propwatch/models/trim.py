"""The controller's trim over a flight's recent windows: a running mean of the torque commands.

A cut rotor makes less thrust (symmetric, asymmetric) or more (longitudinal), and the
controller holds the vehicle level with a steady roll/pitch command (and a yaw command, from
the rotor's changed drag). One window's mean command (1.15 s) is mostly the pilot's and the
turbulence's; the damage's part is the same in every window, so averaging the window means over
the last ``windows`` windows keeps it and shrinks the rest. The cascade gives the type, rotor
and size stages this mean less the vehicle's healthy trim (the mean over its healthy training
windows): a model is for one vehicle, and anything that moves its healthy trim (a payload off
the centre of gravity, a bent arm) reads as damage.

The windows of one flight go through one :class:`RunningMean` in order, in a batch (a whole
flight) or one window at a time (a replay): both give the same values. Until ``windows`` windows
have been seen the mean is over those seen so far.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from propwatch.errors import InvalidValueError


class RunningMean:
    """Causal mean of (W, width) rows over the last ``windows`` rows, carried from one call to
    the next: a trim history (window-mean torque commands, width 3), a novelty score's history
    (log scores, width 1) or the averaged input blocks' (:data:`propwatch.models.inputs.AVERAGED`)."""

    def __init__(self, windows: int, width: int = 3) -> None:
        if windows < 1:
            raise InvalidValueError(f"a running mean needs at least one window, got {windows}")
        self.windows = int(windows)
        self.width = int(width)
        self._tail = np.empty((0, self.width))  # the last windows - 1 rows seen

    def update(self, rows: np.ndarray) -> np.ndarray:
        """The running means (W, width) at each of the next W windows, given their own rows."""
        m = np.asarray(rows, dtype=np.float64).reshape(-1, self.width)
        seen = np.concatenate([self._tail, m])
        sums = np.zeros((seen.shape[0] + 1, self.width))
        np.cumsum(seen, axis=0, out=sums[1:])
        end = np.arange(self._tail.shape[0] + 1, seen.shape[0] + 1)
        start = np.maximum(end - self.windows, 0)
        self._tail = seen[max(seen.shape[0] - self.windows + 1, 0) :]
        return (sums[end] - sums[start]) / (end - start)[:, None]


def run_means(rows: np.ndarray, runs: np.ndarray, windows: int) -> np.ndarray:
    """(W, width) running means of (W, width) ``rows`` over ``windows`` rows, each run of ``runs``
    (a dataset's flights and augmented copies, rows in window order) from a fresh mean."""
    m = np.asarray(rows, dtype=np.float64)
    out = np.empty_like(m)
    for r in np.unique(runs):
        idx = np.flatnonzero(runs == r)  # one run's windows, in order
        out[idx] = RunningMean(windows, m.shape[1]).update(m[idx])
    return out


@dataclass
class FlightHistory:
    """What a model carries from one window of a flight to the next: the trim history (None for
    a model without one), the novelty score's (None without a novelty stage) and the running mean
    of the averaged input blocks (None for a model whose stages take none). Give one from
    ``Cascade.history()`` to every call on that flight, in order."""

    trim: RunningMean | None = None
    novelty: RunningMean | None = None
    averaged: RunningMean | None = None
