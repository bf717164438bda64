"""Fuzzing every input path: mutated logs of every format and mutated model files.

Each run must exit 0 or 2 with at most one ``error:`` line and no traceback, leave its input as
it was and leave no file behind but a complete output (see tests/fuzzing.py). A few mutations a
format keep this within a couple of minutes; ``python benchmarks/fuzz.py --files N`` runs more.
"""

from __future__ import annotations

from collections import Counter

import pytest

import fuzzing


@pytest.fixture(scope="module")
def seeds(tmp_path_factory):
    return fuzzing.write_seeds(tmp_path_factory.mktemp("seeds"))


def test_no_mutation_crashes_hangs_or_costs_data(seeds, tmp_path) -> None:
    model = next(s.path for s in seeds if s.fmt == "model")
    work = tmp_path / "work"
    work.mkdir()
    outcomes = []
    for seed, mutation, content in fuzzing.cases(seeds, flips=2, seed=1):
        outcomes += fuzzing.fuzz_one(seed, mutation, content, work, model, timeout=60.0)
    bad = [(o.fmt, o.mutation, o.command, o.code, o.stderr.strip().splitlines()[-2:]) for o in outcomes if not o.ok]
    assert not bad, bad
    formats = Counter(o.fmt for o in outcomes)
    assert {"mcap", "rosbag1", "rosbag2", "tlog", "dataflash", "uavfd", "csv", "model"} <= set(formats), formats
    refused = Counter(o.fmt for o in outcomes if o.code == 2)
    assert all(refused[f] > 0 for f in formats), refused  # the mutations do reach the error paths
    assert all(o.code == 2 for o in outcomes if o.mutation == "empty")
