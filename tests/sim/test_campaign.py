"""The paper's campaign: its propellers, the batching, and equal results whatever the workers."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from conftest import data_file
from propwatch.errors import InvalidValueError
from propwatch.labels import DamageLabel
from propwatch.sim import PAPER_PROPELLERS, campaign
from propwatch.sim.campaign import MAX_BATCH, campaign_specs, partition


def test_paper_table_matches_the_companion_csv():
    with open(data_file("paper_propellers.csv"), newline="", encoding="utf-8") as f:
        rows = [(int(r["propeller"]), r["damage"], float(r["cut1_mm"]), float(r["cut2_mm"])) for r in csv.DictReader(f)]
    assert [tuple(p) for p in PAPER_PROPELLERS] == rows


def test_campaign_specs_cover_each_propeller_once_per_rotor():
    one = campaign_specs("paper", "1", 4, 0, extra_healthy=0)
    assert len(one) == 18
    assert one[11].label == DamageLabel.parse("asymmetric:0:15@1") and one[11].metadata["propeller"] == 13
    everywhere = campaign_specs("paper", "all", 4, 0, extra_healthy=0)
    assert len(everywhere) == 18 + 17 * 3  # one healthy flight, 17 damaged propellers on 4 rotors
    assert {s.label.rotor for s in everywhere if s.label.damaged} == {1, 2, 3, 4}
    assert len({s.seed for s in everywhere}) == len(everywhere)


def test_campaigns_add_healthy_flights_of_their_own_seeds():
    """By default a campaign adds 12 healthy flights to the paper's one; the first 18 flights are
    the paper's campaign whatever the extra count; no seed is used twice across campaign seeds."""
    specs = {seed: campaign_specs("paper", "1", 4, seed) for seed in (0, 1)}
    assert len(specs[0]) == 18 + 12
    extra = specs[0][18:]
    assert all(not s.label.damaged and s.metadata["extra_healthy"] == i for i, s in enumerate(extra))
    assert specs[0][:18] == campaign_specs("paper", "1", 4, 0, extra_healthy=0)
    seeds = [s.seed for group in specs.values() for s in group]
    assert len(set(seeds)) == len(seeds)
    with pytest.raises(InvalidValueError, match="extra healthy flights"):
        campaign_specs("paper", "1", 4, 0, extra_healthy=-1)


def test_partition_is_fixed_and_bounded():
    specs = campaign_specs("paper", "all", 6, 0)
    batches = partition(specs)
    assert sum(map(len, batches)) == len(specs) and max(map(len, batches)) <= MAX_BATCH
    assert [len(b) for b in partition(campaign_specs("paper", "1", 4, 0, extra_healthy=0))] == [9, 9]


def test_campaign_is_the_same_with_one_or_two_workers():
    a = campaign(duration=2.0, seed=3, workers=1, extra_healthy=2)
    b = campaign(duration=2.0, seed=3, workers=2, extra_healthy=2)
    assert [str(f.label) for f in a] == [str(f.label) for f in b]
    assert len(a) == 20 and a[0].label == DamageLabel.none() and a[-1].label == DamageLabel.none()
    for fa, fb in zip(a, b):
        assert np.array_equal(fa.acc.values, fb.acc.values) and np.array_equal(fa.torque.values, fb.torque.values)


@pytest.mark.parametrize(
    "kwargs, message",
    [({"name": "ieee"}, "unknown campaign 'ieee'"), ({"rotors": "2"}, "rotors must be '1' or 'all'"), ({"duration": -1}, "duration")],
)
def test_bad_campaign_arguments(kwargs, message):
    with pytest.raises(InvalidValueError, match=message):
        campaign(**{"duration": 2.0, **kwargs})
