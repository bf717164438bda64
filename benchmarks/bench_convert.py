"""Convert the real F450 ULog to the MCAP flight format, in process and as a whole command, on one core.

Baseline: pyulog parsing the same file (``ULog(path)``, all topics), measured in the same run on
the same core: in process (``ULog(path)`` against ``write_flight(read_log(path))``) and as whole
processes (``python -c "from pyulog import ULog; ULog(path)"`` against the ``propwatch convert``
command, interpreter start and imports included). Both sides run pinned to one core with one
BLAS/OpenMP thread, and from bytecode cached in a temporary folder, as installed packages run
(PYTHONDONTWRITEBYTECODE would otherwise leave propwatch's editable source compiled on every run).
Target: convert at most 2x pyulog. Then files per second for ``propwatch convert FOLDER -o OUT
--jobs 2`` on 20 copies (links) of the log, wall clock of the whole command on every usable core,
with --jobs 1 beside it (how it scales; not a ratio against the baseline). The in-process and
whole-process ratios come last.

    python benchmarks/bench_convert.py [--repeat 7] [--log ../shared/data/ulog/...ulg] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import Report, cached_bytecode, cores, one_core
from pyulog import ULog

from propwatch.converters import read_log
from propwatch.flightfile import write_flight

DEFAULT_LOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / "f450_prop13_asym_0_15mm.ulg"


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def propwatch_command() -> list[str]:
    """The ``propwatch`` console script a user runs (``python -m propwatch`` if none is installed)."""
    script = shutil.which("propwatch", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "propwatch"]


def run(cmd: list[str], output: Path | None = None) -> None:
    """Run ``cmd`` (after removing ``output``, which convert will not overwrite); exit if it fails."""
    if output is not None:
        output.unlink(missing_ok=True)
    r = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed: {r.stderr}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", type=Path, default=DEFAULT_LOG)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--files", type=int, default=20)
    ap.add_argument("--write", type=Path, default=None, help="write the lines as a section of this results file")
    args = ap.parse_args()
    if not args.log.is_file():
        sys.exit(f"benchmark log not found: {args.log}")
    out = Report()
    with tempfile.TemporaryDirectory() as tmp, cached_bytecode(Path(tmp) / "pycache"):  # compiled by the warm-ups
        dest = Path(tmp) / "f.mcap"
        convert = lambda: write_flight(read_log(args.log), dest)
        parse = lambda: ULog(str(args.log))
        cli_out = Path(tmp) / "cli.mcap"
        convert_cmd = [*propwatch_command(), "convert", str(args.log), "-o", str(cli_out)]
        parse_cmd = [sys.executable, "-c", "import sys; from pyulog import ULog; ULog(sys.argv[1])", str(args.log)]
        with one_core() as core:
            convert(), parse()  # warm the page cache and imports
            t_parse = median_time(parse, args.repeat)
            t_convert = median_time(convert, args.repeat)
            run(convert_cmd, cli_out), run(parse_cmd)  # warm the page cache of the code
            p_parse = median_time(lambda: run(parse_cmd), args.repeat)
            p_convert = median_time(lambda: run(convert_cmd), args.repeat)
        out.line(f"log: {args.log.name} ({args.log.stat().st_size / 1e6:.1f} MB); every side pinned to core {core}, "
                 f"one BLAS/OpenMP thread, bytecode cached, median of {args.repeat}")
        out.line(f"in process:    pyulog parse (baseline) {t_parse * 1e3:7.1f} ms, convert ULog -> .mcap {t_convert * 1e3:7.1f} ms")
        out.line(f"whole process: python -c 'ULog(path)' (baseline) {p_parse * 1e3:7.1f} ms, "
                 f"propwatch convert {p_convert * 1e3:7.1f} ms "
                 f"(interpreter start and imports included)")

        folder = Path(tmp) / "logs"
        folder.mkdir()
        for i in range(args.files):
            (folder / f"flight_{i:02d}.ulg").symlink_to(args.log.resolve())
        for jobs in (1, 2):
            target = Path(tmp) / f"out{jobs}"
            cpu0 = _children_cpu()
            t0 = time.perf_counter()
            run([*propwatch_command(), "convert", str(folder), "-o", str(target), "--jobs", str(jobs)])
            wall = time.perf_counter() - t0
            n = len(list(target.glob("*.mcap")))
            cpu = _children_cpu() - cpu0
            out.line(f"propwatch convert, {n} files, --jobs {jobs} on {cores()} cores: {wall:6.2f} s  {n / wall:6.1f} files/s"
                     f"  (CPU {cpu:5.2f} s, {cpu / n * 1e3:5.0f} ms per file)")
    out.line(f"ratio convert / pyulog parse, one core each (target <= 2): in process {t_convert / t_parse:.2f}, "
             f"whole process {p_convert / p_parse:.2f}")
    out.write(args.write, "bench_convert", "Converting a ULog (bench_convert.py)")


def _children_cpu() -> float:
    """User + system CPU seconds of finished child processes (and theirs)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


if __name__ == "__main__":
    main()
