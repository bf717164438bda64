"""Atomic outputs: a temporary file beside the target, renamed into place when it is complete,
so a failed or interrupted run never leaves a half-written output."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

from propwatch.errors import InvalidValueError


class AtomicFile:
    """A new, empty, hidden temporary file ``tmp`` beside ``path``: ``commit()`` renames it to
    ``path``, ``discard()`` removes it (and the folders made for it). Writers that take a path
    (Rerun, a zip) write to ``tmp``."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._made: list[Path] = []  # folders made for the output, deepest first
        folder = self.path.parent
        while not folder.exists() and folder.parent != folder:
            self._made.append(folder)
            folder = folder.parent
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        except OSError as exc:
            self._remove_made()
            raise InvalidValueError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        os.close(fd)
        self.tmp = Path(tmp)

    def commit(self) -> None:
        """Rename the temporary file to ``path`` with the permissions a plain ``open()`` would give
        (``mkstemp`` creates files readable by their owner only)."""
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.tmp, 0o666 & ~umask)
        os.replace(self.tmp, self.path)

    def discard(self) -> None:
        """Remove the temporary file, and the folders made for it if nothing else is in them."""
        if self.tmp.exists():
            self.tmp.unlink()
            self._remove_made()

    def _remove_made(self) -> None:
        for folder in self._made:
            try:
                folder.rmdir()
            except OSError:  # not empty: something else is in it now
                return


@contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb", **open_kw: Any) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path`` (``open_kw`` go to ``open``); on success it becomes
    ``path``, on error it is removed."""
    out = AtomicFile(path)
    try:
        with open(out.tmp, mode, **open_kw) as fh:
            yield fh
        out.commit()
    except BaseException:
        out.discard()
        raise
