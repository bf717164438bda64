"""The window buffer: samples in, every ``stride`` samples the newest full window out."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from propwatch.errors import InvalidValueError


class WindowBuffer:
    """Holds at most ``window + spare`` samples of ``channels`` columns.

    Windows start at sample 0, ``stride``, ``2*stride`` ... of the stream, the same windows a
    batch split of the whole signal gives. Memory is bounded whatever the stream length: when
    the array fills up, the last ``window - stride`` samples move to its front (amortised O(1)
    per sample, and each window is one contiguous slice).
    """

    def __init__(self, window: int, stride: int, channels: int, spare: int = 4096) -> None:
        if window < 1 or stride < 1 or channels < 1:
            raise InvalidValueError(f"window {window}, stride {stride} and channels {channels} must be >= 1")
        self.window = int(window)
        self.stride = int(stride)
        self.channels = int(channels)
        cap = self.window + max(int(spare), self.stride)
        self._x = np.empty((cap, self.channels), dtype=np.float64)
        self._t = np.empty(cap, dtype=np.float64)
        self._n = 0  # rows in use
        self._total = 0  # samples pushed since the start
        self._next_end = self.window  # stream index (exclusive) where the next window ends

    @property
    def total(self) -> int:
        """Samples pushed so far."""
        return self._total

    def push(self, t: np.ndarray, x: np.ndarray) -> Iterator[tuple[float, np.ndarray]]:
        """Append samples ``t`` (k,), ``x`` (k, channels); yield ``(t_end, window)`` for every
        window completed, oldest first. A window is a copy (window, channels)."""
        t = np.asarray(t, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.channels or t.shape != (x.shape[0],):
            raise InvalidValueError(
                f"window buffer expects ({self.channels}) columns with one time each, got {x.shape} and {t.shape}"
            )
        i = 0
        k = x.shape[0]
        cap = self._x.shape[0]
        while i < k:
            if self._n == cap:
                keep = self.window - 1
                self._x[:keep] = self._x[self._n - keep : self._n]
                self._t[:keep] = self._t[self._n - keep : self._n]
                self._n = keep
            # copy at most up to the next window end, so windows come out as soon as they fill
            room = min(cap - self._n, k - i, self._next_end - self._total)
            self._x[self._n : self._n + room] = x[i : i + room]
            self._t[self._n : self._n + room] = t[i : i + room]
            self._n += room
            self._total += room
            i += room
            if self._total == self._next_end:
                yield float(self._t[self._n - 1]), self._x[self._n - self.window : self._n].copy()
                self._next_end += self.stride
