"""Reading a CSV table with a header row into columns selected by name."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from propwatch.errors import CorruptFileError, MissingSignalError


class Table:
    """A CSV file's columns as string arrays, looked up by header name."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            with open(path, newline="", encoding="utf-8-sig") as f:
                text = f.read()
            rows = list(csv.reader(io.StringIO(text)))
        except UnicodeDecodeError as exc:
            raise CorruptFileError(f"{path}: not a text CSV file ({exc})") from exc
        except csv.Error as exc:
            raise CorruptFileError(f"{path}: malformed CSV ({exc})") from exc
        #: The file ends inside a row (a log cut short): that row is dropped.
        self.truncated = bool(text) and not text.endswith(("\n", "\r")) and len(rows) > 2
        if self.truncated:
            rows.pop()
        while rows and not any(c.strip() for c in rows[-1]):
            rows.pop()
        if not rows:
            raise CorruptFileError(f"{path} is empty")
        self.header = [c.strip() for c in rows[0]]
        width = len(self.header)
        for i, row in enumerate(rows[1:], start=2):
            if len(row) != width:
                raise CorruptFileError(
                    f"{path}: line {i} has {len(row)} fields, the header has {width} (truncated or damaged file)"
                )
        if len(rows) < 2:
            raise CorruptFileError(f"{path}: header only, no data rows")
        self._data = np.array(rows[1:], dtype=str).reshape(len(rows) - 1, width)

    def __len__(self) -> int:
        return int(self._data.shape[0])

    def has(self, *names: str) -> bool:
        return all(n in self.header for n in names)

    def text(self, name: str) -> np.ndarray:
        """The raw strings of column ``name``."""
        try:
            return self._data[:, self.header.index(name)]
        except ValueError:
            raise MissingSignalError(
                f"{self.path}: no column {name!r} (columns: {', '.join(self.header)})"
            ) from None

    def numbers(self, *names: str) -> np.ndarray:
        """Columns ``names`` as float64, shape (N, len(names))."""
        out = np.empty((len(self), len(names)), dtype=np.float64)
        for j, name in enumerate(names):
            col = np.char.strip(self.text(name))
            try:
                out[:, j] = col.astype(np.float64)
            except ValueError:
                bad = next(i for i, v in enumerate(col) if not _is_float(v))
                raise CorruptFileError(
                    f"{self.path}: line {bad + 2}, column {name!r}: '{col[bad]}' is not a number"
                ) from None
        return out


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True
