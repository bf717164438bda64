"""Window features: band energies of every signal plus torque statistics.

Two extractors share one layout (``FeatureConfig.names``): ``n_bands * C`` band energies,
band-major (index ``band * C + channel``), each channel's energies divided by its largest
+ 0.001, then ``[mean, m2, m3, m4]`` (central moments) of each torque channel when torque is
among the signals. With the default 21 bands and all 10 channels that is 222 features.

- ``reference``: the published code: a 10th-order Chebyshev-II band-pass (60 dB, second-order
  sections) per band, run from rest over each window, energy = sum of squares of the output.
- ``fast``: one real FFT per window and channel weighted by each filter's |H(f)|^2 (the
  circular-convolution energy), plus two exact-or-nearly-exact corrections computed with one
  matrix product: the window mean's terms (the filter's step response, which the FFT cannot see
  because |H(0)| = 0) and a rank-``edge_rank`` correction for the filter starting from rest
  instead of wrapping around (the difference of the exact and circular quadratic forms,
  restricted to zero-mean signals, by its leading eigenvectors). ``edge_rank=0`` is the plain
  |H|^2 weighting.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.signal

from propwatch.errors import InvalidValueError, MissingSignalError, ModelError
from propwatch.flight import SIGNAL_CHANNELS, SIGNALS, Flight
from propwatch.models.blas import single_thread

EXTRACTORS = ("fast", "reference")
#: The published code's band edges: [1, 6), [6, 11) ... [101, 106) Hz.
DEFAULT_BANDS: tuple[tuple[float, float], ...] = tuple((1.0 + 5 * i, 6.0 + 5 * i) for i in range(21))
TORQUE_STATS = ("mean", "m2", "m3", "m4")
_NORM_EPS = 0.001
#: A flight logged below this fraction of ``fs`` is refused rather than upsampled.
MIN_RATE_FRACTION = 0.9


@dataclass(frozen=True)
class FeatureConfig:
    """How windows are cut from a flight and turned into features (stored in every model)."""

    extractor: str = "fast"
    fs: float = 222.0
    window: int = 256
    stride: int = 32
    bands: tuple[tuple[float, float], ...] = DEFAULT_BANDS
    signals: tuple[str, ...] = SIGNALS
    edge_rank: int = 16

    def __post_init__(self) -> None:
        if self.extractor not in EXTRACTORS:
            raise InvalidValueError(f"unknown extractor {self.extractor!r}: use one of {', '.join(EXTRACTORS)}")
        sig = tuple(self.signals)
        bad = [s for s in sig if s not in SIGNALS]
        if bad or not sig or len(set(sig)) != len(sig):
            raise InvalidValueError(
                f"bad signal set {','.join(sig) or '(empty)'}: use a subset of {','.join(SIGNALS)}"
            )
        object.__setattr__(self, "signals", tuple(s for s in SIGNALS if s in sig))
        bands = tuple((float(lo), float(hi)) for lo, hi in self.bands)
        if not bands or any(not 0 < lo < hi < self.fs / 2 for lo, hi in bands):
            raise InvalidValueError(f"bands must satisfy 0 < low < high < fs/2 = {self.fs / 2:g} Hz")
        object.__setattr__(self, "bands", bands)
        if self.window < 16 or self.stride < 1 or self.fs <= 0 or not 0 <= self.edge_rank <= self.window:
            raise InvalidValueError(
                f"bad window settings: window {self.window}, stride {self.stride}, fs {self.fs}, "
                f"edge_rank {self.edge_rank}"
            )

    # ---- layout ---------------------------------------------------------------------
    @property
    def channels(self) -> tuple[str, ...]:
        """Channel names in canonical order (acc_x ... thrust) for the chosen signals."""
        return tuple(c for s in self.signals for c in SIGNAL_CHANNELS[s])

    @property
    def n_bands(self) -> int:
        return len(self.bands)

    @property
    def has_torque(self) -> bool:
        return "torque" in self.signals

    @property
    def n_features(self) -> int:
        return self.n_bands * len(self.channels) + (12 if self.has_torque else 0)

    @property
    def names(self) -> tuple[str, ...]:
        """One name per feature, e.g. ``acc_x@1-6Hz`` and ``torque_roll:m2``."""
        out = [f"{c}@{lo:g}-{hi:g}Hz" for lo, hi in self.bands for c in self.channels]
        if self.has_torque:
            out += [f"{c}:{s}" for c in SIGNAL_CHANNELS["torque"] for s in TORQUE_STATS]
        return tuple(out)

    def band_energies(self, features: np.ndarray) -> np.ndarray:
        """The normalised band energies of (W, F) features as (W, n_bands, C)."""
        f = np.asarray(features)
        n = self.n_bands * len(self.channels)
        return f[:, :n].reshape(f.shape[0], self.n_bands, len(self.channels))

    def torque_stats(self, features: np.ndarray) -> np.ndarray | None:
        """(W, 3, 4) [mean, m2, m3, m4] of torque roll, pitch, yaw; None without torque."""
        if not self.has_torque:
            return None
        f = np.asarray(features)
        return f[:, -12:].reshape(f.shape[0], 3, 4)

    # ---- windows and features -------------------------------------------------------------
    def windows(self, flight: Flight) -> tuple[np.ndarray, np.ndarray]:
        """(t_end (W,), windows (W, window, C)) of a flight resampled at ``fs``."""
        matrix, t = self.signal_matrix(flight)
        return window_times(t, self.window, self.stride), sliding_windows(matrix, self.window, self.stride)

    def signal_matrix(self, flight: Flight) -> tuple[np.ndarray, np.ndarray]:
        """The flight's (N, C) signals resampled at ``fs`` and their times (N,)."""
        try:
            flight.require(self.signals)
        except MissingSignalError as exc:
            raise MissingSignalError(f"{exc}; this feature set needs {','.join(self.signals)}") from None
        name = flight.source.path or "(in memory)"
        rate = min(getattr(flight, s).rate_hz for s in self.signals)
        if rate < MIN_RATE_FRACTION * self.fs:
            raise InvalidValueError(
                f"flight {name}: signals logged at {rate:.1f} Hz, too low for features at {self.fs:g} Hz "
                f"(need at least {MIN_RATE_FRACTION * self.fs:.0f} Hz)"
            )
        # only the streams the features use are resampled (and they alone set the time grid)
        unused = {n: None for n in ("torque", "thrust", "motors", "attitude") if n not in self.signals}
        grid = replace(flight, **unused).resample(self.fs)
        matrix = grid.signal_matrix(self.signals)
        if matrix.shape[0] < self.window:
            raise InvalidValueError(
                f"flight {name} is {matrix.shape[0] / self.fs:.2f} s long; a window needs "
                f"{self.window / self.fs:.2f} s"
            )
        return matrix, grid.acc.t

    def extract(self, windows: np.ndarray) -> np.ndarray:
        """Features (W, n_features) float64 of windows (W, window, C) with this config's extractor."""
        w = np.asarray(windows)
        if w.ndim != 3 or w.shape[1:] != (self.window, len(self.channels)):
            raise ModelError(
                f"windows of shape {w.shape} do not fit this feature config: expected "
                f"(W, {self.window}, {len(self.channels)}) for channels {','.join(self.channels)}"
            )
        with single_thread():
            return self._extract(w)

    def _extract(self, w: np.ndarray) -> np.ndarray:
        i = self.channels.index("torque_roll") if self.has_torque else -1
        if self.extractor == "reference":
            energies = self._reference_energies(w)
            stats = _torque_stats(w[:, :, i : i + 3].astype(np.float64)) if i >= 0 else None
        else:
            energies, stats = self._fast_energies(w, i)
        energies = energies / (energies.max(axis=1, keepdims=True) + _NORM_EPS)
        parts = [energies.reshape(w.shape[0], -1).astype(np.float64)]
        if stats is not None:
            parts.append(stats)
        return np.concatenate(parts, axis=1)

    def flight_features(self, flight: Flight) -> tuple[np.ndarray, np.ndarray]:
        """(t_end (W,), features (W, F)) for every window of a flight."""
        t_end, w = self.windows(flight)
        return t_end, self.extract(w)

    def _reference_energies(self, windows: np.ndarray) -> np.ndarray:
        """(W, n_bands, C): the published loop, one window at a time, one filter per band."""
        bank = [_sos(lo, hi, self.fs) for lo, hi in self.bands]
        out = np.empty((windows.shape[0], self.n_bands, windows.shape[2]))
        for k, win in enumerate(np.asarray(windows, dtype=np.float64)):
            for b, sos in enumerate(bank):
                y = scipy.signal.sosfilt(sos, win, axis=0)
                out[k, b] = np.sum(y * y, axis=0)
        return out

    def _fast_energies(self, windows: np.ndarray, torque_col: int = -1) -> tuple[np.ndarray, np.ndarray | None]:
        """(W, n_bands, C) energies from one FFT per window and channel plus one projection
        product, and the (W, 12) torque statistics from the same centred float32 rows (float64
        sums; the statistics agree with the reference to about 1e-6) when ``torque_col`` >= 0."""
        weights, proj, ranks, step_energy = _fast_tables(self.bands, self.fs, self.window, self.edge_rank)
        n_w, n, n_c = windows.shape
        x = np.ascontiguousarray(np.swapaxes(windows, 1, 2), dtype=np.float32).reshape(-1, n)
        mean = x.mean(axis=1, dtype=np.float64)
        x -= mean.astype(np.float32)[:, None]
        spec = scipy.fft.rfft(x, axis=1, workers=-1).view(np.float32)  # (rows, 2 * bins): re, im
        energy = (np.square(spec, out=spec) @ weights).astype(np.float64)  # circular energy
        z = (x @ proj).astype(np.float64)  # (rows, n_bands + sum(ranks))
        nb = self.n_bands
        energy += mean[:, None] ** 2 * step_energy + 2.0 * mean[:, None] * z[:, :nb]
        if self.edge_rank:
            corr = z[:, nb:] ** 2 * ranks
            energy += corr.reshape(-1, nb, self.edge_rank).sum(axis=2)
        stats = None
        if torque_col >= 0:
            rows = x.reshape(n_w, n_c, n)[:, torque_col : torque_col + 3]  # centred torque rows
            d2 = rows * rows
            moments = [(d2 * rows).mean(axis=2, dtype=np.float64), (d2 * d2).mean(axis=2, dtype=np.float64)]
            m = mean.reshape(n_w, n_c)[:, torque_col : torque_col + 3]
            # exact central moments of the float32 rows about their own (float64) mean
            r = rows.mean(axis=2, dtype=np.float64)
            m2 = d2.mean(axis=2, dtype=np.float64) - r**2
            m3 = moments[0] - 3 * r * d2.mean(axis=2, dtype=np.float64) + 2 * r**3
            m4 = moments[1] - 4 * r * moments[0] + 6 * r**2 * d2.mean(axis=2, dtype=np.float64) - 3 * r**4
            stats = np.stack([m + r, m2, m3, m4], axis=2).reshape(n_w, 12)
        return np.maximum(energy, 0.0).reshape(n_w, n_c, nb).transpose(0, 2, 1), stats

    # ---- storage ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "extractor": self.extractor,
            "fs": self.fs,
            "window": self.window,
            "stride": self.stride,
            "bands": [list(b) for b in self.bands],
            "signals": list(self.signals),
            "edge_rank": self.edge_rank,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FeatureConfig:
        try:
            return cls(
                str(d["extractor"]),
                float(d["fs"]),
                int(d["window"]),
                int(d["stride"]),
                tuple((float(lo), float(hi)) for lo, hi in d["bands"]),
                tuple(str(s) for s in d["signals"]),
                int(d.get("edge_rank", 16)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"bad feature configuration in model: {exc}") from exc


def sliding_windows(matrix: np.ndarray, window: int, stride: int) -> np.ndarray:
    """(W, window, C) read-only view of an (N, C) matrix; W = (N - window) // stride + 1."""
    if matrix.shape[0] < window:
        return np.empty((0, window, matrix.shape[1]), dtype=matrix.dtype)
    view = np.lib.stride_tricks.sliding_window_view(matrix, window, axis=0)[::stride]
    return np.swapaxes(view, 1, 2)


def window_times(t: np.ndarray, window: int, stride: int) -> np.ndarray:
    """Time of each window's last sample, matching :func:`sliding_windows`."""
    if t.shape[0] < window:
        return np.empty(0)
    return t[window - 1 :: stride][: (t.shape[0] - window) // stride + 1]


def _torque_stats(torque: np.ndarray) -> np.ndarray:
    """(W, 12): mean then central moments 2, 3, 4 of each torque channel, channel-major.

    Written out rather than ``scipy.stats.moment`` (the published code's call, same formula):
    one demeaning instead of three, several times faster on a flight's windows.
    """
    mean = torque.mean(axis=1, keepdims=True)
    d = torque - mean
    d2 = d * d
    stats = (mean[:, 0], d2.mean(axis=1), (d2 * d).mean(axis=1), (d2 * d2).mean(axis=1))
    return np.stack(stats, axis=2).reshape(torque.shape[0], 12)


@lru_cache(maxsize=64)
def _sos(lo: float, hi: float, fs: float) -> np.ndarray:
    return scipy.signal.iirfilter(10, [lo, hi], rs=60, btype="band", ftype="cheby2", fs=fs, output="sos")


@lru_cache(maxsize=8)
def _fast_tables(
    bands: tuple[tuple[float, float], ...], fs: float, n: int, rank: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-band tables of the fast extractor.

    Returns rfft-bin weights (2 * (n//2+1), B) float32 (|H|^2 with the one-sided Parseval factor,
    /n, repeated for the interleaved real and imaginary parts),
    projections (n, B + B*rank) float32 (the mean cross-term vectors M_b 1, then each band's
    leading eigenvectors of the zero-mean edge correction), the eigenvalues (B*rank,), and the
    step energies 1' M_b 1 (B,), where M_b is the exact energy form T_b' T_b of the filter
    started from rest (T_b: truncated convolution by the impulse response).
    """
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    fold = np.full(freqs.shape, 2.0)
    fold[0] = 1.0
    if n % 2 == 0:
        fold[-1] = 1.0
    ones = np.ones(n)
    impulse = np.zeros(n)
    impulse[0] = 1.0
    weights, cross, vecs, vals, step = [], [], [], [], []
    for lo, hi in bands:
        sos = _sos(lo, hi, fs)
        t_mat = scipy.linalg.toeplitz(scipy.signal.sosfilt(sos, impulse), np.zeros(n))
        exact = t_mat.T @ t_mat
        _, h = scipy.signal.sosfreqz(sos, worN=freqs, fs=fs)
        h2 = np.abs(h) ** 2
        weights.append(np.repeat(h2 * fold / n, 2))
        cross.append(exact @ ones)
        step.append(ones @ exact @ ones)
        if rank:
            circular = scipy.linalg.toeplitz(np.fft.irfft(h2, n=n))
            d = exact - circular
            d = d - d.mean(axis=0, keepdims=True) - d.mean(axis=1, keepdims=True) + d.mean()  # C d C
            ev, u = np.linalg.eigh(d)
            top = np.argsort(-np.abs(ev))[:rank]
            vecs.append(u[:, top])
            vals.append(ev[top])
    proj = np.column_stack(cross + vecs) if rank else np.column_stack(cross)
    return (
        np.column_stack(weights).astype(np.float32),
        proj.astype(np.float32),
        np.concatenate(vals) if rank else np.empty(0),
        np.array(step),
    )
