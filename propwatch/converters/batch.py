"""Batch conversion: plan input -> output paths, convert each log to a flight file, in parallel.

One bad file never stops the others: each job returns a :class:`Result` with the reason it
failed. Outputs are written by :func:`propwatch.flightfile.write_flight` (temp file + rename),
so a failed job leaves nothing behind.
"""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from propwatch.converters import read_log
from propwatch.converters.common import resolve_label
from propwatch.converters.discover import is_ros2_bag, log_paths
from propwatch.errors import InvalidValueError, PropwatchError
from propwatch.flight import Flight
from propwatch.flightfile import write_flight
from propwatch.labels import DamageLabel
from propwatch.paths import check_input, check_output_folder, same_file
from propwatch.progress import Progress, notify

if TYPE_CHECKING:
    from rich.table import Table


@dataclass(frozen=True)
class Job:
    """One conversion: ``source`` log -> ``output`` flight file."""

    source: Path
    output: Path
    label: str | None = None
    name: str = ""  # the source as shown to the user: relative to the folder it was found in


@dataclass(frozen=True)
class Result:
    """What happened to one job: ``error`` is None on success."""

    job: Job
    error: str | None = None
    seconds: float = 0.0
    duration_s: float = 0.0
    warnings: tuple[str, ...] = field(default_factory=tuple)
    outputs: tuple[Path, ...] = ()  # the files written (one per hop with split_flights)

    @property
    def ok(self) -> bool:
        return self.error is None


def plan(
    inputs: Sequence[str | Path], out: str | Path, labels: dict[str, str] | None = None, *, any_csv: bool = False
) -> list[Job]:
    """Jobs for ``inputs`` (files or folders): one input and an ``out`` not naming a folder -> that
    file; otherwise files under the ``out`` folder mirroring the input names with ``.mcap``.
    ``any_csv``: see :func:`~propwatch.converters.discover.find_logs`."""
    out = Path(out)
    pairs: list[tuple[Path, Path, str]] = []  # (source, relative output, shown name)
    for item in inputs:
        p = Path(item)
        if p.is_dir() and not is_ros2_bag(p):
            logs = log_paths([p], any_csv)
            pairs.extend((f, _mcap_name(f.relative_to(p), f.is_dir()), f.relative_to(p).as_posix()) for f in logs)
        else:
            log_paths([p])  # it exists
            pairs.append((p, _mcap_name(Path(p.name), p.is_dir()), str(item)))
    single_file = (
        len(pairs) == 1 and len(inputs) == 1 and pairs[0][0] == Path(inputs[0]) and out.suffix == ".mcap" and not out.is_dir()
    )
    if not single_file and out.suffix == ".mcap" and not out.is_dir():
        raise InvalidValueError(f"{len(pairs)} inputs: the output must be a folder, not the file {out}")
    for src, _, _ in pairs:
        if same_file(out, src):
            raise InvalidValueError(f"output {out} is the input {src}: it would be overwritten; choose another output")
    if not single_file:
        check_output_folder(out)
    jobs = [Job(src, out if single_file else out / rel, None, name) for src, rel, name in pairs]
    seen: dict[Path, Path] = {}
    for j in jobs:
        if j.output in seen:
            raise InvalidValueError(f"{seen[j.output]} and {j.source} would both be written to {j.output}; convert them separately")
        if same_file(j.output, j.source):
            raise InvalidValueError(f"{j.source} would overwrite itself; choose another output")
        seen[j.output] = j.source
    if labels:
        jobs = [Job(j.source, j.output, _lookup(labels, j.source), j.name) for j in jobs]
    return jobs


def _mcap_name(rel: Path, is_dir: bool) -> Path:
    """``a/b.ulg`` -> ``a/b.mcap``; a ROS 2 bag folder ``a/run.2024`` -> ``a/run.2024.mcap``."""
    return rel.with_name(rel.name + ".mcap") if is_dir else rel.with_suffix(".mcap")


def load_labels(path: str | Path) -> dict[str, str]:
    """A labels table (CSV with columns ``path`` and ``label``) -> {resolved path: label}.

    Relative paths are taken from the table's folder; a bare file name matches any input of that
    name. Every label is checked here, before any conversion starts.
    """
    p = check_input(path, what="labels table")
    try:
        with open(p, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.DictReader(f))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise InvalidValueError(f"{p} is not a CSV labels table ({type(exc).__name__}: {exc})") from None
    if not rows or not {"path", "label"} <= set(rows[0]):
        raise InvalidValueError(f"{p}: a labels table needs a header with columns 'path' and 'label'")
    out: dict[str, str] = {}
    for i, row in enumerate(rows, start=2):
        try:
            text = str(DamageLabel.parse(row["label"] or ""))
        except PropwatchError as exc:
            raise InvalidValueError(f"{p}, line {i}: {exc}") from None
        name = (row["path"] or "").strip()
        key = name if "/" not in name else str((p.parent / name).resolve())
        out[key] = text
    return out


def _lookup(labels: dict[str, str], source: Path) -> str | None:
    return labels.get(str(source.resolve()), labels.get(source.name))


def parse_time(spec: str | float | None, flight: Flight, default: float) -> float:
    """``--start``/``--end``: seconds from the log's start, or ``40%`` of the flight's duration."""
    if spec is None:
        return default
    text = str(spec).strip()
    try:
        if text.endswith("%"):
            pct = float(text[:-1])
            if not 0.0 <= pct <= 100.0:
                raise ValueError
            return flight.t_start + flight.duration * pct / 100.0
        return float(text)
    except ValueError:
        raise InvalidValueError(f"bad time {text!r}: give seconds (e.g. 12.5) or a percentage 0-100 (e.g. 40%)") from None


def convert_file(
    source: str | Path,
    output: str | Path,
    *,
    format: str = "auto",
    vehicle: str | None = None,
    label: str | DamageLabel | None = None,
    start: str | float | None = None,
    end: str | float | None = None,
    options: dict[str, Any] | None = None,
    split_flights: bool = False,
) -> list[tuple[Path, Flight]]:
    """Convert one log to a flight file (cut to ``start``..``end``); with ``split_flights`` one
    file per hop (:mod:`propwatch.hops`), ``<output stem>_hop<k>.mcap``. Returns the files
    written and their flights."""
    flight = read_log(source, format=format, vehicle=vehicle, label=resolve_label(label), **(options or {}))
    if start is not None or end is not None:
        a = parse_time(start, flight, flight.t_start)
        b = parse_time(end, flight, flight.t_end + 1e-9)
        flight = flight.slice(a, b)
    output = Path(output)
    if split_flights:
        from propwatch.hops import MIN_HOP_S, split

        parts = split(flight)
        if not parts:
            raise InvalidValueError(f"{source}: no hop of at least {MIN_HOP_S:g} s found (the thrust never rises to flight level)")
        written = [(output.with_name(f"{output.stem}_hop{i + 1}.mcap"), f) for i, f in enumerate(parts)]
    else:
        written = [(output, flight)]
    output.parent.mkdir(parents=True, exist_ok=True)
    done: list[Path] = []
    try:
        for path, f in written:
            write_flight(f, path)
            done.append(path)
    except BaseException:
        for path in done:  # all hops or none
            path.unlink(missing_ok=True)
        raise
    return written


def _run(job: Job, kwargs: dict[str, Any]) -> Result:
    t0 = time.perf_counter()
    label = kwargs.get("label") or job.label
    try:
        written = convert_file(job.source, job.output, **{**kwargs, "label": label})
    except PropwatchError as exc:
        return Result(job, str(exc), time.perf_counter() - t0)
    except Exception as exc:  # noqa: BLE001 - a reader's bug on one odd file must not stop the batch
        return Result(job, f"internal error: {type(exc).__name__}: {exc}", time.perf_counter() - t0)
    flights = [f for _, f in written]
    return Result(job, None, time.perf_counter() - t0, sum(f.duration for f in flights),
                  tuple(w for f in flights[:1] for w in f.warnings), tuple(p for p, _ in written))


def convert_many(
    jobs: Iterable[Job],
    *,
    workers: int = 1,
    progress: Progress | None = None,
    **kwargs: Any,
) -> list[Result]:
    """Run ``jobs`` (``workers`` processes when > 1); results in job order. ``kwargs`` go to
    :func:`convert_file` (``label`` there overrides each job's own label)."""
    jobs = list(jobs)
    if workers < 1:
        raise InvalidValueError(f"--jobs must be at least 1, got {workers}")
    results: dict[int, Result] = {}
    if workers == 1 or len(jobs) == 1:
        for i, job in enumerate(jobs):
            results[i] = _run(job, kwargs)
            notify(progress, "convert", len(results), len(jobs))
    else:
        from propwatch.pool import process_pool  # lazy: multiprocessing, only for parallel jobs

        with process_pool(min(workers, len(jobs))) as pool:
            futures = {pool.submit(_run, job, kwargs): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                notify(progress, "convert", len(results), len(jobs))
    return [results[i] for i in range(len(jobs))]


def results_table(results: list[Result]) -> Table:
    """Converted and failed jobs as a rich table (output paths relative to the working folder)."""
    from rich.table import Table

    table = Table()
    for name in ("input", "output", "duration (s)", "warnings / reason"):
        table.add_column(name, overflow="fold")
    for r in results:
        if r.ok:
            shown = [str(p) if os.path.relpath(p).startswith("..") else os.path.relpath(p) for p in r.outputs or (r.job.output,)]
            table.add_row(r.job.name, "\n".join(shown), f"{r.duration_s:.1f}", str(len(r.warnings)))
        else:
            table.add_row(r.job.name, "[red]failed[/red]", "", r.error or "")
    return table
