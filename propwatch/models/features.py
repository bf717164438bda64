"""Window features: band energies of every signal plus torque statistics.

Two extractors share one layout (``FeatureConfig.names``): ``n_bands * C`` band energies,
band-major (index ``band * C + channel``), each channel's energies divided by its largest
+ 0.001, then ``[mean, m2, m3, m4]`` (central moments) of each torque channel when torque is
among the signals. With the default 21 bands and all 10 channels that is 222 features.

``cross=True`` (not in the paper) inserts, between the energies and the torque statistics,
``n_bands * P`` correlations, band-major: for each of the ``CROSS_PAIRS`` present, the
correlation of the two channels' band-passed demeaned windows (390 features with all signals).
They carry the relative sign of acc and gyro axes at the 1/rev frequency, which tells opposite
rotors apart where the energies cannot (see ``CROSS_PAIRS``).

- ``reference``: the published code: a 10th-order Chebyshev-II band-pass (60 dB, second-order
  sections) per band, run from rest over each window, energy = sum of squares of the output.
- ``fast``: the same energies as quadratic forms. The filter run from rest over a window is a
  lower-triangular Toeplitz matrix T_b, so a band's energy is x' M_b x with M_b = T_b' T_b.
  On zero-mean windows M_b has ``rank`` eigenvalues that matter (about twice the band's width
  times the window's length, plus the transition bands) above a flat floor of about 1e-6 of
  the largest: the Chebyshev-II stop band is equiripple at -60 dB. The energy is then
  ``sum_k (lambda_k - floor) (u_k . x)^2 + floor |x - mean|^2`` plus the mean's exact terms,
  all from one float32 matrix product of a flight's windows with the ``B * (rank + 1) + 1``
  vectors u_k, M_b 1 and 1/n (the mean). Not one FFT per window weighted by the filters'
  |H(f)|^2: the filters ring for longer than a window, so the start from rest, which no FFT
  weighting sees, decides many low-energy features. Eigenvalues come in pairs, so ``rank`` is
  even. ``benchmarks/bench_features.py`` measures speed and agreement with the reference.
- Windows go into float32 less an offset (the chunk's mean, or each window's first sample), so
  gravity on acc z costs no precision; the torque moments come from float64 power sums:
  running sums along the flight for every window of a signal matrix (``matrix_features``),
  direct sums for loose windows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from propwatch.cache import cached_arrays
from propwatch.errors import IncompatibleFlightError, InvalidValueError, ModelError
from propwatch.flight import SIGNAL_CHANNELS, SIGNALS, Flight, merge_gaps, spans_gap
from propwatch.hops import EDGE_S, ground_intervals
from propwatch.models.blas import single_thread, threads

EXTRACTORS = ("fast", "reference")
#: The paper's vehicle's log rate and its window and stride there (samples); a model at another
#: rate keeps the window and stride in seconds.
PAPER_RATE_HZ, PAPER_WINDOW, PAPER_STRIDE = 222.0, 256, 32
#: The paper's bands: 5 Hz wide from 1 Hz, up to one band width (the filters' transition) below
#: Nyquist. At 222 Hz that is the published code's [1, 6), [6, 11) ... [101, 106) Hz.
BAND_LOW_HZ, BAND_WIDTH_HZ = 1.0, 5.0


def bands_for(fs: float, low: float = BAND_LOW_HZ, high: float | None = None, width: float = BAND_WIDTH_HZ) -> tuple[tuple[float, float], ...]:
    """Bands of ``width`` Hz from ``low`` up to ``high`` (default: one band width below ``fs / 2``)."""
    if not (width > 0 and low > 0 and np.isfinite(fs) and fs > 0):
        raise InvalidValueError(f"bad bands: low {low:g} Hz and width {width:g} Hz must be positive")
    top = fs / 2 - width if high is None else float(high)
    n = int(np.floor((top - low) / width + 1e-9))
    if n < 1:
        raise InvalidValueError(
            f"no {width:g} Hz band from {low:g} Hz fits below {top:g} Hz at {fs:g} Hz (Nyquist {fs / 2:g} Hz): "
            "the rate is too low for these bands"
        )
    return tuple((low + k * width, low + (k + 1) * width) for k in range(n))


def parse_bands(text: str, fs: float) -> tuple[tuple[float, float], ...]:
    """``LO:HI:WIDTH`` (Hz) -> bands of WIDTH from LO up to HI."""
    try:
        lo, hi, width = (float(x) for x in text.split(":"))
    except ValueError:
        raise InvalidValueError(f"bad bands {text!r}: expected LOW:HIGH:WIDTH in Hz, e.g. 1:106:5") from None
    return bands_for(fs, lo, hi, width)


DEFAULT_BANDS: tuple[tuple[float, float], ...] = bands_for(PAPER_RATE_HZ)


#: Channels a signal set may name one by one: the IMU's axes (a partial IMU, such as a Crazyflie's
#: gyro and acc z). The torque statistics need all three torque commands, thrust is one channel.
AXIS_CHANNELS = (*SIGNAL_CHANNELS["acc"], *SIGNAL_CHANNELS["gyro"])


def _signal_items(items: Sequence[str]) -> tuple[str, ...]:
    """Signals and IMU axes (``acc,gyro`` or ``gyro,acc_z,torque,thrust``) in canonical order, a
    group named whole when all its channels are in."""
    given = tuple(str(i).strip() for i in items)
    known = {*SIGNALS, *AXIS_CHANNELS}
    bad = [i for i in given if i not in known]
    chans = [c for i in given for c in SIGNAL_CHANNELS.get(i, (i,))]
    if bad or not given or len(set(chans)) != len(chans):
        raise InvalidValueError(
            f"bad signal set {','.join(given) or '(empty)'}: use signals of {','.join(SIGNALS)} or IMU axes "
            f"({','.join(AXIS_CHANNELS)}), each once"
        )
    out = []
    for g in SIGNALS:
        mine = [c for c in SIGNAL_CHANNELS[g] if c in chans]
        out += [g] if len(mine) == len(SIGNAL_CHANNELS[g]) else mine
    return tuple(out)


def slowest_rate(flights: Sequence[Flight], signals: Sequence[str]) -> float:
    """The slowest nominal rate (Hz, rounded down to a whole Hz within 0.1 %) at which any of ``flights`` logs any of
    ``signals``: the rate ``propwatch train --rate auto`` trains at."""
    rates = [getattr(f, s).nominal_rate_hz for f in flights for s in signals if getattr(f, s) is not None]
    if not rates:
        raise InvalidValueError(f"no flight logs {', '.join(signals)}")
    return float(math.floor(min(rates) * (1 + 1e-3)))  # within 0.1 %: a float grid at 180 Hz is 179.9999 Hz
TORQUE_STATS = ("mean", "m2", "m3", "m4")
#: Channel pairs of the optional ``cross`` block: in each band, the correlation of the two
#: channels' band-passed (demeaned) windows. A propeller's 1/rev force is the same on opposite
#: rotors of one spin, but its yaw torque (r x F) changes sign with the rotor's position: seen
#: from rotor 1, the opposite rotor's vibration has acc z and gyro z flipped. The mirror onto a
#: neighbour of opposite spin flips acc y, gyro x and gyro z. These are the acc/gyro pairs whose
#: sign one of the two maps flips (acc_x*gyro_y and acc_y*gyro_x flip under neither). Band
#: energies are blind to these signs.
CROSS_PAIRS: tuple[tuple[str, str], ...] = (
    ("acc_x", "gyro_z"),
    ("acc_y", "gyro_z"),
    ("gyro_x", "gyro_z"),
    ("gyro_y", "gyro_z"),
    ("acc_x", "gyro_x"),
    ("acc_y", "gyro_y"),
    ("acc_z", "acc_x"),
    ("acc_z", "acc_y"),
)


def cross_pairs_in(channels: tuple[str, ...]) -> tuple[tuple[int, int], ...]:
    """Index pairs into ``channels`` of the cross block's pairs (``CROSS_PAIRS``) that they hold."""
    return tuple((channels.index(a), channels.index(b)) for a, b in CROSS_PAIRS if a in channels and b in channels)


def wants_cross(n_rotors: int, channels: tuple[str, ...]) -> bool:
    """Whether the rotor stage of a vehicle of ``n_rotors`` needs the cross block, and ``channels``
    can feed it. Neighbouring rotors of a hexa or octo are 60° or less apart: the trims alone
    tell them apart only on the larger cuts, the 1/rev's phase on most."""
    return n_rotors > 4 and bool(cross_pairs_in(channels))


_NORM_EPS = 0.001
#: Added under the square root of a correlation's energies: a band with no energy correlates 0.
_CROSS_EPS = 1e-30
#: A flight logged below this fraction of ``fs`` is refused rather than upsampled (the margin
#: is for jitter and dropped samples in a log at the model's rate).
MIN_RATE_FRACTION = 0.98
#: Windows a thread of the fast extractor takes at a time: its products (about 3 MB) stay in
#: cache between the two matrix products.
CHUNK_WINDOWS = 256


@dataclass(frozen=True)
class FeatureConfig:
    """How windows are cut from a flight and turned into features (stored in every model)."""

    extractor: str = "fast"
    fs: float = 222.0
    window: int = 256
    stride: int = 32
    bands: tuple[tuple[float, float], ...] = DEFAULT_BANDS
    signals: tuple[str, ...] = SIGNALS
    rank: int = 12
    cross: bool = False
    anti_alias: bool = True  # low-pass fast IMU streams before resampling (propwatch.antialias)

    def __post_init__(self) -> None:
        if self.extractor not in EXTRACTORS:
            raise InvalidValueError(f"unknown extractor {self.extractor!r}: use one of {', '.join(EXTRACTORS)}")
        object.__setattr__(self, "signals", _signal_items(self.signals))
        bands = tuple((float(lo), float(hi)) for lo, hi in self.bands)
        if not bands or any(not 0 < lo < hi < self.fs / 2 for lo, hi in bands):
            raise InvalidValueError(f"bands must satisfy 0 < low < high < fs/2 = {self.fs / 2:g} Hz")
        object.__setattr__(self, "bands", bands)
        if self.cross and not self.cross_pairs:
            raise InvalidValueError(
                f"the cross block correlates acc and gyro axes; signals {','.join(self.signals)} have none of its pairs"
            )
        if self.window < 16 or self.stride < 1 or self.fs <= 0 or not 1 <= self.rank < self.window - 1:
            raise InvalidValueError(
                f"bad window settings: window {self.window}, stride {self.stride}, fs {self.fs}, rank {self.rank}"
            )

    # ---- layout ---------------------------------------------------------------------
    # Cached: the cascade asks for these on every prediction, a replay once a window.
    @cached_property
    def channels(self) -> tuple[str, ...]:
        """Channel names in canonical order (acc_x ... thrust) for the chosen signals."""
        return tuple(c for s in self.signals for c in SIGNAL_CHANNELS.get(s, (s,)))

    @property
    def streams(self) -> tuple[str, ...]:
        """The flight streams the signals come from (``acc`` for ``acc_z``), in canonical order."""
        return tuple(g for g in SIGNALS if any(c in SIGNAL_CHANNELS[g] for c in self.channels))

    @cached_property
    def stream_columns(self) -> np.ndarray | None:
        """Columns of the channels among all the streams' channels; None when they are all of them."""
        every = [c for g in self.streams for c in SIGNAL_CHANNELS[g]]
        if list(self.channels) == every:
            return None
        cols = np.array([every.index(c) for c in self.channels])
        cols.setflags(write=False)
        return cols

    @property
    def top_hz(self) -> float | None:
        """The upper edge of the highest band when fast IMU streams are low-passed, else None."""
        return max(hi for _, hi in self.bands) if self.anti_alias else None

    @property
    def n_bands(self) -> int:
        return len(self.bands)

    @property
    def has_torque(self) -> bool:
        return "torque" in self.signals

    @cached_property
    def cross_pairs(self) -> tuple[tuple[int, int], ...]:
        """Column pairs (into ``channels``) of the cross block; empty unless ``cross``."""
        return cross_pairs_in(self.channels) if self.cross else ()

    @cached_property
    def _cross_columns(self) -> tuple[list[int], list[int]]:
        """The first and the second channel of every cross pair, as index lists."""
        return [a for a, _ in self.cross_pairs], [b for _, b in self.cross_pairs]

    @property
    def n_features(self) -> int:
        return self.n_bands * (len(self.channels) + len(self.cross_pairs)) + (12 if self.has_torque else 0)

    @property
    def names(self) -> tuple[str, ...]:
        """One name per feature, e.g. ``acc_x@1-6Hz``, ``acc_x*gyro_z@81-86Hz`` and ``torque_roll:m2``."""
        out = [f"{c}@{lo:g}-{hi:g}Hz" for lo, hi in self.bands for c in self.channels]
        ch = self.channels
        out += [f"{ch[a]}*{ch[b]}@{lo:g}-{hi:g}Hz" for lo, hi in self.bands for a, b in self.cross_pairs]
        if self.has_torque:
            out += [f"{c}:{s}" for c in SIGNAL_CHANNELS["torque"] for s in TORQUE_STATS]
        return tuple(out)

    def band_energies(self, features: np.ndarray) -> np.ndarray:
        """The normalised band energies of (W, F) features as (W, n_bands, C)."""
        f = np.asarray(features)
        n = self.n_bands * len(self.channels)
        return f[:, :n].reshape(f.shape[0], self.n_bands, len(self.channels))

    def correlations(self, features: np.ndarray) -> np.ndarray | None:
        """The cross block of (W, F) features as (W, n_bands, P), pairs in ``cross_pairs``
        order; None without it."""
        if not self.cross_pairs:
            return None
        f = np.asarray(features)
        n = self.n_bands * len(self.channels)
        p = len(self.cross_pairs)
        return f[:, n : n + self.n_bands * p].reshape(f.shape[0], self.n_bands, p)

    def torque_stats(self, features: np.ndarray) -> np.ndarray | None:
        """(W, 3, 4) [mean, m2, m3, m4] of torque roll, pitch, yaw; None without torque."""
        if not self.has_torque:
            return None
        f = np.asarray(features)
        return f[:, -12:].reshape(f.shape[0], 3, 4)

    # ---- windows and features -------------------------------------------------------------
    def windows(self, flight: Flight) -> tuple[np.ndarray, np.ndarray]:
        """(t_end (W,), windows (W, window, C)) of a flight resampled at ``fs``, those that span
        no gap."""
        matrix, t = self.signal_matrix(flight)
        keep = self.gap_free(flight, t)
        return window_times(t, self.window, self.stride)[keep], sliding_windows(matrix, self.window, self.stride)[keep]

    def gap_free(self, flight: Flight, t: np.ndarray) -> np.ndarray:
        """(W,) True for each window of the grid ``t`` (as :func:`window_times`) that spans no gap
        of the streams the features use (:data:`propwatch.flight.GAP_S`) and no ground time
        (:func:`propwatch.hops.ground_intervals`)."""
        end = window_times(t, self.window, self.stride)
        start = t[:: self.stride][: end.shape[0]]
        gaps = merge_gaps(*(getattr(flight, s).gaps() for s in self.streams))
        keep = ~spans_gap(start, end, gaps)
        ground = ground_intervals(flight)
        in_air = ~spans_gap(start, end, ground)
        if end.shape[0] and not (keep & in_air).any():
            raise InvalidValueError(
                f"flight {flight.source.path or '(in memory)'} has no {self.window / self.fs:.2f} s stretch "
                + ("without a gap in its signals: no window can be cut" if not keep.any() else
                   f"in the air without a gap, {EDGE_S:g} s from a take-off or landing: no window can be cut")
            )
        keep &= in_air
        return keep

    @classmethod
    def at_rate(cls, fs: float, bands: tuple[tuple[float, float], ...] | None = None, **kw: Any) -> FeatureConfig:
        """A config at ``fs`` Hz: the paper's window and stride in seconds and, unless given, its
        5 Hz bands up to what ``fs`` supports (at 222 Hz exactly the paper's features)."""
        if not (np.isfinite(fs) and fs > 0):
            raise InvalidValueError(f"the feature rate must be a positive number of Hz, got {fs}")
        window = int(round(PAPER_WINDOW * fs / PAPER_RATE_HZ))
        stride = max(1, int(round(PAPER_STRIDE * fs / PAPER_RATE_HZ)))
        return cls(fs=float(fs), window=window, stride=stride, bands=bands or bands_for(fs), **kw)

    @property
    def rate_summary(self) -> str:
        """The rate, window and bands in one line (what ``propwatch info`` prints of a model)."""
        return (f"{self.fs:g} Hz, windows of {self.window} samples ({self.window / self.fs:.2f} s) every {self.stride} "
                f"({self.stride / self.fs * 1e3:.0f} ms), {self.n_bands} bands of "
                f"{self.bands[0][1] - self.bands[0][0]:g} Hz from {self.bands[0][0]:g} to {self.bands[-1][1]:g} Hz")

    def check_streams(self, rates_hz: Mapping[str, float], name: str, absent: Sequence[str] = ()) -> None:
        """Refuse a flight whose streams (name -> nominal rate in Hz) lack a signal of this config or log
        one too slowly for features at ``fs``."""
        missing = [s for s in self.streams if s not in rates_hz]
        if missing:
            raise IncompatibleFlightError(
                f"flight {name} lacks {', '.join(missing)} (has {', '.join(rates_hz) or 'no signals'}); "
                f"these features need {','.join(self.signals)}"
            )
        lacking = [c for c in self.channels if c in absent]
        if lacking:
            raise IncompatibleFlightError(
                f"flight {name} does not log {', '.join(lacking)} (a partial IMU); these features need "
                f"{','.join(self.signals)}: train on the axes it has (--signals)"
            )
        rate = min(rates_hz[s] for s in self.streams)
        if rate < MIN_RATE_FRACTION * self.fs:
            raise IncompatibleFlightError(
                f"flight {name} logs its signals at {rate:.1f} Hz, too low for features at {self.fs:g} Hz "
                f"(need at least {MIN_RATE_FRACTION * self.fs:.0f} Hz)"
            )

    def signal_matrix(self, flight: Flight) -> tuple[np.ndarray, np.ndarray]:
        """The flight's (N, C) signals resampled at ``fs`` and their times (N,)."""
        name = flight.source.path or "(in memory)"
        self.check_streams({k: s.nominal_rate_hz for k, s in flight.streams().items()}, name, flight.absent_channels)
        # only the streams the features use are resampled (and they alone set the time grid)
        unused = {n: None for n in ("torque", "thrust", "motors", "attitude") if n not in self.streams}
        grid = replace(flight, **unused).resample(self.fs, self.top_hz)
        matrix = self.columns_of(grid.signal_matrix(self.streams))
        if matrix.shape[0] < self.window:
            raise InvalidValueError(
                f"flight {name} is {matrix.shape[0] / self.fs:.2f} s long; a window needs "
                f"{self.window / self.fs:.2f} s"
            )
        return matrix, getattr(grid, self.streams[0]).t

    def columns_of(self, matrix: np.ndarray) -> np.ndarray:
        """The config's channels of an (N, all channels of ``streams``) matrix."""
        cols = self.stream_columns
        return matrix if cols is None else matrix[:, cols]

    def extract(self, windows: np.ndarray) -> np.ndarray:
        """Features (W, n_features) float64 of windows (W, window, C) with this config's extractor."""
        w = np.asarray(windows)
        if w.ndim != 3 or w.shape[1:] != (self.window, len(self.channels)):
            raise ModelError(
                f"windows of shape {w.shape} do not fit this feature config: expected "
                f"(W, {self.window}, {len(self.channels)}) for channels {','.join(self.channels)}"
            )
        w = w.astype(np.float64, copy=False)
        i = self._torque_column()
        if self.extractor == "reference":
            energies, cross = self._reference_bands(w)
            return _joined(_normalised(energies), cross, None if i < 0 else _moments(w[:, :, i : i + 3]))
        out = np.empty((w.shape[0], self.n_features))

        def chunk(lo: int, hi: int) -> None:
            part = np.moveaxis(w[lo:hi], 2, 0)  # (C, w, window)
            offset = part[:, :, :1]  # each row's first sample
            x = np.ascontiguousarray(part - offset, dtype=np.float32).reshape(-1, self.window)
            self._fast_into(out[lo:hi], x, offset[:, :, 0])
            if i >= 0:
                out[lo:hi, -12:] = _stat_columns(_moments(w[lo:hi, :, i : i + 3]))

        _in_chunks(w.shape[0], chunk)
        return out

    def matrix_features(self, matrix: np.ndarray) -> np.ndarray:
        """Features (W, n_features) of every window of an (N, C) signal matrix at ``fs``: the same
        values as ``extract(sliding_windows(matrix, window, stride))``, faster for ``fast``
        (moments from running sums, no copy of the overlapping windows in float64)."""
        m = np.asarray(matrix, dtype=np.float64)
        if m.ndim != 2 or m.shape[1] != len(self.channels):
            raise ModelError(f"a signal matrix of shape {m.shape} does not fit channels {','.join(self.channels)}")
        if self.extractor == "reference" or m.shape[0] < self.window:
            return self.extract(sliding_windows(m, self.window, self.stride))
        n_w = (m.shape[0] - self.window) // self.stride + 1
        out = np.empty((n_w, self.n_features))
        i = self._torque_column()

        def chunk(lo: int, hi: int) -> None:
            part = m[lo * self.stride : (hi - 1) * self.stride + self.window]
            centre = part[:: self.stride].mean(axis=0)  # near the mean is enough for an offset
            signals = np.empty((m.shape[1], part.shape[0]), dtype=np.float32)  # (C, n)
            np.subtract(part.T, centre[:, None], out=signals, casting="same_kind")
            rows = np.lib.stride_tricks.sliding_window_view(signals, self.window, axis=1)[:, :: self.stride]
            self._fast_into(out[lo:hi], rows.reshape(-1, self.window), centre[:, None])
            if i >= 0:
                out[lo:hi, -12:] = _stat_columns(_running_moments(part[:, i : i + 3], self.window, self.stride))

        _in_chunks(n_w, chunk)
        return out

    def flight_features(self, flight: Flight) -> tuple[np.ndarray, np.ndarray]:
        """(t_end (W,), features (W, F)) for every window of a flight that spans no gap."""
        matrix, t = self.signal_matrix(flight)
        keep = self.gap_free(flight, t)
        return window_times(t, self.window, self.stride)[keep], self.matrix_features(matrix)[keep]

    def _torque_column(self) -> int:
        return self.channels.index("torque_roll") if self.has_torque else -1

    def _reference_bands(self, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The published loop, one window at a time, one filter per band: energies (W, n_bands, C),
        and with ``cross`` the correlations (W, n_bands * P) of the band-passed demeaned windows
        (the output less the mean's step response, by linearity)."""
        import scipy.signal

        bank = [_sos(lo, hi, self.fs) for lo, hi in self.bands]
        steps = [scipy.signal.sosfilt(sos, np.ones(self.window))[:, None] for sos in bank]
        pairs = self.cross_pairs
        a, b = self._cross_columns
        out = np.empty((windows.shape[0], self.n_bands, windows.shape[2]))
        cross = np.empty((windows.shape[0], self.n_bands, len(pairs)))
        for k, win in enumerate(windows):
            mean = win.mean(axis=0)
            for j, sos in enumerate(bank):
                y = scipy.signal.sosfilt(sos, win, axis=0)
                out[k, j] = np.sum(y * y, axis=0)
                if pairs:
                    d = y - steps[j] * mean
                    e = np.sum(d * d, axis=0)
                    cross[k, j] = np.sum(d[:, a] * d[:, b], axis=0) / np.sqrt(e[a] * e[b] + _CROSS_EPS)
        return out, (np.clip(cross, -1.0, 1.0).reshape(windows.shape[0], -1) if pairs else None)

    def _fast_into(self, out: np.ndarray, x: np.ndarray, offset: np.ndarray) -> None:
        """Write the normalised band energies (and with ``cross`` the correlations) of windows
        into ``out`` (w, n_features), leaving the torque statistics' columns alone.

        ``x`` (C * w, window) float32, channel-major, holds the windows less an ``offset``
        (broadcast to (C, w)) that takes out most of their mean (gravity on acc z), so float32
        loses nothing to it. The projections and their squares are float32; the means, the
        sums of squares about them and the mean's exact terms are added in float64. The cross
        block is the same quadratic forms with two channels' projections.
        """
        proj, floor, step = _fast_tables(self.bands, self.fs, self.window, self.rank)
        nb, rank = self.n_bands, self.rank
        n_w = out.shape[0]
        n_c = x.shape[0] // n_w
        z = x @ proj  # (C * w, rank * B + B + 1): sqrt(lambda - floor) u . x (k-major), c_b . x, mean
        u = z[:, : rank * nb].reshape(-1, rank, nb)
        m_rel = z[:, -1].astype(np.float64)  # the mean less the offset
        spread = np.maximum(np.einsum("ij,ij->i", x, x).astype(np.float64) - self.window * m_rel**2, 0.0)
        quad = np.einsum("ikb,ikb->ib", u, u)  # sum_k (lambda_k - floor) (u_k . x)^2
        m = (m_rel.reshape(n_c, n_w) + offset).reshape(-1)
        # floor |x - mean|^2, and the mean's terms, exact: 2 m (c_b . x - m_rel 1'M_b 1) + m^2 1'M_b 1
        e = np.column_stack([spread, m * (m - 2.0 * m_rel)]) @ np.stack([floor, step])
        e += quad
        e += (2.0 * m)[:, None] * z[:, rank * nb : -1]
        np.maximum(e, 0.0, out=e)
        e /= e.max(axis=1, keepdims=True) + _NORM_EPS  # each channel over its largest + 0.001
        n_bands = nb * n_c
        out[:, :n_bands] = e.reshape(n_c, n_w, nb).transpose(1, 2, 0).reshape(n_w, n_bands)  # band-major
        pairs = self.cross_pairs
        if not pairs:
            return
        a, b = self._cross_columns
        uc, xc, mc = u.reshape(n_c, n_w, rank, nb), x.reshape(n_c, n_w, -1), m_rel.reshape(n_c, n_w)
        cov = np.einsum("pwkb,pwkb->pwb", uc[a], uc[b]).astype(np.float64)
        dots = np.einsum("pwt,pwt->pw", xc[a], xc[b]).astype(np.float64)
        cov += (dots - self.window * mc[a] * mc[b])[:, :, None] * floor
        ec = np.maximum(quad + spread[:, None] * floor, 0.0).reshape(n_c, n_w, nb)  # energies about the mean
        corr = np.clip(cov / np.sqrt(ec[a] * ec[b] + _CROSS_EPS), -1.0, 1.0)
        out[:, n_bands : n_bands + nb * len(pairs)] = corr.transpose(1, 2, 0).reshape(n_w, -1)  # band-major

    # ---- storage ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "extractor": self.extractor,
            "fs": self.fs,
            "window": self.window,
            "stride": self.stride,
            "bands": [list(b) for b in self.bands],
            "signals": list(self.signals),
            "rank": self.rank,
            "cross": self.cross,
            "anti_alias": self.anti_alias,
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
                int(d["rank"]),
                bool(d.get("cross", False)),  # absent in models of 0.2.0: the paper's features
                bool(d.get("anti_alias", False)),  # absent before format 8 (0.7.0), which resampled without it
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


def _in_chunks(n: int, work: Callable[[int, int], None]) -> None:
    """``work(lo, hi)`` over chunks of ``CHUNK_WINDOWS`` windows, a thread per usable core up to
    ``blas.threads()`` (numpy's products and ufuncs release the GIL), each with one-thread BLAS:
    OpenBLAS's own threads spin while they wait for a core on a busy machine."""
    spans = [(lo, min(lo + CHUNK_WINDOWS, n)) for lo in range(0, n, CHUNK_WINDOWS)]
    cores = threads()
    with single_thread():
        if len(spans) == 1 or cores == 1:
            for lo, hi in spans:
                work(lo, hi)
            return
        with ThreadPoolExecutor(min(len(spans), cores)) as pool:
            for f in [pool.submit(work, lo, hi) for lo, hi in spans]:
                f.result()


def _normalised(energies: np.ndarray) -> np.ndarray:
    """(W, B * C) band-major features of (W, B, C) energies: each channel over its largest + 0.001."""
    e = energies / (energies.max(axis=1, keepdims=True) + _NORM_EPS)
    return e.reshape(e.shape[0], -1)


def _joined(bands: np.ndarray, cross: np.ndarray | None, torque: np.ndarray | None) -> np.ndarray:
    """Band features (W, B * C), then the cross block (W, B * P) if any, then with torque its
    (4, W, 3) moments channel-major."""
    parts = [bands] + ([] if cross is None else [cross])
    if torque is not None:
        parts.append(_stat_columns(torque))
    return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)


def _stat_columns(moments: np.ndarray) -> np.ndarray:
    """(W, 12) feature columns, channel-major, of (4, W, 3) torque moments."""
    return moments.transpose(1, 2, 0).reshape(-1, 12)


def _moments(windows: np.ndarray) -> np.ndarray:
    """(4, W, C): mean and central moments 2, 3, 4 of each window (W, window, C) and channel.

    Written out rather than ``scipy.stats.moment`` (the published code's call, same formula):
    one demeaning instead of three, on a channel-major copy so every sum runs along contiguous
    memory, several times faster on a flight's windows.
    """
    d = np.moveaxis(windows, 2, 0).astype(np.float64, order="C")  # (C, W, window), a copy: demeaned in place
    n = d.shape[2]
    mean = d.sum(axis=2) / n
    d -= mean[:, :, None]
    d2 = d * d
    m = np.stack([mean, d2.sum(axis=2), np.einsum("cwn,cwn->cw", d2, d), np.einsum("cwn,cwn->cw", d2, d2)])
    m[1:] /= n
    return m.transpose(0, 2, 1)


def _running_moments(matrix: np.ndarray, window: int, stride: int) -> np.ndarray:
    """:func:`_moments` of every window of an (N, C) matrix from running power sums.

    Each power is summed over blocks of gcd(window, stride) samples once, and a window's sum
    is a difference of the blocks' running sum, several times faster than running sums over
    samples. The powers are of each channel about (nearly) its mean over the matrix, so the
    raw-to-central conversion loses no more than about 1e-12 relative (tested against the
    direct formula). Channels go first so every reduction runs along contiguous memory (twice
    as fast as samples first).
    """
    centre = matrix[::stride].mean(axis=0)  # near the mean is all the precision needs
    g = math.gcd(window, stride)
    n_c = matrix.shape[1]
    n_w = (matrix.shape[0] - window) // stride + 1
    used = (n_w - 1) * stride + window  # samples inside some window, a multiple of g
    powers = np.empty((4, n_c, used))  # a, a^2, a^3, a^4 of a = matrix - centre
    np.subtract(matrix[:used].T, centre[:, None], out=powers[0])
    for p in range(1, 4):
        np.multiply(powers[p - 1], powers[0], out=powers[p])
    running = np.zeros((4, n_c, used // g + 1))
    np.cumsum(powers.reshape(4, n_c, -1, g).sum(axis=3), axis=2, out=running[:, :, 1:])
    step, span = stride // g, window // g
    ends, starts = running[:, :, span::step][:, :, :n_w], running[:, :, : (n_w - 1) * step + 1 : step]
    a1, a2, a3, a4 = (ends - starts) * (1.0 / window)  # E[a^p] of each window (C, W)
    sq = a1 * a1
    m2 = np.maximum(a2 - sq, 0.0)
    m3 = a3 - a1 * (3.0 * a2 - 2.0 * sq)
    m4 = np.maximum(a4 - a1 * (4.0 * a3 - a1 * (6.0 * a2 - 3.0 * sq)), 0.0)
    return np.stack([a1 + centre[:, None], m2, m3, m4]).transpose(0, 2, 1)


@lru_cache(maxsize=64)
def _sos(lo: float, hi: float, fs: float) -> np.ndarray:
    import scipy.signal

    return scipy.signal.iirfilter(10, [lo, hi], rs=60, btype="band", ftype="cheby2", fs=fs, output="sos")


#: Changes when ``_fast_tables`` computes something else, so no stale cached table is read.
_TABLES_VERSION = 1


@lru_cache(maxsize=8)
def _fast_tables(
    bands: tuple[tuple[float, float], ...], fs: float, n: int, rank: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-band tables of the fast extractor, from M_b = T_b' T_b (T_b: the filter from rest),
    computed once per machine and kept in the cache folder (``propwatch.cache``).

    Returns the projections (n, B*rank + B + 1) float32: for each band its ``rank`` leading
    eigenvectors u_k of C M_b C (C: removes the mean) scaled by sqrt(lambda_k - floor_b),
    k-major (column k * B + b), then the mean cross-term vectors M_b 1, then 1/n (the window
    mean); the floors (B,), the mean of the remaining eigenvalues; the step energies 1' M_b 1 (B,).
    """
    parts = {"version": _TABLES_VERSION, "bands": bands, "fs": fs, "n": n, "rank": rank}
    shapes = {"proj": (n, len(bands) * (rank + 1) + 1), "floors": (len(bands),), "step": (len(bands),)}
    t = cached_arrays("features", parts, lambda: _compute_fast_tables(bands, fs, n, rank), shapes)
    return t["proj"], t["floors"], t["step"]


def _compute_fast_tables(bands: tuple[tuple[float, float], ...], fs: float, n: int, rank: int) -> dict[str, np.ndarray]:
    import scipy.linalg
    import scipy.signal

    impulse = np.zeros(n)
    impulse[0] = 1.0
    ones = np.ones(n)
    centre = np.eye(n) - 1.0 / n
    cross, vecs, floors, step = [], [], [], []
    for lo, hi in bands:
        t_mat = scipy.linalg.toeplitz(scipy.signal.sosfilt(_sos(lo, hi, fs), impulse), np.zeros(n))
        exact = t_mat.T @ t_mat
        ev, u = np.linalg.eigh(centre @ exact @ centre)
        ev, u = ev[::-1], u[:, ::-1]  # descending; the last is the mean's 0
        floor = float(ev[rank:-1].mean())
        vecs.append(u[:, :rank] * np.sqrt(np.maximum(ev[:rank] - floor, 0.0)))
        floors.append(floor)
        cross.append(exact @ ones)
        step.append(ones @ exact @ ones)
    k_major = np.stack(vecs, axis=2).reshape(n, -1)  # (n, rank, B) -> column k * B + b
    return {
        "proj": np.column_stack([k_major] + cross + [ones / n]).astype(np.float32),
        "floors": np.array(floors),
        "step": np.array(step),
    }
