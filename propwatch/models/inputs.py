"""Named input blocks of the cascade's stages, each a set of named columns built from window features.

A stage (type, size, rotor) takes an ordered tuple of block names (see
:mod:`propwatch.models.presets`); :class:`StageInputs` computes each block once for a batch of
windows and stacks the ones a stage asks for. A block that needs what the features lack (torque
commands, the cross block, a trim history) is unavailable: :func:`available` tells which.

Blocks (W windows):

- ``bands``: the normalised band energies, band-major, as the features hold them.
- ``log_bands``: log(band energy + 0.001): a cheap nonlinearity for a linear stage.
- ``cross``: the in-band acc/gyro correlations (feature configs with ``cross``).
- ``torque_moments``: mean and central moments 2-4 of each torque command (the paper's).
- ``log_torque_spread``: log(m + 1e-12) of each torque command's variance and fourth moment.
- ``torque_means``: the signed window mean of each torque command (the controller's trim).
- ``trim_size``: |window mean| of the roll and pitch commands: the size of the controller's
  trim, which a linear stage cannot get from the signed mean (healthy windows lie between the
  rotors' signed clusters). Not yaw, which a real flight's pilot dominates.
- ``log_trim_size``: log(trim_size + 0.001).
- ``trim_history``: the torque commands' window means averaged over the flight's recent windows,
  less the healthy trim (:mod:`propwatch.models.trim`); its signs point at the rotor.
- ``trim_history_size``, ``log_trim_history_size``: its size on each axis, and the log of that.
- ``cross_history``: ``cross`` averaged over the same recent windows as the trim history. A
  cut's part of a window's 1/rev phase is the same in every window of the flight, the
  turbulence's and the pilot's is not, so the mean keeps the damage and shrinks the rest, as the
  trim history does for the torque commands.
- ``log_bands_history``: ``log_bands`` averaged over the same recent windows. A flight's averaged
  spectrum tells a cut's family (a shorter blade against a thinner one) from fewer turbulent
  windows; it also tells one recording from another, so only the family stage, which sees
  damaged windows alone, takes it (see :mod:`propwatch.models.presets`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.flight import SIGNAL_CHANNELS
from propwatch.models.features import FeatureConfig

#: Added before the log of normalised band energies (at most 1) and of trims.
LOG_EPS = 1e-3
#: Added before the log of torque moments.
MOMENT_EPS = 1e-12

_TORQUE = SIGNAL_CHANNELS["torque"]


#: The blocks a model averages over its recent windows, each feeding the block ``<name>_history``.
AVERAGED = ("cross", "log_bands")


class StageInputs:
    """The blocks of one batch of windows: (W, F) features of ``config``, for a model with a trim
    history its (W, 3) deviations ``trim`` and the running means ``averaged`` of the blocks in
    ``AVERAGED`` that it takes; each block is computed once, on first use."""

    def __init__(
        self,
        config: FeatureConfig,
        features: np.ndarray,
        trim: np.ndarray | None = None,
        averaged: dict[str, np.ndarray] | None = None,
    ) -> None:
        self.config = config
        self.features = features
        self.trim = trim
        self.averaged = averaged or {}
        self._cache: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._cache:
            self._cache[name] = BLOCKS[name].compute(self)
        return self._cache[name]

    def stack(self, names: Sequence[str], rows: np.ndarray | None = None) -> np.ndarray:
        """(W or len(rows), columns) of the named blocks side by side, in that order."""
        parts = [self[n] if rows is None else self[n][rows] for n in names]
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    # ---- what the blocks are made of -------------------------------------------------------
    @property
    def n(self) -> int:
        return int(self.features.shape[0])

    def stats(self) -> np.ndarray:
        """(W, 3, 4) [mean, m2, m3, m4] of torque roll, pitch, yaw."""
        stats = self.config.torque_stats(self.features)
        assert stats is not None, "a torque block on features without torque"
        return stats

    def history(self) -> np.ndarray:
        assert self.trim is not None, "a trim-history block without a trim history"
        return self.trim

    def mean_of(self, name: str) -> np.ndarray:
        """Block ``name``'s running mean over the recent windows."""
        assert name in self.averaged, f"a {name}_history block without its running mean"
        return self.averaged[name]


@dataclass(frozen=True)
class Block:
    """One input block: what it needs, its column names and how it is computed."""

    needs: frozenset[str]  # of "torque", "cross", "history"
    columns: Callable[[FeatureConfig], tuple[str, ...]]
    compute: Callable[[StageInputs], np.ndarray]


def _band_names(c: FeatureConfig) -> tuple[str, ...]:
    return c.names[: c.n_bands * len(c.channels)]


def _cross_names(c: FeatureConfig) -> tuple[str, ...]:
    n = c.n_bands * len(c.channels)
    return c.names[n : n + c.n_bands * len(c.cross_pairs)]


def _bands(x: StageInputs) -> np.ndarray:
    return x.features[:, : x.config.n_bands * len(x.config.channels)]


def _cross(x: StageInputs) -> np.ndarray:
    corr = x.config.correlations(x.features)
    assert corr is not None, "the cross block on features without it"
    return corr.reshape(x.n, -1)


_HISTORY = tuple(f"trim_history:{a}" for a in ("roll", "pitch", "yaw"))

BLOCKS: dict[str, Block] = {
    "bands": Block(frozenset(), _band_names, _bands),
    "log_bands": Block(
        frozenset(), lambda c: tuple(f"log({n})" for n in _band_names(c)), lambda x: np.log(x["bands"] + LOG_EPS)
    ),
    "cross": Block(frozenset({"cross"}), _cross_names, _cross),
    "torque_moments": Block(
        frozenset({"torque"}),
        lambda c: tuple(f"{ch}:{s}" for ch in _TORQUE for s in ("mean", "m2", "m3", "m4")),
        lambda x: x.features[:, -12:],
    ),
    "log_torque_spread": Block(
        frozenset({"torque"}),
        lambda c: tuple(f"log({ch}:{s})" for ch in _TORQUE for s in ("m2", "m4")),
        lambda x: np.log(x.stats()[:, :, [1, 3]].reshape(x.n, 6) + MOMENT_EPS),
    ),
    "torque_means": Block(
        frozenset({"torque"}),
        lambda c: tuple(f"{ch}:mean" for ch in _TORQUE),
        lambda x: x.stats()[:, :, 0],
    ),
    "trim_size": Block(
        frozenset({"torque"}),
        lambda c: tuple(f"|{ch}:mean|" for ch in _TORQUE[:2]),
        lambda x: np.abs(x.stats()[:, :2, 0]),
    ),
    "log_trim_size": Block(
        frozenset({"torque"}),
        lambda c: tuple(f"log(|{ch}:mean|)" for ch in _TORQUE[:2]),
        lambda x: np.log(x["trim_size"] + LOG_EPS),
    ),
    "trim_history": Block(frozenset({"torque", "history"}), lambda c: _HISTORY, lambda x: x.history()),
    "trim_history_size": Block(
        frozenset({"torque", "history"}), lambda c: tuple(f"|{n}|" for n in _HISTORY), lambda x: np.abs(x.history())
    ),
    "log_trim_history_size": Block(
        frozenset({"torque", "history"}),
        lambda c: tuple(f"log(|{n}|)" for n in _HISTORY),
        lambda x: np.log(x["trim_history_size"] + LOG_EPS),
    ),
    "cross_history": Block(
        frozenset({"torque", "history", "cross"}),
        lambda c: tuple(f"mean({n})" for n in _cross_names(c)),
        lambda x: x.mean_of("cross"),
    ),
    "log_bands_history": Block(
        frozenset({"torque", "history"}),
        lambda c: tuple(f"mean({n})" for n in BLOCKS["log_bands"].columns(c)),
        lambda x: x.mean_of("log_bands"),
    ),
}


def available(name: str, config: FeatureConfig, trim_history: bool) -> bool:
    """Whether block ``name`` can be built from ``config``'s features (and a trim history)."""
    have = {"torque"} if config.has_torque else set()
    if config.cross_pairs:
        have.add("cross")
    if trim_history and config.has_torque:
        have.add("history")
    return block(name).needs <= have


def block(name: str) -> Block:
    if name not in BLOCKS:
        raise InvalidValueError(f"unknown input block {name!r}: use one of {', '.join(BLOCKS)}")
    return BLOCKS[name]


def column_names(names: Sequence[str], config: FeatureConfig) -> tuple[str, ...]:
    """The column names of the named blocks side by side."""
    return tuple(c for n in names for c in block(n).columns(config))
