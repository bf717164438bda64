"""Carrying a model to the vehicle it watches: its rotor frequency, its band layout, its levels.

- :func:`rotor_frequency`: the rotors' 1/rev frequency in flight, the largest line of the IMU's
  spectrum near where the vehicle's parameters put it (a healthy propeller keeps a small
  imbalance, so the line is there in healthy flight); without a clear line, the parameters'
  hover speed (``Vehicle.hover_rotor_hz``).
- :class:`FeatureAdapter`: a per-vehicle map of window features onto the levels of the model's
  training vehicle, measured on healthy flights: each band energy is scaled (a shift of its log)
  so that its median over the healthy windows is the training vehicle's; each torque command is
  scaled so its spread is the training vehicle's and shifted so its healthy mean is (this
  re-zeroes the trims). Changes from healthy (a 1/rev line that grows, a trim that moves) keep
  their ratio and their sign.
- The band layout: a propeller's 1/rev line and its neighbours move with the rotor speed, so a
  model's bands are scaled by the ratio of the rotor frequencies (new vehicle over training
  vehicle) and a band index means the same part of the spectrum on both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from propwatch.errors import InvalidValueError
from propwatch.flight import Flight
from propwatch.models.features import FeatureConfig
from propwatch.models.inputs import LOG_EPS, StageInputs
from propwatch.vehicle import Vehicle

#: A line counts as the 1/rev when it stands this far above the median of its search range.
LINE_PROMINENCE = 4.0
#: The search range around the parameters' hover speed (fractions), and without parameters (Hz).
SEARCH_AROUND = (0.6, 1.6)
SEARCH_WITHOUT_PARAMS_HZ = 15.0
#: Rotor frequencies within this fraction of each other keep the model's bands as they are.
SAME_ROTOR_HZ = 0.03


#: ``RotorHz.how`` of a frequency taken from the vehicle's parameters, not measured.
BY_PARAMETERS = "vehicle parameters"


@dataclass(frozen=True)
class RotorHz:
    """A rotor frequency and how it was found (``1/rev line``, ``vehicle parameters``)."""

    hz: float | None
    how: str

    def to_dict(self) -> dict[str, Any]:
        return {"hz": self.hz, "how": self.how}

    @classmethod
    def from_dict(cls, d: Any) -> RotorHz:
        if not isinstance(d, dict) or d.get("hz") is None:
            return cls(None, "unknown")
        return cls(float(d["hz"]), str(d.get("how", "?")))


def parameter_rotor_hz(vehicle: Vehicle) -> dict[str, Any]:
    hz = vehicle.hover_rotor_hz
    return RotorHz(hz, BY_PARAMETERS).to_dict() if hz else RotorHz(None, "unknown").to_dict()


def _spectrum(flight: Flight) -> tuple[np.ndarray, np.ndarray] | None:
    """Frequencies and the product over logged IMU axes of each axis's Welch spectrum over its
    median (a line common to the axes stands out, one axis's resonance less)."""
    import scipy.signal  # scipy.signal only where it is used: its import is most of a short command's start-up

    logs = []
    for s in (flight.acc, flight.gyro):
        if s is None or s.t.size < 64:
            continue
        v = np.asarray(s.values, dtype=np.float64)
        for c in range(v.shape[1]):
            x = v[:, c]
            if not np.all(np.isfinite(x)):
                continue
            f, p = scipy.signal.welch(x - x.mean(), fs=s.nominal_rate_hz, nperseg=min(1024, x.size // 4 * 2))
            if f.size != (logs[0][0].size if logs else f.size):
                continue
            logs.append((f, p))
    if not logs:
        return None
    return logs[0][0], combined_axes([p for _, p in logs])


def combined_axes(spectra: Sequence[np.ndarray]) -> np.ndarray:
    """The geometric mean over IMU axes of each axis's spectrum over its median: a line common to
    the axes stands out, one axis's resonance less."""
    return np.exp(np.mean([np.log(p / (np.median(p) + 1e-30) + 1e-30) for p in spectra], axis=0))


def spectrum_line(f: np.ndarray, p: np.ndarray, vehicle: Vehicle) -> float | None:
    """The clearest line (Hz) of one flight's combined IMU spectrum ``p`` at ``f`` near the
    parameters' hover speed (anywhere above ``SEARCH_WITHOUT_PARAMS_HZ`` without parameters), or
    None where no line stands ``LINE_PROMINENCE`` times above the spectrum's median there."""
    expected = vehicle.hover_rotor_hz
    nyq = f[-1]
    lo, hi = (expected * SEARCH_AROUND[0], expected * SEARCH_AROUND[1]) if expected else (SEARCH_WITHOUT_PARAMS_HZ, nyq)
    sel = (f >= lo) & (f <= min(hi, 0.95 * nyq))
    if sel.sum() < 5:
        return None
    k = int(np.argmax(p[sel]))
    return float(f[sel][k]) if p[sel][k] >= LINE_PROMINENCE * np.median(p[sel]) else None


def rotor_frequency(flights: Sequence[Flight], vehicle: Vehicle) -> RotorHz:
    """The rotors' 1/rev frequency over healthy flights: the median of each flight's clearest
    line near the parameters' hover speed (:func:`spectrum_line`); the parameters' speed where
    no flight shows one."""
    spectra = [spec for spec in map(_spectrum, flights) if spec is not None]
    found = [hz for hz in (spectrum_line(f, p, vehicle) for f, p in spectra) if hz is not None]
    if found:
        return RotorHz(float(np.median(found)), f"1/rev line of {len(found)} flight{'s' * (len(found) != 1)}")
    if vehicle.hover_rotor_hz:
        return RotorHz(vehicle.hover_rotor_hz, BY_PARAMETERS)
    return RotorHz(None, "unknown")


@dataclass(frozen=True)
class FeatureAdapter:
    """Maps a vehicle's window features onto a model's training vehicle (see the module doc)."""

    band_shift: np.ndarray  # (n_bands * channels,) added to log(energy + LOG_EPS)
    torque_scale: np.ndarray | None  # (3,) factor on each torque command
    torque_mean: np.ndarray | None  # (3,) the vehicle's healthy mean torque command
    trained_mean: np.ndarray | None  # (3,) the training vehicle's

    def apply(self, config: FeatureConfig, features: np.ndarray) -> np.ndarray:
        f = np.array(features, dtype=np.float64)
        n = self.band_shift.shape[0]
        f[:, :n] = np.maximum((f[:, :n] + LOG_EPS) * np.exp(self.band_shift) - LOG_EPS, 0.0)
        if self.torque_scale is not None and config.has_torque:
            st = f[:, -12:].reshape(-1, 3, 4)
            k = self.torque_scale
            st[:, :, 0] = (st[:, :, 0] - self.torque_mean) * k + self.trained_mean
            for j in (1, 2, 3):
                st[:, :, j] *= k ** (j + 1)
            f[:, -12:] = st.reshape(-1, 12)
        return f

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        out = {f"{prefix}band_shift": self.band_shift}
        if self.torque_scale is not None:
            out |= {f"{prefix}torque_scale": self.torque_scale, f"{prefix}torque_mean": self.torque_mean,
                    f"{prefix}trained_mean": self.trained_mean}
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], prefix: str, config: FeatureConfig) -> FeatureAdapter:
        shift = np.asarray(arrays[prefix + "band_shift"], dtype=np.float64)
        if shift.shape != (config.n_bands * len(config.channels),):
            raise InvalidValueError(f"adapter {prefix!r} has {shift.shape} band shifts for {config.n_bands * len(config.channels)} bands")
        torque = [arrays.get(prefix + k) for k in ("torque_scale", "torque_mean", "trained_mean")]
        if any(t is None for t in torque):
            return cls(shift, None, None, None)
        t = [np.asarray(a, dtype=np.float64).reshape(3) for a in torque]
        return cls(shift, t[0], t[1], t[2])


def profile(config: FeatureConfig, features: np.ndarray, blocks: Sequence[str]) -> np.ndarray:
    """The median over windows of the novelty inputs: a vehicle's healthy levels."""
    return np.median(StageInputs(config, features).stack(blocks), axis=0)


def fit_adapter(config: FeatureConfig, blocks: Sequence[str], trained: np.ndarray, features: np.ndarray) -> FeatureAdapter:
    """The adapter taking the healthy windows ``features`` (of ``config``) to the training
    vehicle's healthy profile ``trained`` (the novelty inputs' medians, in ``blocks``)."""
    mine = profile(config, features, blocks)
    n = config.n_bands * len(config.channels)
    shift = trained[:n] - mine[:n]
    if tuple(blocks) != ("log_bands", "log_torque_spread", "torque_means"):
        return FeatureAdapter(shift, None, None, None)
    log_m2 = slice(n, n + 6, 2)  # log_torque_spread: (m2, m4) of roll, pitch, yaw
    k = np.exp((trained[log_m2] - mine[log_m2]) / 2.0)
    return FeatureAdapter(shift, k, mine[n + 6 : n + 9], trained[n + 6 : n + 9])


def scaled_config(config: FeatureConfig, ratio: float, rate_hz: float) -> FeatureConfig:
    """``config`` with its bands scaled by ``ratio`` at ``rate_hz`` (window and stride kept in
    seconds); InvalidValueError when the scaled bands do not fit below that rate's Nyquist."""
    bands = tuple((lo * ratio, hi * ratio) for lo, hi in config.bands)
    top = bands[-1][1]
    if top >= rate_hz / 2:
        raise InvalidValueError(
            f"the model's bands scaled to this vehicle's rotor frequency ({ratio:.2f} times the training vehicle's) reach "
            f"{top:.0f} Hz, above the Nyquist frequency of its {rate_hz:g} Hz logs: this model cannot carry over; "
            "train a healthy-only model on these flights (propwatch train FLIGHTS -o MODEL)"
        )
    if rate_hz == config.fs:
        return replace(config, bands=bands)
    return FeatureConfig.at_rate(rate_hz, bands=bands, extractor=config.extractor, signals=config.signals,
                                 rank=config.rank, cross=config.cross, anti_alias=config.anti_alias)
