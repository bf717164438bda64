"""Opening a recording or a flight in the Rerun viewer (native window, or the web viewer)."""

from __future__ import annotations

import logging
import os
import subprocess
import tempfile
import warnings
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path

from propwatch.errors import CorruptFileError, InputNotFoundError, PropwatchError
from propwatch.viz.recording import FlightRecording, has_display, rerun_executable

log = logging.getLogger(__name__)


def check_rrd(path: Path) -> None:
    """Raise CorruptFileError unless ``path`` is an .rrd Rerun can read with a recording in it."""
    from rerun.chunk import RrdReader

    try:
        with warnings.catch_warnings():  # a file without footer warns, then is read by a full scan
            warnings.simplefilter("ignore")
            stores = RrdReader(path).recordings()
    except (RuntimeError, ValueError, OSError) as exc:
        raise CorruptFileError(f"{path} is not a readable Rerun recording: {exc}") from None
    if not stores:
        raise CorruptFileError(f"{path} holds no recording (only blueprints)")


def flight_rrd(flight_path: Path, out: Path) -> Path:
    """Write ``out``: the raw signals and 3D vehicle of any flight file propwatch reads."""
    from propwatch.converters import read_log

    rec = FlightRecording(out, name=flight_path.name)
    rec.start(read_log(flight_path))
    rec.finish()
    return out


def viewer_command(rrd: Path, web: bool = False, port: int = 9090) -> list[str]:
    """The ``rerun`` command that shows ``rrd`` (natively, or serving the web viewer)."""
    exe = rerun_executable() or "rerun"
    if web:
        return [exe, "--web-viewer", "--web-viewer-port", str(port), str(rrd)]
    return [exe, str(rrd)]


def view(
    path: str | os.PathLike[str],
    web: bool = False,
    port: int = 9090,
    status: Callable[[str], AbstractContextManager[object]] | None = None,
) -> int:
    """Open an .rrd, or a flight file (recorded to a temporary .rrd first, inside ``status(what)``
    when given: a CLI spinner), in the viewer; block until it exits and return its exit code."""
    p = Path(path)
    if not p.is_file():
        raise InputNotFoundError(f"no such file: {p}")
    if p.suffix.lower() == ".rrd":
        check_rrd(p)
        _check_display(web, port)
        return _run(viewer_command(p, web, port))
    with tempfile.TemporaryDirectory(prefix="propwatch-view-") as tmp:
        with (status or (lambda _: nullcontext()))(f"recording {p.name} for the viewer"):
            rrd = flight_rrd(p, Path(tmp) / f"{p.stem}.rrd")
        _check_display(web, port)
        return _run(viewer_command(rrd, web, port))


def _check_display(web: bool, port: int) -> None:
    if not web and not has_display():
        raise PropwatchError(
            "no display to open the viewer on (DISPLAY and WAYLAND_DISPLAY are unset): use --web to "
            f"serve the web viewer on http://localhost:{port}, or copy the .rrd to a machine with a display"
        )


def _run(cmd: list[str]) -> int:
    log.info("running %s", " ".join(cmd))
    try:
        return subprocess.call(cmd)
    except FileNotFoundError:
        raise PropwatchError("the Rerun viewer (`rerun`) is not installed: pip install rerun-sdk") from None
    except KeyboardInterrupt:
        return 0
