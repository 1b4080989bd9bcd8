"""Coverage, gaps and exposure of a team on hand-made presence, and the zone presence of flown positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from covert_sumo.team.metrics import coverage_share, longest_run, presence, target_coverage
from covert_sumo.zones import ZoneShape, feasible_zone


def test_coverage_counts_from_the_first_covered_slot_and_finds_the_longest_gap() -> None:
    present = np.array([[0, 0, 1, 1, 0, 0, 0, 1, 0, 1],
                        [0, 0, 0, 1, 0, 0, 0, 0, 0, 1]], dtype=bool)
    c = target_coverage(0, present, hand_offs=2)
    assert c.tracked_slots == 8 and c.covered_slots == 4 and c.coverage == pytest.approx(0.5)
    assert c.longest_gap_slots == 3 and c.hand_offs == 2
    assert c.exposure_mean == pytest.approx(6 / 8) and c.exposure_max == 2
    never = target_coverage(1, np.zeros((2, 4), dtype=bool), 0)
    assert never.tracked_slots == 0 and math.isnan(never.coverage)
    assert coverage_share([c, never]) == pytest.approx(0.5)
    assert math.isnan(coverage_share([never]))


@pytest.mark.parametrize("seed", range(20))
def test_longest_run_against_string_search(seed: int) -> None:
    flags = np.random.default_rng(seed).random(40) < 0.6
    text = "".join("1" if f else "0" for f in flags)
    want = max((len(part) for part in text.split("0")), default=0)
    assert longest_run(flags) == want


def test_presence_is_the_nominal_zone_at_each_slot_end() -> None:
    shape = ZoneShape()
    target = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [20.0, 0.0, np.pi / 2]])
    uav = np.array([[[-65.0, 0.0], [-55.0, 0.0], [20.0, -65.0]],  # behind the target, then behind after its turn
                    [[0.0, 65.0], [10.0, 65.0], [-45.0, 0.0]]])  # beside it
    got = presence(uav, target, shape)
    want = np.array([[bool(feasible_zone(target[k + 1, :2], target[k + 1, 2], shape).contains(*uav[u, k + 1]))
                      for k in range(2)] for u in range(2)])
    assert np.array_equal(got, want) and got.tolist() == [[True, True], [False, False]]


def test_coverage_after_the_split_counts_every_slot_from_the_parting_on() -> None:
    present = np.array([[False, True, True, False, False, False, True, True]])  # one UAV, 8 slots
    # parted at observation 4: slot 3 ends there; slots 3..7 are covered 2 of 5 times, the uncovered 3..5 count
    assert target_coverage(0, present, 0, split_slot=4).coverage_after_split == pytest.approx(2 / 5)
    never = np.zeros((2, 6), dtype=bool)
    lost = target_coverage(1, never, 0, split_slot=2)
    assert lost.coverage_after_split == 0.0 and math.isnan(lost.coverage)  # a lost target scores 0, not NaN
    assert target_coverage(0, present, 0).coverage_after_split is None  # no split
