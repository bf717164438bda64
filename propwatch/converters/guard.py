"""What the parsing libraries say and raise while reading one log, turned into propwatch's terms.

The libraries (pyulog, rosbags, mcap, pymavlink, scipy.io, csv) raise their own errors on a
corrupt or truncated file, anything from ``struct.error`` to ``RecursionError``,
``OverflowError`` or ``MemoryError`` on a huge length field, and some print warnings on
stdout/stderr. :func:`guarded` runs a reader so that every such failure becomes one
CorruptFileError naming the file, and what the reading thread prints, warns or logs is kept and
folded into the flight's warnings (one line per kind, counted), never printed raw.
"""

from __future__ import annotations

import io
import logging
import os
import re
import sys
import tempfile
import threading
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any, TextIO

from propwatch.errors import CorruptFileError, PropwatchError
from propwatch.flight import Flight

log = logging.getLogger(__name__)

#: Library loggers whose records while reading become flight warnings.
_LIBRARY_LOGGERS = ("pyulog", "rosbags", "mcap", "pymavlink", "scipy")
#: Kinds of note kept in the flight's warnings; the rest are counted.
_MAX_KINDS = 5


class _ThreadTee(io.TextIOBase):
    """A stand-in for sys.stdout/stderr: writes from ``owner`` (the reading thread) are kept,
    other threads' (a progress bar's) go to the real stream."""

    def __init__(self, real: TextIO, owner: int, kept: list[str]) -> None:
        self.real, self.owner, self.kept = real, owner, kept

    def write(self, s: str) -> int:
        if threading.get_ident() == self.owner:
            self.kept.append(s)
        else:
            self.real.write(s)
        return len(s)

    def flush(self) -> None:
        self.real.flush()

    def isatty(self) -> bool:
        return self.real.isatty()

    @property
    def encoding(self) -> str:  # type: ignore[override]
        return getattr(self.real, "encoding", "utf-8")


class _Keep(logging.Handler):
    def __init__(self, owner: int, kept: list[str]) -> None:
        super().__init__(logging.WARNING)
        self.owner, self.kept = owner, kept

    def emit(self, record: logging.LogRecord) -> None:
        if record.thread == self.owner:
            self.kept.append(record.getMessage())


@contextmanager
def _stderr_fd() -> Iterator[tuple[TextIO, list[str]]]:
    """File descriptor 2 sent to a temporary file (compiled parsers, pymavlink's DataFlash
    indexer among them, print there from C); yields a stream on the real stderr for the other
    threads' writes and, after the block, what was printed."""
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all
        yield sys.stderr, []
        return
    printed: list[str] = []
    real = os.fdopen(os.dup(saved), "w", buffering=1, encoding=getattr(sys.stderr, "encoding", None) or "utf-8")
    with tempfile.TemporaryFile() as tmp:
        sys.stderr.flush()
        os.dup2(tmp.fileno(), 2)
        try:
            yield real, printed
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            real.close()
            tmp.seek(0)
            printed.append(tmp.read(1 << 20).decode("utf-8", errors="replace"))


@contextmanager
def _captured() -> Iterator[list[str]]:
    """Everything this thread prints, warns or logs (library loggers) inside the block."""
    kept: list[str] = []
    owner = threading.get_ident()
    out, err = sys.stdout, sys.stderr
    handler = _Keep(owner, kept)
    loggers = [logging.getLogger(n) for n in _LIBRARY_LOGGERS]
    for lg in loggers:
        lg.addHandler(handler)
    try:
        with _stderr_fd() as (real_err, printed), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sys.stdout, sys.stderr = _ThreadTee(out, owner, kept), _ThreadTee(real_err if err is sys.__stderr__ else err, owner, kept)
            try:
                yield kept
            finally:
                sys.stdout, sys.stderr = out, err
        kept.extend(str(w.message) for w in caught)
        kept.extend(printed)
    finally:
        for lg in loggers:
            lg.removeHandler(handler)


def fold(notes: list[str]) -> tuple[str, ...]:
    """One warning line per kind of note (lines alike but for their numbers), with the first
    such line and how often the kind came."""
    lines = [line.strip()[:200] for n in notes for line in n.splitlines() if line.strip()]
    first: dict[str, str] = {}
    kinds: Counter[str] = Counter()
    for line in lines:
        key = re.sub(r"0x[0-9a-fA-F]+|\d+(\.\d+)?", "#", line)
        first.setdefault(key, line)
        kinds[key] += 1
    out = [f"reader: {first[k]}" + (f" (and {n - 1} more like it)" if n > 1 else "") for k, n in kinds.most_common(_MAX_KINDS)]
    if len(kinds) > _MAX_KINDS:
        rest = sum(n for _, n in kinds.most_common()[_MAX_KINDS:])
        out.append(f"reader: {rest} more messages of {len(kinds) - _MAX_KINDS} other kinds")
    return tuple(out)


def guarded(read: Callable[..., Flight], path: str | Path, fmt: str, **kwargs: Any) -> Flight:
    """``read(path, **kwargs)`` with the libraries' failures as CorruptFileError and their notes
    as the flight's warnings."""
    with _captured() as notes:
        try:
            flight = read(path, **kwargs)
        except PropwatchError:
            raise
        except Exception as exc:  # noqa: BLE001 - any library failure on a file is the file's fault
            log.debug("%s reader failed on %s", fmt, path, exc_info=True)
            text = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else "no detail"
            raise CorruptFileError(f"{path} is a corrupt or truncated {fmt} log ({type(exc).__name__}: {text})") from None
    extra = fold(notes)
    return replace(flight, warnings=(*flight.warnings, *extra)) if extra else flight


def isolated(parse: Callable[..., Any], path: Path, what: str, *args: Any) -> Any:
    """``parse(*args)`` in a forked child process, for parsers in C that crash the interpreter on
    some corrupt files (scipy's MATLAB reader segfaults on some): a child that dies is a
    CorruptFileError naming ``path``, and this process goes on. Where there is no fork, in-process."""
    import multiprocessing
    from concurrent.futures.process import BrokenProcessPool

    from propwatch.pool import process_pool

    if "fork" not in multiprocessing.get_all_start_methods() or multiprocessing.current_process().daemon:
        return parse(*args)
    try:
        with process_pool(1, mp_context=multiprocessing.get_context("fork")) as pool:
            return pool.submit(parse, *args).result()
    except BrokenProcessPool:
        raise CorruptFileError(f"{path}: the {what} reader crashed on it: the file is corrupt") from None
