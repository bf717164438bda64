"""Leave-one-group-out: which flights a group names."""

from __future__ import annotations

import pytest

from propwatch.errors import InvalidValueError
from propwatch.models.cascade import Cascade
from propwatch.models.evaluate import leave_one_group_out


def test_a_group_spanning_two_families_is_refused(synth_campaign) -> None:
    # the campaign has a symmetric and a longitudinal 20-20 flight: the symmetric estimator
    # would answer for the longitudinal one, so the group must name its type
    with pytest.raises(InvalidValueError, match="matches longitudinal and symmetric flights; name one type, e.g. symmetric:20-20"):
        leave_one_group_out(Cascade(), synth_campaign, "20-20")
