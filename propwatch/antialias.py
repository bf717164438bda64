"""The low-pass filter an IMU stream goes through before it is resampled to a slower rate.

Linear interpolation onto a grid at ``fs`` folds what a stream holds above ``fs / 2`` back into
the spectrum: a 1 kHz gyro brought to 222 Hz puts a rotor line at 150 Hz onto 72 Hz, and where
it lands depends on the log's rate, so the same vehicle would look different at each log rate.
Before resampling, an IMU stream whose samples can fold onto the bands (its Nyquist frequency is
above ``fs - top``, ``top`` the upper edge of the highest band) goes through a causal elliptic
low-pass: passband up to ``top`` (0.1 dB ripple, unit gain at 0 Hz), stopband from ``fs - top`` (60 dB), designed at
the stream's nominal rate. What folds from between ``fs / 2`` and ``fs - top`` lands above the
bands, so a log at up to about the model's rate is not filtered (the paper's F450 at 222 Hz).

Only ``acc`` and ``gyro`` are filtered: the rotor vibration lives there. Commands come from the
controller, whose own filters band-limit them, and the published feature code interpolates them
as logged, so torque and thrust keep the paper's features exactly when logged faster.

The filter is causal and runs in log order with its state carried from block to block, so a
replay that filters block by block gets bit for bit what the batch path gets on the whole
stream. It starts in the steady state of the first sample (no start-up transient from a gravity
offset).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: Streams low-passed before resampling (see the module docstring).
STREAMS = ("acc", "gyro")
PASS_RIPPLE_DB = 0.1
STOP_ATTENUATION_DB = 60.0


def design(rate_hz: float, fs: float, top_hz: float) -> np.ndarray | None:
    """Second-order sections of the low-pass for a stream at ``rate_hz`` resampled to ``fs`` with
    bands up to ``top_hz``; None when nothing the stream holds can fold onto the bands.

    The rate is rounded to three significant digits, so the batch path (rate measured on the
    whole stream) and a streamed replay (measured on the first block) design the same filter.
    """
    rate = float(f"{rate_hz:.3g}")
    stop = fs - top_hz
    if not rate / 2 > stop or not 0 < top_hz < stop:
        return None
    return _design(rate, float(top_hz), float(stop))


@lru_cache(maxsize=64)
def _design(rate: float, top: float, stop: float) -> np.ndarray:
    from scipy import signal  # scipy.signal only where it is used: its import is most of a short command's start-up

    order, edge = signal.ellipord(top, stop, PASS_RIPPLE_DB, STOP_ATTENUATION_DB, fs=rate)
    sos = signal.ellip(order, PASS_RIPPLE_DB, STOP_ATTENUATION_DB, edge, output="sos", fs=rate)
    # unit gain at 0 Hz (an even-order elliptic sits at the bottom of its ripple there), so a
    # stream's level, gravity on acc z included, passes unchanged
    sos[0, :3] /= np.prod(sos[:, :3].sum(axis=1) / sos[:, 3:].sum(axis=1))
    return sos


class CausalLowPass:
    """One stream's filter: call it on consecutive blocks of ``(n, k)`` values in log order."""

    def __init__(self, sos: np.ndarray) -> None:
        self.sos = sos
        self._zi: np.ndarray | None = None

    def __call__(self, values: np.ndarray) -> np.ndarray:
        from scipy import signal

        if values.shape[0] == 0:
            return values
        if self._zi is None:
            self._zi = signal.sosfilt_zi(self.sos)[:, :, None] * values[0][None, None, :]
        out, self._zi = signal.sosfilt(self.sos, values, axis=0, zi=self._zi)
        return out


def low_pass(name: str, rate_hz: float, fs: float, top_hz: float | None) -> CausalLowPass | None:
    """The filter stream ``name`` at ``rate_hz`` needs before resampling to ``fs`` (None: none)."""
    if top_hz is None or name not in STREAMS:
        return None
    sos = design(rate_hz, fs, top_hz)
    return None if sos is None else CausalLowPass(sos)
