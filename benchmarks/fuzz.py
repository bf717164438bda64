"""Fuzz every input path: mutated copies of every format, counts per format and outcome.

Runs ``propwatch info`` and ``convert`` on mutated logs and ``replay --model`` on mutated model
files (tests/fuzzing.py), each in this process with a time limit, and counts per format: runs,
accepted (exit 0), refused with one error line (exit 2), and failures (a crash, a hang, a
changed input, a stray file). Memory: ``--memory N`` mutated files, spread over every format
and kind of mutation, are run again each in a fresh process, whose peak resident memory is set
against the same command's on the clean file.
Usage: python benchmarks/fuzz.py [--files 1000] [--seed 0] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import fuzzing  # noqa: E402
import results_md  # noqa: E402


def child_peak_mb(args: list[str], cwd: Path) -> float:
    """Peak resident memory (MB) of ``propwatch ARGS`` run in a fresh process."""
    proc = subprocess.Popen([sys.executable, "-m", "propwatch", *args], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    _, _, usage = os.wait4(proc.pid, 0)
    proc.returncode = 0
    return usage.ru_maxrss / 1024


def commands(seed: fuzzing.Seed, target: Path, work: Path, model: Path) -> dict[str, list[str]]:
    if seed.fmt == "model":
        return {"replay": ["replay", str(model.parent / "flight.mcap"), "--model", str(target), "--speed", "max"]}
    return {"info": ["info", str(target)], "convert": ["convert", str(target), "-o", str(work / "out.mcap")]}


def memory(seeds: list[fuzzing.Seed], chosen: list[tuple[fuzzing.Seed, str, bytes]], model: Path, work: Path) -> tuple[list[str], float]:
    """Each chosen mutated file's peak memory per command against the clean file's: (lines over 2x, largest ratio)."""
    clean: dict[tuple[Path, str], float] = {}
    for s in seeds:
        for name, args in commands(s, s.path, work, model).items():
            clean[(s.path, name)] = child_peak_mb(args, work)
            (work / "out.mcap").unlink(missing_ok=True)
    over, worst = [], 0.0
    for s, mutation, content in chosen:
        target = work / s.path.name
        target.write_bytes(content)
        for name, args in commands(s, target, work, model).items():
            ratio = child_peak_mb(args, work) / clean[(s.path, name)]
            worst = max(worst, ratio)
            if ratio > 2.0:
                over.append(f"{s.fmt} / {mutation} / {name}: {ratio:.2f}x the clean file's")
            (work / "out.mcap").unlink(missing_ok=True)
        target.unlink()
    return over, worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=1000, help="at least this many mutated files")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--memory", type=int, default=150, help="mutated files whose memory is measured in a fresh process")
    ap.add_argument("--write", type=Path, help="write the counts into this results file (docs/results.md)")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="propwatch-fuzz-"))
    seeds = fuzzing.write_seeds(root / "seeds")
    model = next(s.path for s in seeds if s.fmt == "model")
    work = root / "work"
    work.mkdir()
    flips = max(1, -(-args.files // len(seeds)) - 8)  # eight fixed mutations a seed besides the flips
    counts: dict[str, Counter] = defaultdict(Counter)
    failures = []
    t0 = time.perf_counter()
    all_cases = list(fuzzing.cases(seeds, flips=flips, seed=args.seed))
    for seed, mutation, content in all_cases:
        try:
            outcomes = fuzzing.fuzz_one(seed, mutation, content, work, model)
        except (AssertionError, TimeoutError) as exc:
            counts[seed.fmt]["failed"] += 1
            failures.append(f"{seed.fmt} / {mutation}: {exc}")
            continue
        for o in outcomes:
            c = counts[o.fmt]
            c["runs"] += 1
            c["accepted" if o.code == 0 and o.ok else "refused" if o.ok else "failed"] += 1
            if not o.ok:
                failures.append(f"{o.fmt} / {o.mutation} / {o.command}: exit {o.code}: {o.stderr.strip()[-300:]}")
    seconds = time.perf_counter() - t0
    total = sum(counts.values(), Counter())
    rows = ["| format | runs | accepted | refused (one error line) | failed |", "|---|---|---|---|---|"]
    for fmt, c in sorted(counts.items()):
        rows.append(f"| {fmt} | {c['runs']} | {c['accepted']} | {c['refused']} | {c['failed']} |")
    rows.append(f"| all | {total['runs']} | {total['accepted']} | {total['refused']} | {total['failed']} |")
    step = max(1, len(all_cases) // max(args.memory, 1))
    over, worst = memory(seeds, all_cases[::step][: args.memory], model, work)
    summary = (f"{total['runs']} runs on {len(all_cases)} mutated files of {len(seeds)} seed files in {seconds:.0f} s. "
               f"Memory, {len(all_cases[::step][: args.memory])} of the files each in a fresh process: the largest peak "
               f"was {worst:.2f}x the clean file's with the same command; {len(over)} over 2x.")
    failures += over
    print("\n".join(rows))
    print(summary)
    for f in failures[:40]:
        print("FAILED", f)
    if args.write:
        results_md.write_section(args.write, "fuzz", "\n".join([
            "## Bad input (fuzz.py)", "", results_md.stamp(), "",
            "`propwatch info` and `convert` on mutated logs of every format, `replay --model` on mutated model files "
            "(empty, truncated at 1/10/50/90 %, random byte flips, garbage after the magic, another format's content, "
            "huge length fields; model files also bombs, deep JSON, bad fields and arrays). Failed: a crash, a hang, "
            "more than one error line, a changed input or a stray file. Memory: each run's traced peak against the "
            "same command on the clean file.", "", *rows, "", summary,
        ]))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
