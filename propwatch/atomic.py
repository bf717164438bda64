"""Atomic outputs: write a temporary file beside the target and rename it into place when it is
complete, so a failed or interrupted run never leaves a half-written output."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


def temp_beside(path: Path, suffix: str = ".tmp") -> Path:
    """A new, empty, hidden temporary file in ``path``'s folder."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


def publish(tmp: Path, path: Path) -> None:
    """Rename ``tmp`` to ``path`` with the permissions a plain ``open()`` would give (``mkstemp``
    creates files readable by their owner only)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


@contextmanager
def atomic_write(path: Path, mode: str = "wb", encoding: str | None = None) -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success it becomes ``path``, on error it is removed."""
    tmp = temp_beside(path)
    try:
        with open(tmp, mode, encoding=encoding) as fh:
            yield fh
        publish(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
