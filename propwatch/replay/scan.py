"""Fleet scan: many logs, one row each, as fast as possible, on a process pool or a Dask cluster.

Each file is read with the converters, predicted in one batch (``Cascade.predict``, which gives
the same estimates as a replay, faster) and run through the decision layer. A file that fails
gives a row with the reason; the run goes on.
"""

from __future__ import annotations

import csv
import logging
import math
import multiprocessing
import os
from collections.abc import Iterable, Iterator
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from threadpoolctl import threadpool_limits

from propwatch.atomic import atomic_write
from propwatch.converters.discover import log_paths
from propwatch.errors import InputNotFoundError, InvalidValueError, PropwatchError
from propwatch.models import blas
from propwatch.pool import process_pool
from propwatch.progress import Progress, notify
from propwatch.replay.decision import DecisionConfig
from propwatch.replay.engine import summarise

if TYPE_CHECKING:
    from rich.table import Table

    from propwatch.flight import Flight
    from propwatch.models.cascade import Cascade

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ScanRow:
    """One flight's result; ``error`` holds the reason when the file could not be analysed.

    ``confidence`` is the mean over windows of P(damage) for a ``damaged`` verdict and of
    P(none) otherwise.
    """

    path: str
    verdict: str | None = None
    rotor: int | None = None
    family: str | None = None
    cut_sum_mm: float | None = None
    cut_sum_std: float | None = None
    cut_diff_mm: float | None = None
    cut_diff_std: float | None = None
    confidence: float | None = None
    damaged_fraction: float | None = None
    first_detected_s: float | None = None
    n_windows: int | None = None
    duration_s: float | None = None
    warnings: str = ""
    error: str | None = None
    change: str | None = None  # where the damaged windows moved most (healthy-only models, unfamiliar windows)
    unfamiliar_fraction: float | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


COLUMNS = tuple(f.name for f in fields(ScanRow))


def analyse_flight(flight: Flight, model: Cascade, decision: DecisionConfig | None = None) -> ScanRow:
    """Batch-predict one flight and summarise it as a row."""
    pred = model.predict(flight)
    s = summarise(pred, decision, model.trained_max_sum_mm)
    p_none = np.asarray(pred.type_probs)[:, 0]
    confidence = float(np.mean(1.0 - p_none) if s.verdict == "damaged" else np.mean(p_none))
    return ScanRow(
        path=flight.source.path,
        verdict=s.verdict,
        rotor=s.rotor,
        family=s.family,
        cut_sum_mm=s.cut_sum_mm,
        cut_sum_std=s.cut_sum_std,
        cut_diff_mm=s.cut_diff_mm,
        cut_diff_std=s.cut_diff_std,
        confidence=confidence,
        damaged_fraction=s.damaged_fraction,
        first_detected_s=s.first_detected_s,
        n_windows=s.n_windows,
        duration_s=flight.duration,
        warnings="; ".join(flight.warnings),
        change=s.change if s.verdict == "damaged" else None,
        unfamiliar_fraction=s.unfamiliar_fraction,
    )


# ---- per-file work, the same in a pool process and on a Dask worker -----------------------------

_MODELS: dict[str | None, Any] = {}


def _model(spec: str | None) -> Cascade:
    """The model for ``spec`` (a model file path, or None for the default), loaded once per
    process and warmed up (the feature extractor builds its filter tables on first use)."""
    if spec not in _MODELS:
        if spec is None:
            from propwatch.models.default import default_model

            m = default_model()
        else:
            from propwatch.models.modelfile import load_model

            m = load_model(spec)
        cfg = m.feature_config
        m.predict_windows(np.zeros((1, cfg.window, len(cfg.channels))))
        _MODELS[spec] = m
    return _MODELS[spec]


def scan_file(path: str, model: str | None = None) -> ScanRow:
    """Analyse one file; never raises for a bad file (the row carries the reason)."""
    from propwatch.converters import read_log

    try:
        m = _model(model)
        flight = read_log(path)
        row = analyse_flight(flight, m)
        return replace(row, path=path)
    except PropwatchError as exc:
        return ScanRow(path=path, error=str(exc))
    except Exception as exc:
        log.debug("scan of %s failed", path, exc_info=True)
        return ScanRow(path=path, error=f"internal error: {type(exc).__name__}: {exc}")


def _scan_file_one_thread(path: str, model: str | None = None) -> ScanRow:
    """``scan_file`` with the detector on one thread: a Dask worker runs a task per thread."""
    with blas.threads_at_most(1):
        return scan_file(path, model)


def _in_order(paths: list[str], done: Iterator[tuple[int, ScanRow]], progress: Progress | None) -> list[ScanRow]:
    rows: list[ScanRow | None] = [None] * len(paths)
    for k, (i, row) in enumerate(done):
        rows[i] = row
        notify(progress, "scan", k + 1, len(paths))
    return [r for r in rows if r is not None]


def scan(
    paths: Iterable[str | os.PathLike[str]],
    model: str | os.PathLike[str] | None = None,
    jobs: int = 1,
    cluster: str | None = None,
    progress: Progress | None = None,
) -> list[ScanRow]:
    """Scan files and folders; one row per file, in input order.

    ``jobs`` > 1 uses a process pool of that size; ``cluster`` (a Dask scheduler address such as
    ``tcp://10.0.0.5:8786``) sends the same per-file work to a Dask distributed cluster, whose
    workers must see the logs and the model file at the same paths. ``model`` None uses the
    default model (trained and cached on first use, so it exists before workers start).
    """
    files = [str(p) for p in log_paths(paths)]
    spec = None if model is None else str(Path(model).resolve())
    if spec is not None and not Path(spec).is_file():
        raise InputNotFoundError(f"no such model file: {model}")
    if jobs < 1:
        raise InvalidValueError(f"--jobs must be >= 1, got {jobs}")
    _model(spec)  # fail early on a bad model, and fill the default model's cache for the workers
    if cluster is not None:
        return _in_order(files, _on_dask(files, spec, cluster), progress)
    if jobs == 1 or len(files) == 1:
        return _in_order(files, ((i, scan_file(f, spec)) for i, f in enumerate(files)), progress)
    return _in_order(files, _on_pool(files, spec, jobs), progress)


def _on_pool(files: list[str], spec: str | None, jobs: int) -> Iterator[tuple[int, ScanRow]]:
    # fork where there is one: workers inherit the loaded, warmed-up model instead of each
    # loading it and rebuilding the feature tables (seconds per worker); they use no lock or
    # thread of the parent (its progress bar thread only touches the parent's console).
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    workers = min(jobs, len(files))
    threads = max(1, blas.threads() // workers)  # each worker its share of the cores: no oversubscription
    with process_pool(workers, mp_context=ctx, initializer=_limit_threads, initargs=(threads,)) as pool:
        futures = {pool.submit(scan_file, f, spec): i for i, f in enumerate(files)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()


def _limit_threads(n: int) -> None:
    """Pool worker initialiser: at most ``n`` BLAS/OpenMP and feature threads in this process."""
    threadpool_limits(limits=n)
    blas.limit_threads(n)


def _on_dask(files: list[str], spec: str | None, address: str) -> Iterator[tuple[int, ScanRow]]:
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:
        raise InvalidValueError("--cluster needs Dask distributed: pip install 'propwatch[cluster]'") from None
    try:
        client = Client(address, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise InvalidValueError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    try:
        # workers may run elsewhere: send absolute paths, report the paths as given
        futures = client.map(_scan_file_one_thread, [str(Path(f).resolve()) for f in files], model=spec, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in dask_completed(futures):
            i = index[fut.key]
            yield i, replace(fut.result(), path=files[i])
    finally:
        client.close()


def write_csv(rows: list[ScanRow], path: str | os.PathLike[str]) -> Path:
    """Write the rows as CSV (one header line, ``COLUMNS`` order); atomic."""
    with atomic_write(path, "w", encoding="utf-8", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(v) for k, v in asdict(r).items()})
    return Path(path)


def _cell(v: Any) -> Any:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return v


def rows_table(rows: list[ScanRow]) -> Table:
    """The analysed rows as a rich table, one line per flight."""
    from rich.table import Table

    good = [r for r in rows if r.ok]
    table = Table(box=None, title=f"{len(good)} flights")
    table.add_column("file", overflow="fold", min_width=24)
    for name in ("verdict", "rotor", "family", "sum mm", "diff mm", "conf", "damaged", "warnings"):
        table.add_column(name, no_wrap=True, justify="left" if name in ("verdict", "family") else "right")
    num = lambda v: "-" if v is None else f"{v:.1f}"
    for r in good:
        table.add_row(
            r.path, r.verdict, "-" if r.rotor is None else str(r.rotor), r.family or ("?" if r.verdict == "damaged" else "-"),
            f"{num(r.cut_sum_mm)}±{num(r.cut_sum_std)}", f"{num(r.cut_diff_mm)}±{num(r.cut_diff_std)}",
            f"{r.confidence:.2f}", f"{100 * r.damaged_fraction:.0f}%", str(r.warnings.count("; ") + 1 if r.warnings else 0),
        )
    return table
