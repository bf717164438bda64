"""Fuzz every input path: mutated copies of every format, counts per format and outcome.

Runs ``propwatch info`` and ``convert`` on mutated logs and ``replay --model`` on mutated model
files (tests/fuzzing.py), each in this process with a time limit, and counts per format: runs,
accepted (exit 0), refused with one error line (exit 2), and failures (a crash, a hang, a
changed input, a stray file). Peak memory is this process's, after all runs, against a clean
run of every seed.
Usage: python benchmarks/fuzz.py [--runs 1000] [--seed 0]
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

import fuzzing  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="at least this many command runs")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="propwatch-fuzz-"))
    seeds = fuzzing.write_seeds(root / "seeds")
    model = next(s.path for s in seeds if s.fmt == "model")
    work = root / "work"
    work.mkdir()
    for s in seeds:  # clean runs first: the memory they need is the baseline
        fuzzing.fuzz_one(s, "clean", s.path.read_bytes(), work, model)
    clean_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    per_case = 2  # commands a log case runs
    flips = max(1, args.runs // (per_case * len(seeds)) - 9)
    counts: dict[str, Counter] = defaultdict(Counter)
    failures = []
    t0 = time.perf_counter()
    for seed, mutation, content in fuzzing.cases(seeds, flips=flips, seed=args.seed):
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
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"{'format':10s} {'runs':>6s} {'accepted':>9s} {'refused':>8s} {'failed':>7s}")
    for fmt, c in sorted(counts.items()):
        print(f"{fmt:10s} {c['runs']:6d} {c['accepted']:9d} {c['refused']:8d} {c['failed']:7d}")
    total = sum((c for c in counts.values()), Counter())
    print(f"{'all':10s} {total['runs']:6d} {total['accepted']:9d} {total['refused']:8d} {total['failed']:7d}  "
          f"({seconds:.0f} s, {len(seeds)} seed files)")
    print(f"peak memory {peak / 1024:.0f} MB after every run, {clean_rss / 1024:.0f} MB after the clean runs: "
          f"ratio {peak / clean_rss:.2f}")
    for f in failures[:40]:
        print("FAILED", f)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
