"""The machine a benchmark runs on, one-core runs for equal-core ratios, and its printed report.

``describe()`` is the line every benchmark prints first (machine, usable cores, load);
``one_core()`` pins this process (and the children it starts) to one core with one-thread
BLAS/OpenMP, for the side of a ratio that runs on one core; ``cached_bytecode()`` lets the
commands a benchmark times run from compiled bytecode; ``Report`` prints lines and keeps them
for ``docs/results.md`` (``results_md.write_section``).
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from threadpoolctl import threadpool_limits

#: Thread counts for a child process that should use one core (its libraries read these at import).
ONE_THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")}


def cores() -> int:
    """Cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def load() -> str:
    """The 1, 5 and 15-minute load averages."""
    return "/".join(f"{v:.2f}" for v in os.getloadavg())


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def describe() -> str:
    """Machine, usable cores and load average (1/5/15 min) now."""
    return (f"machine: {platform.machine()} {cpu_model()}, {os.cpu_count()} CPUs, {cores()} usable; "
            f"load average {load()}")


def _idle(cores: set[int]) -> dict[int, int]:
    """Idle ticks so far of each of ``cores`` (/proc/stat; zeros where it cannot be read)."""
    ticks = dict.fromkeys(cores, 0)
    try:
        for line in Path("/proc/stat").read_text().splitlines():
            name, *fields = line.split()
            if name.startswith("cpu") and name[3:].isdigit() and int(name[3:]) in ticks:
                ticks[int(name[3:])] = int(fields[3]) + int(fields[4])  # idle + iowait
    except (OSError, ValueError, IndexError):
        pass
    return ticks


def idlest_core(cores: set[int], seconds: float = 0.5) -> int:
    """The usable core that was idle longest over the next ``seconds`` (the lowest on a tie): on
    a shared machine, the one a pinned benchmark shares least."""
    a = _idle(cores)
    time.sleep(seconds)
    b = _idle(cores)
    return max(sorted(cores), key=lambda c: b[c] - a[c])


@contextmanager
def one_core() -> Iterator[int]:
    """Run the block on one core (the idlest usable one, see ``idlest_core``) with one BLAS/OpenMP
    thread; child processes started inside inherit the core and get ``ONE_THREAD_ENV``. Yields
    the core."""
    before = os.sched_getaffinity(0)
    core = idlest_core(before)
    os.sched_setaffinity(0, {core})
    try:
        with _environ(ONE_THREAD_ENV), threadpool_limits(limits=1):
            yield core
    finally:
        os.sched_setaffinity(0, before)


@contextmanager
def cached_bytecode(folder: Path) -> Iterator[None]:
    """Child processes started inside compile their Python source once into ``folder`` and run
    from that bytecode after, as an installed package does. An environment with
    PYTHONDONTWRITEBYTECODE (this workplace's) would otherwise compile propwatch's editable
    source on every timed command, while the baselines' site-packages run from bytecode."""
    with _environ({"PYTHONDONTWRITEBYTECODE": None, "PYTHONPYCACHEPREFIX": str(folder)}):
        yield


@contextmanager
def _environ(changes: Mapping[str, str | None]) -> Iterator[None]:
    """The block with ``changes`` in os.environ (None: removed), restored after."""
    saved = {k: os.environ.get(k) for k in changes}
    try:
        for k, v in changes.items():
            _set_env(k, v)
        yield
    finally:
        for k, v in saved.items():
            _set_env(k, v)


def _set_env(key: str, value: str | None) -> None:
    if value is None:
        os.environ.pop(key, None)
    else:
        os.environ[key] = value


class Report:
    """Prints lines and keeps them, to write them as a section of ``docs/results.md``."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.line(describe())

    def line(self, text: str) -> None:
        print(text, flush=True)
        self.lines.append(text)

    def write(self, path: Path | None, name: str, title: str, note: str = "") -> None:
        """Write the kept lines as section ``name`` of ``path`` (nothing when ``path`` is None)."""
        if path is None:
            return
        import results_md

        body = [f"## {title}", "", results_md.stamp(), ""] + ([note, ""] if note else [])
        results_md.write_section(Path(path), name, "\n".join([*body, "```", *self.lines, "```"]))
