"""Fuzz every input path: mutated copies of every format, counts per format and outcome.

Runs ``propwatch info`` and ``convert`` on mutated logs and ``replay --model`` on mutated model
files (tests/fuzzing.py), each in this process with a time limit, and counts per format: runs,
accepted (exit 0), refused with one error line (exit 2), and failures (a crash, a hang, a
changed input, a stray file). Memory: this process's peak resident memory after every mutated
run against its peak after the clean runs of every seed (no mutated run needed twice as much as
the largest clean one).
Usage: python benchmarks/fuzz.py [--files 1000] [--seed 0] [--write docs/results.md]
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import fuzzing  # noqa: E402
import results_md  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=1000, help="at least this many mutated files")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--write", type=Path, help="write the counts into this results file (docs/results.md)")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="propwatch-fuzz-"))
    seeds = fuzzing.write_seeds(root / "seeds")
    model = next(s.path for s in seeds if s.fmt == "model")
    work = root / "work"
    work.mkdir()
    for s in seeds:  # the clean runs' memory is the baseline
        fuzzing.fuzz_one(s, "clean", s.path.read_bytes(), work, model)
    clean_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    flips = max(1, -(-args.files // len(seeds)) - 8)  # eight fixed mutations a seed besides the flips
    counts: dict[str, Counter] = defaultdict(Counter)
    failures = []
    t0 = time.perf_counter()
    n_cases, grew = 0, []
    for seed, mutation, content in fuzzing.cases(seeds, flips=flips, seed=args.seed):
        n_cases += 1
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        try:
            outcomes = fuzzing.fuzz_one(seed, mutation, content, work, model)
        except (AssertionError, TimeoutError) as exc:
            counts[seed.fmt]["failed"] += 1
            failures.append(f"{seed.fmt} / {mutation}: {exc}")
            continue
        after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        if after - before > 20 * 1024:  # this file raised the peak by over 20 MB
            grew.append((after - before, f"{seed.fmt} / {mutation}"))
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
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    summary = (f"{total['runs']} runs on {n_cases} mutated files of {len(seeds)} seed files in {seconds:.0f} s; "
               f"peak resident memory {peak / 1024:.0f} MB after them, {clean_rss / 1024:.0f} MB after the clean runs "
               f"(ratio {peak / clean_rss:.2f}).")
    if grew:
        size, case = max(grew)
        summary += f" The files that raised the peak most: {case} (+{size / 1024:.0f} MB)" + (
            f", {len(grew) - 1} others by over 20 MB." if len(grew) > 1 else ".")
    print("\n".join(rows))
    print(summary)
    for size, case in sorted(grew, reverse=True)[:10]:
        print(f"  raised the peak by {size / 1024:.0f} MB: {case}")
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
