"""The random scenario generator: Table II ranges, seeding, the feature flags, validity."""
from __future__ import annotations

import pytest

from uav_coverage_core.scenario import (TABLE2_RADII, TABLE2_SIDES, random_scenario,
                                        scenario_from_dict)
from uav_coverage_core.world import World

SEEDS = range(300)


def test_table2_ranges_and_defaults():
    scenarios = [random_scenario(s) for s in SEEDS]
    widths = {s.width for s in scenarios}
    heights = {s.height for s in scenarios}
    counts = {len(s.uavs) for s in scenarios}
    radii = {u.radius for s in scenarios for u in s.uavs}
    assert widths == heights == set(TABLE2_SIDES)          # every side is drawn, nothing else
    assert counts == set(range(1, 8))
    assert radii == set(TABLE2_RADII)
    assert any(s.width != s.height for s in scenarios)     # W and H drawn independently
    for seed, s in zip(SEEDS, scenarios):
        assert s.seed == seed and s.name == f"random-{seed}"
        assert s.threshold == 0.99 and s.max_steps == 300 and s.on_failure == "lose_coverage"
        assert s.static_obstacles == () and not s.dynamic.active and s.events == ()
        assert [u.id for u in s.uavs] == list(range(len(s.uavs)))
        assert all(u.start is None for u in s.uavs)        # starts drawn from the seed by default


def test_same_seed_same_scenario_other_seed_other_scenario():
    kw = dict(static=True, dynamic=True, fail=True, join=True, starts="mixed")
    assert random_scenario(12, **kw) == random_scenario(12, **kw)
    distinct = {random_scenario(s, **kw) for s in range(40)}
    assert len(distinct) == 40


@pytest.mark.parametrize("flag", ["static", "dynamic", "fail", "join"])
def test_each_flag_adds_its_feature(flag):
    for seed in range(50):
        s = random_scenario(seed, **{flag: True})
        if flag == "static":
            assert 1 <= len(s.static_obstacles) <= s.width * s.height // 25 + 1
            assert not s.dynamic.active and not s.events
        elif flag == "dynamic":
            assert s.dynamic.count >= 1 and 0 < s.dynamic.move_prob <= 1 and s.dynamic.lifetime >= 1
            assert not s.static_obstacles and not s.events
        elif flag == "fail":
            (e,) = s.events
            assert e.fail in {u.id for u in s.uavs} and 5 <= e.step <= s.max_steps // 4
        else:
            (e,) = s.events
            assert e.join.id == len(s.uavs) and e.join.radius in TABLE2_RADII
            assert 5 <= e.step <= s.max_steps // 3


def test_given_starts_are_distinct_free_cells():
    for seed in SEEDS:
        s = random_scenario(seed, static=True, starts="given")
        starts = [u.start for u in s.uavs]
        assert None not in starts and len(set(starts)) == len(starts)
        assert not set(starts) & set(s.static_obstacles)
        assert World(s).positions() == {u.id: u.start for u in s.uavs}


def test_every_flag_combination_is_valid_and_flies():
    for seed in range(60):
        for mask in range(16):
            s = random_scenario(seed, static=bool(mask & 1), dynamic=bool(mask & 2),
                                fail=bool(mask & 4), join=bool(mask & 8),
                                starts=("drawn", "given", "mixed")[seed % 3],
                                sides=(2, 3, 4) if seed % 2 else TABLE2_SIDES)
            assert scenario_from_dict(s.to_dict()) == s
            w = World(s)
            for _ in range(3):
                w.apply({})


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="starts"):
        random_scenario(1, starts="random")
    with pytest.raises(ValueError, match="uavs"):
        random_scenario(1, uavs=(0, 3))
