"""The novelty stage: how unlike a vehicle's known windows a window is.

A Gaussian on the windows' log band energies and, with torque among the signals, the log
spread and signed mean of each torque command (the trim): each column standardised, then a
Ledoit-Wolf shrunk covariance (the columns are many and correlated, the windows overlap, so
the plain sample covariance is singular or close to it). A window's score is its squared
Mahalanobis distance, averaged in log over the flight's last ``HISTORY_WINDOWS`` windows
(carried window after window in a replay, as the trim history is). Chosen by measurement (``benchmarks/check_models.py --only novelty``):
the per-column (diagonal) score misses changes that move correlated bands together, a
nearest-neighbour score needs the training windows in the model; this one needs a mean, a
scale and one matrix, and scores a window in microseconds.

The threshold is set for ``FALSE_ALARM`` of healthy windows on data the Gaussian did not see:
each training flight in turn is held out and scored by a Gaussian fitted on the others (a
single flight: each fifth of it in turn, as contiguous stretches), and the threshold is the
median over the held-out parts of their ``1 - FALSE_ALARM`` quantiles (one odd part, such as
a take-off, does not set it alone). The quantiles are of single windows' scores: the running
mean spreads less, so against that threshold it drops short excursions and keeps a change
that lasts. P(damage) is a logistic in log score, 0.5 at the threshold
and 0.1 at the held-out parts' median score.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.models.features import FeatureConfig
from propwatch.models.inputs import StageInputs, available

#: The stated false-alarm rate: the share of held-out healthy windows above the threshold.
FALSE_ALARM = 0.01
#: Contiguous parts a single training flight is held out in.
SINGLE_FLIGHT_PARTS = 5
#: Added to each column's standard deviation (log units): a column constant in training (the
#: band that holds a channel's largest energy) would otherwise score any change as infinite.
SCALE_FLOOR = 0.01
#: Windows whose log scores a window's score averages (itself and the ones before it, 1.15 s of
#: strides): a damaged propeller's change lasts, a manoeuvre's passes.
HISTORY_WINDOWS = 8
#: Input blocks, in order; those the features cannot feed are left out.
BLOCKS = ("log_bands", "log_torque_spread", "torque_means")


def novelty_blocks(config: FeatureConfig) -> tuple[str, ...]:
    return tuple(b for b in BLOCKS if available(b, config, trim_history=False))


@dataclass(frozen=True)
class NoveltyStage:
    """A fitted Gaussian: column means and scales, the shrunk precision of the standardised
    columns, the threshold and the P(damage) slope."""

    blocks: tuple[str, ...]
    mean: np.ndarray  # (K,)
    scale: np.ndarray  # (K,)
    precision: np.ndarray  # (K, K)
    threshold: float
    slope: float
    held_out_parts: int
    history: int = HISTORY_WINDOWS

    def inputs(self, config: FeatureConfig, features: np.ndarray) -> np.ndarray:
        return StageInputs(config, features).stack(self.blocks)

    def log_score(self, x: np.ndarray) -> np.ndarray:
        """(W,) log squared Mahalanobis distances of (W, K) inputs: one window's score."""
        z = (x - self.mean) / self.scale
        return np.log(np.maximum(np.einsum("ij,ij->i", z @ self.precision, z), 1e-300))

    def ratio(self, smoothed: np.ndarray) -> np.ndarray:
        """(W,) score over the threshold from the running mean of log scores over ``history``
        windows (:class:`~propwatch.models.trim.RunningMean`): above 1 is novel."""
        return np.exp(smoothed) / self.threshold

    def p_novel(self, ratio: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", over="ignore"):
            return 1.0 / (1.0 + np.exp(-self.slope * np.log(np.maximum(ratio, 1e-300))))

    def change(self, x: np.ndarray, n_bands: int, n_channels: int) -> tuple[np.ndarray, np.ndarray]:
        """Per window, the column that moved most from the mean (index into the inputs) and its
        signed move in scales: where the change is. Each channel's band energies are relative to
        its largest, so a band that grows past the others lowers them all by one factor: the
        log bands' moves are taken less their channel's median move (the common factor), and
        each channel's largest band in training (the one the others are relative to, whose
        normalised energy stays near 1) is passed over."""
        d = x - self.mean
        n = n_bands * n_channels
        bands = d[:, :n].reshape(-1, n_bands, n_channels)
        d[:, :n] = (bands - np.median(bands, axis=1, keepdims=True)).reshape(-1, n)
        z = d / self.scale
        top = np.zeros(self.mean.shape[0], dtype=bool)
        top[np.argmax(self.mean[:n].reshape(n_bands, n_channels), axis=0) * n_channels + np.arange(n_channels)] = True
        col = np.argmax(np.where(top, 0.0, np.abs(z)), axis=1)
        return col, z[np.arange(z.shape[0]), col]

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        return {
            f"{prefix}mean": self.mean, f"{prefix}scale": self.scale, f"{prefix}precision": self.precision,
            f"{prefix}threshold": np.array([self.threshold, self.slope, float(self.held_out_parts), float(self.history)]),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], prefix: str, blocks: Sequence[str]) -> NoveltyStage:
        mean, scale, prec = (np.asarray(arrays[prefix + k], dtype=np.float64) for k in ("mean", "scale", "precision"))
        thr, slope, parts, history = (float(v) for v in np.asarray(arrays[prefix + "threshold"], dtype=np.float64).reshape(4))
        k = mean.shape[0]
        if (mean.ndim != 1 or scale.shape != (k,) or prec.shape != (k, k) or not (thr > 0 and slope > 0)
                or np.any(scale <= 0) or not 1 <= history <= 10_000):
            raise InvalidValueError(f"novelty stage {prefix!r} has inconsistent arrays")
        return cls(tuple(blocks), mean, scale, prec, thr, slope, int(parts), int(history))

    def summary(self) -> dict[str, Any]:
        return {"inputs": int(self.mean.shape[0]), "blocks": list(self.blocks), "threshold": self.threshold,
                "false_alarm": FALSE_ALARM, "held_out_parts": self.held_out_parts, "history_windows": self.history}


def _gaussian(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from sklearn.covariance import LedoitWolf

    mean = x.mean(axis=0)
    scale = x.std(axis=0) + SCALE_FLOOR
    cov = LedoitWolf(assume_centered=True).fit((x - mean) / scale)
    return mean, scale, cov.precision_


def fit_novelty(x: np.ndarray, groups: np.ndarray, blocks: Sequence[str]) -> NoveltyStage:
    """A novelty stage on (W, K) inputs, ``groups`` (W,) the flight of each window (in time
    order within a flight) for the held-out threshold."""
    x = np.asarray(x, dtype=np.float64)
    flights = np.unique(groups)
    if flights.size > 1:
        parts = [np.flatnonzero(groups == g) for g in flights]
    else:
        parts = [p for p in np.array_split(np.arange(x.shape[0]), SINGLE_FLIGHT_PARTS) if p.size]
    if x.shape[0] < 2 * SINGLE_FLIGHT_PARTS:
        raise InvalidValueError(f"{x.shape[0]} windows are too few to learn the healthy windows from (at least {2 * SINGLE_FLIGHT_PARTS})")
    quantiles, medians = [], []
    for part in parts:
        rest = np.setdiff1d(np.arange(x.shape[0]), part)
        held_out = NoveltyStage(tuple(blocks), *_gaussian(x[rest]), 1.0, 1.0, 0)
        s = np.exp(held_out.log_score(x[part]))
        quantiles.append(np.quantile(s, 1.0 - FALSE_ALARM))
        medians.append(np.median(s))
    threshold = float(np.median(quantiles))
    typical = float(np.median(medians))
    # P = 0.1 at the typical held-out score: slope * log(typical / threshold) = log(1/9)
    slope = math.log(9.0) / max(math.log(threshold / typical), 0.05) if typical > 0 else 4.0
    mean, scale, prec = _gaussian(x)
    return NoveltyStage(tuple(blocks), mean, scale, prec, threshold, float(slope), len(parts))


def describe_change(names: Sequence[str], column: int, z: float) -> str:
    """``vibration: gyro_y 71-76 Hz higher (4.2 sd)``, ``trim: torque_roll mean command lower
    (3.0 sd)`` or ``control: torque_pitch variance higher (5.1 sd)``."""
    name = names[column]
    way = "higher" if z > 0 else "lower"
    if name.startswith("log(") and "@" in name:
        ch, band = name[4:-1].split("@")
        return f"vibration: {ch} {band.removesuffix('Hz')} Hz {way} ({abs(z):.1f} sd)"
    if name.startswith("torque_") and name.endswith(":mean"):
        return f"trim: {name.removesuffix(':mean')} mean command {way} ({abs(z):.1f} sd)"
    if name.startswith("log(torque_"):
        ch, moment = name[4:-1].split(":")
        return f"control: {ch} {'variance' if moment == 'm2' else 'fourth moment'} {way} ({abs(z):.1f} sd)"
    return f"{name} {way} ({abs(z):.1f} sd)"
