"""Band spectra of the current window, the spectrogram of the whole flight, torque statistics,
and the rotor frequency they mark.

Nothing here computes features: the band energies and torque moments come from the model's
feature vectors through ``FeatureConfig.band_energies`` / ``torque_stats``.
"""

from __future__ import annotations

import struct
import warnings
import zlib
from collections.abc import Mapping

import numpy as np
import scipy.signal

from propwatch.flight import Flight, Stream
from propwatch.models.transfer import RotorHz, combined_axes, rotor_frequency, spectrum_line
from propwatch.vehicle import Vehicle
from propwatch.viz.colors import viridis_rgb

#: Spectrogram images wider than this are averaged down column-wise (long logs).
MAX_SPECTROGRAM_COLUMNS = 4096
#: Empty pixel rows between two channels' blocks in the spectrogram.
BLOCK_GAP = 1
#: The spectrogram's 256 colours: 255 viridis levels, then the gap's dark grey. As a palette PNG
#: the image takes a third of the space of raw RGB, less after deflate.
PALETTE = np.vstack([viridis_rgb(np.linspace(0.0, 1.0, 255)), [[24, 24, 24]]]).astype(np.uint8)
_GAP = 255


def band_layout(bands: tuple[tuple[float, float], ...], n_axes: int) -> tuple[list[np.ndarray], float]:
    """Bar positions for a signal with ``n_axes`` channels drawn side by side in each band.

    Returns one abscissa array (band centres shifted per axis, Hz) per axis and the bar width.
    """
    lo = np.array([b[0] for b in bands])
    hi = np.array([b[1] for b in bands])
    centre = (lo + hi) / 2
    width = float(np.min(hi - lo)) * 0.8 / n_axes
    shifts = (np.arange(n_axes) - (n_axes - 1) / 2) * width
    return [centre + s for s in shifts], width


def standardised_moments(stats: np.ndarray) -> np.ndarray:
    """(W, 3, 4) [mean, m2, m3, m4] per torque axis -> (W, 3, 4) [mean, variance, skewness,
    kurtosis]: skewness m3 / m2^1.5, kurtosis m4 / m2^2 (NaN where the variance is zero)."""
    mean, m2, m3, m4 = (stats[..., i] for i in range(4))
    with np.errstate(divide="ignore", invalid="ignore"):
        skew = np.where(m2 > 0, m3 / np.power(m2, 1.5), np.nan)
        kurt = np.where(m2 > 0, m4 / np.square(m2), np.nan)
    return np.stack([mean, m2, skew, kurt], axis=-1)


def spectrogram_levels(energies: np.ndarray, total: int | None = None) -> tuple[np.ndarray, int]:
    """Palette indices (rows, columns) of the band energies (W, n_bands, C) over the flight and
    the column step.

    One block of ``n_bands`` pixel rows per channel (channel 0 at the top, low frequencies at
    the bottom of each block), one column per window (``step`` windows averaged per column when
    the flight has more than MAX_SPECTROGRAM_COLUMNS windows). Values are the model's per-channel
    normalised energies (largest band = 1), on a square-root scale so weak bands stay visible,
    in 255 levels. With ``total`` (at least W) the image has the columns of ``total`` windows,
    those past the W given in the gap colour: a live viewer takes images of one entity as a
    stream whose size must not change.
    """
    w, nb, c = energies.shape
    n = max(w, total or 0)
    step = max(1, -(-n // MAX_SPECTROGRAM_COLUMNS))
    cols = -(-n // step)
    e = np.full((cols * step, nb, c), np.nan, dtype=np.float32)
    e[:w] = energies
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the columns not yet given are all NaN
        e = np.nanmean(e.reshape(cols, step, nb, c), axis=1)  # (cols, nb, c)
    empty = np.isnan(e).all(axis=(1, 2))
    blocks = np.sqrt(np.clip(np.nan_to_num(e), 0.0, 1.0))[:, ::-1, :].transpose(2, 1, 0)  # (c, nb, cols)
    levels = np.full((pixel_rows(c, nb), cols), _GAP, dtype=np.uint8)
    for k in range(c):
        top = k * (nb + BLOCK_GAP)
        levels[top : top + nb] = np.where(empty[None, :], _GAP, np.round(blocks[k] * (_GAP - 1))).astype(np.uint8)
    return levels, step


def palette_png(levels: np.ndarray, palette: np.ndarray = PALETTE) -> bytes:
    """An 8-bit palette PNG of ``levels`` (rows, columns) uint8 indices into ``palette`` (256, 3)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    h, w = levels.shape
    rows = np.column_stack([np.zeros(h, np.uint8), levels])  # filter type 0 on every row
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 3, 0, 0, 0))
        + chunk(b"PLTE", np.ascontiguousarray(palette, np.uint8).tobytes())
        + chunk(b"IDAT", zlib.compress(rows.tobytes(), 9))
        + chunk(b"IEND", b"")
    )


def pixel_rows(n_channels: int, n_bands: int) -> int:
    """Pixel rows of the spectrogram image: one per band and channel, plus the gaps."""
    return n_channels * (n_bands + BLOCK_GAP) - BLOCK_GAP


def band_height(n_windows: int, n_channels: int, n_bands: int) -> float:
    """View units per pixel row (one unit per window horizontally) that make the spectrogram of
    ``n_windows`` about twice as wide as tall; at least 1."""
    return max(1.0, round(n_windows / (2.0 * pixel_rows(n_channels, n_bands)), 1))


#: Where a channel's label point sits in its block, from the top in block heights: Rerun draws
#: a point's label below the point, so a point near the top puts the text beside the block.
LABEL_ANCHOR = 0.1


def block_label_positions(n_channels: int, n_bands: int, height: float, n_windows: int) -> np.ndarray:
    """(C, 2) points left of each channel's block (view units), where its label goes."""
    top = np.arange(n_channels) * (n_bands + BLOCK_GAP) * height
    x = -0.09 * n_windows
    return np.column_stack([np.full(n_channels, x), top + LABEL_ANCHOR * n_bands * height]).astype(np.float32)


#: Tick spacings (s) the spectrogram's time axis chooses from, and the most ticks it shows.
_TICK_STEPS_S = (1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0)
MAX_TIME_TICKS = 8


def time_ticks(window_t: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Horizontal positions (window units, one per window) and labels (``10 s``) of round flight
    times on the spectrogram, at most MAX_TIME_TICKS of them."""
    t0, t1 = float(window_t[0]), float(window_t[-1])
    step = next((s for s in _TICK_STEPS_S if (t1 - t0) / s <= MAX_TIME_TICKS), _TICK_STEPS_S[-1])
    ticks = np.arange(np.ceil(t0 / step) * step, t1 + 1e-9, step)
    x = np.searchsorted(window_t, ticks).astype(np.float32) + 0.5
    return x, [f"{t:g} s" for t in ticks]


def spectrogram_bounds(n_windows: int, height: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """View bounds (x, y ranges) that hold the image of ``n_windows`` columns and ``height`` view
    units, the channel labels at its left, the rotor ticks at its right and the time labels
    under it."""
    return (-0.2 * n_windows, 1.08 * n_windows), (-0.03 * height, 1.1 * height)


#: Length of the rotor-frequency ticks beside the spectrogram, in image widths.
ROTOR_TICK = 0.05


def frequency_rows(f: np.ndarray, bands: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Where frequencies ``f`` (Hz) sit in a channel's block, in pixel rows from its top: the
    highest band's upper edge at 0, the lowest band's lower edge at ``n_bands``, linear in each
    band (the image's rows are bands, low frequencies at the foot)."""
    edges = np.array([b[0] for b in bands] + [bands[-1][1]], dtype=np.float64)
    return len(bands) - np.interp(np.asarray(f, dtype=np.float64), edges, np.arange(len(edges), dtype=np.float64))


def rotor_harmonics(rotor_hz: float | None, bands: tuple[tuple[float, float], ...]) -> np.ndarray:
    """The rotor frequency and its harmonics (Hz) that fall inside the bands."""
    if not rotor_hz or rotor_hz <= 0:
        return np.zeros(0)
    k = np.arange(1, int(bands[-1][1] // rotor_hz) + 1)
    f = k * rotor_hz
    return f[(f >= bands[0][0]) & (f < bands[-1][1])]


def rotor_ticks(
    n_channels: int, bands: tuple[tuple[float, float], ...], height: float, n_windows: int, harmonics: np.ndarray
) -> list[np.ndarray]:
    """Short horizontal ticks right of every channel's block at each of ``harmonics`` (Hz): they
    mark the rotor lines without covering the bands they mark (the channel labels are at the
    left)."""
    if len(harmonics) == 0:
        return []
    rows = frequency_rows(harmonics, bands)
    tops = np.arange(n_channels) * (len(bands) + BLOCK_GAP)
    ys = ((tops[:, None] + rows[None, :]) * height).ravel()
    x0, x1 = 1.01 * n_windows, (1.01 + ROTOR_TICK) * n_windows
    return [np.array([[x0, y], [x1, y]], dtype=np.float32) for y in ys]


class RotorLineBlocks:
    """``propwatch.models.transfer.rotor_frequency`` of one flight that comes block by block.

    ``rotor_frequency`` takes each IMU axis's Welch spectrum (half-overlapping segments of
    ``SEGMENT`` samples from ``2 * SEGMENT`` samples on) over the whole flight. Here the segments'
    periodograms are summed as the blocks come and only the samples of the next segment are
    kept, so memory does not grow with the flight; a flight too short for whole segments is kept
    and handed to ``rotor_frequency`` itself. ``rates_hz``: the nominal rate of each stream.
    """

    SEGMENT = 1024

    def __init__(self, vehicle: Vehicle, rates_hz: Mapping[str, float]) -> None:
        self.vehicle = vehicle
        self.rates = {n: float(rates_hz[n]) for n in ("acc", "gyro") if n in rates_hz}
        self._t: dict[str, list[np.ndarray]] = {n: [] for n in self.rates}
        self._v: dict[str, list[np.ndarray]] = {n: [] for n in self.rates}
        self._seen = dict.fromkeys(self.rates, 0)
        self._finite: dict[str, np.ndarray | None] = dict.fromkeys(self.rates)
        self._sum: dict[str, np.ndarray | None] = dict.fromkeys(self.rates)
        self._segments = dict.fromkeys(self.rates, 0)
        self._f: np.ndarray | None = None
        self._summing = False  # once every IMU stream has 2 * SEGMENT samples

    def push(self, block: Mapping[str, Stream]) -> None:
        """Add one block's IMU samples."""
        for n in self.rates:
            s = block.get(n)
            if s is None or len(s) == 0:
                continue
            v = np.asarray(s.values, dtype=np.float64)
            finite = np.isfinite(v).all(axis=0)
            self._finite[n] = finite if self._finite[n] is None else self._finite[n] & finite
            self._t[n].append(s.t)
            self._v[n].append(v)
            self._seen[n] += len(s)
        if not self._summing and self.rates and all(k >= 2 * self.SEGMENT for k in self._seen.values()):
            self._summing = True
        if self._summing:
            for n in self.rates:
                self._sum_segments(n)

    def _sum_segments(self, n: str) -> None:
        """Add the periodograms of every whole segment kept; keep the samples from the next on."""
        if not self._v[n]:
            return
        v = np.concatenate(self._v[n]) if len(self._v[n]) > 1 else self._v[n][0]
        hop = self.SEGMENT // 2
        k = (len(v) - self.SEGMENT) // hop + 1 if len(v) >= self.SEGMENT else 0
        if k > 0:
            x = np.nan_to_num(v[: (k - 1) * hop + self.SEGMENT])  # a non-finite axis is dropped at the end
            f, p = scipy.signal.welch(x, fs=self.rates[n], nperseg=self.SEGMENT, axis=0)
            self._f = f
            self._sum[n] = p * k if self._sum[n] is None else self._sum[n] + p * k
            self._segments[n] += k
            v = v[k * hop :]
        self._v[n], self._t[n] = [v], []

    def result(self) -> RotorHz:
        """The rotors' 1/rev frequency over the samples pushed (as ``rotor_frequency``)."""
        if not self._summing:
            streams = {
                n: Stream(np.concatenate(self._t[n]), np.concatenate(self._v[n])) for n in self.rates if self._t[n]
            }
            return rotor_frequency([Flight(**streams, vehicle=self.vehicle)], self.vehicle)
        axes = []
        for n in self.rates:
            total, finite = self._sum[n], self._finite[n]
            if total is None or finite is None:
                continue
            p = total / self._segments[n]
            axes += [p[:, c] for c in np.flatnonzero(finite)]
        if not axes or self._f is None:
            return rotor_frequency([], self.vehicle)
        return rotor_line(self._f, combined_axes(axes), self.vehicle)


def rotor_line(f: np.ndarray, p: np.ndarray, vehicle: Vehicle) -> RotorHz:
    """``rotor_frequency``'s pick for one flight's combined IMU spectrum ``p`` at ``f`` (Hz): its
    clearest line (``spectrum_line``), else the parameters' speed, else none."""
    hz = spectrum_line(f, p, vehicle)
    return RotorHz(hz, "1/rev line of 1 flight") if hz is not None else rotor_frequency([], vehicle)
