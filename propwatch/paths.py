"""Checks of the paths a command reads and writes, made before any work starts.

Inputs are regular files (a ROS 2 bag is a folder, where the caller allows one): never a FIFO,
a device or a socket, which would block or never end. Outputs are new paths or regular files in
a folder that exists or can be made, writable, and never the same file as an input (resolved,
hard links too) or as another output, so no run destroys its own data.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Iterable
from pathlib import Path

from propwatch.errors import CorruptFileError, InputNotFoundError, InvalidValueError, UnsupportedFormatError

PathLike = str | os.PathLike[str]


def check_input(path: PathLike, *, directory_ok: bool = False, what: str = "input") -> Path:
    """``path`` as a Path after checking it exists and is a non-empty regular file (or a folder
    with ``directory_ok``)."""
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise InputNotFoundError(f"{what} not found: {p}") from None
    except OSError as exc:
        raise InputNotFoundError(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        if not directory_ok:
            raise UnsupportedFormatError(f"{p} is a folder, expected a file")
        return p
    if not stat.S_ISREG(mode):
        raise UnsupportedFormatError(f"{p} is not a regular file (a pipe, device or socket); give a file")
    if p.stat().st_size == 0:
        raise CorruptFileError(f"{p} is empty (0 bytes)")
    if not os.access(p, os.R_OK):
        raise InputNotFoundError(f"cannot read {what} {p}: permission denied")
    return p


def check_outputs(outputs: Iterable[PathLike | None], inputs: Iterable[PathLike | None] = ()) -> None:
    """Refuse outputs that cannot be written, or would replace an input or each other."""
    ins = [Path(i) for i in inputs if i is not None]
    seen: list[Path] = []
    for o in outputs:
        if o is None:
            continue
        p = Path(o)
        if p.is_dir():
            raise InvalidValueError(f"output {p} is a folder; give a file name")
        if p.exists() and not p.is_file():
            raise InvalidValueError(f"output {p} exists and is not a regular file")
        _check_folder(p.parent, p)
        for i in ins:
            if same_file(p, i):
                raise InvalidValueError(f"output {p} is the input {i}: it would be overwritten; choose another output")
        for q in seen:
            if same_file(p, q):
                raise InvalidValueError(f"output {p} is given twice ({q}); choose different outputs")
        seen.append(p)


def check_output_folder(folder: PathLike) -> Path:
    """A folder to write files into: it exists, or it can be made."""
    p = Path(folder)
    if p.exists() and not p.is_dir():
        raise InvalidValueError(f"output {p} exists and is not a folder")
    _check_folder(p, p)
    return p


def same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one file (symbolic and hard links followed)."""
    try:
        return os.path.samefile(a, b)
    except OSError:  # one does not exist (yet)
        return a.resolve() == b.resolve()


def _check_folder(folder: Path, target: Path) -> None:
    """``folder`` (where ``target`` goes) exists and is writable, or its nearest existing
    ancestor is a writable folder it can be made in."""
    existing = folder if str(folder) else Path(".")
    while not existing.exists():
        if existing.parent == existing:
            break
        existing = existing.parent
    if not existing.is_dir():
        raise InvalidValueError(f"cannot write {target}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InvalidValueError(f"cannot write {target}: folder {existing} is not writable")
