"""Issue 15, item 13: a headless mission's per-step history stays compact on a big grid (no
grid copy per step: obstacle maps shared or kept as the cells that differ, values as arrays),
and the audit still reads them. The figures at 500 x 500 over thousands of steps are printed by
``benchmarks/bench_memory.py`` (docs/limits.md)."""
from __future__ import annotations

import gc
import tracemalloc

import numpy as np
import pytest

from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_tools.runner.headless import audit, run_mission
from uav_coverage_core.scenario.model import DynamicObstacles, Scenario, UavSpec
from uav_coverage_core.world.compact import CompactMask, compact_masks


@pytest.mark.parametrize("density", [0.0, 0.001, 0.3, 1.0])
def test_compact_masks_read_back_equal(density):
    rng = np.random.default_rng(3)
    base = rng.random((37, 53)) < 0.2
    mask = base ^ (rng.random(base.shape) < density)
    c = CompactMask(mask, base)
    assert np.array_equal(c.to_array(), mask)
    assert all(c[y, x] == mask[y, x] for y in range(37) for x in range(53))
    assert c.nbytes <= mask.size // 8 + 8
    with pytest.raises(IndexError):
        c[37, 0]


def test_an_unchanged_map_is_one_shared_object():
    base = np.zeros((10, 10), dtype=bool)
    keep = compact_masks(base)
    a = keep(base.copy())
    assert keep(base.copy()) is a
    changed = base.copy()
    changed[3, 4] = True
    assert keep(changed) is not a and keep(changed)[3, 4]


@pytest.mark.parametrize("dynamic", [False, True], ids=["static", "dynamic"])
def test_history_per_step_is_a_few_kb_at_500x500(dynamic):
    dyn = DynamicObstacles(count=20, move_prob=0.5) if dynamic else DynamicObstacles()
    sc = Scenario("big", 0, 500, 500, tuple(UavSpec(i, 1) for i in range(4)), dynamic=dyn,
                  max_steps=120)
    gc.collect()
    tracemalloc.start()
    try:
        result = run_mission(sc, GreedyPlanner())
        gc.collect()
        held = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    per_step = held / result.world.step
    # a grid copy per step was 250 kB (two: 500 kB); the world itself is a few grids
    world_bytes = 8 * 500 * 500
    assert (held - world_bytes) / result.world.step < 20_000, per_step
    assert sum(audit(result).values()) == 0
    rec = result.records[-1]
    assert rec.obstacles_after[0, 0] == bool(result.world.obstacles[0, 0])
