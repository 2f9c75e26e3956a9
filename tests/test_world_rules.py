"""Unit tests of the world rules that could go wrong: footprint clipping, candidate actions,
failures with lose/keep coverage, joins at their step, dynamic obstacles never onto a UAV,
conflict resolution and given starts."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from uav_coverage_core.scenario import DynamicObstacles, Event, Scenario, UavSpec
from uav_coverage_core.world import World, candidate_cells, chebyshev, footprint_mask


def _scenario(w, h, uavs, **kw) -> Scenario:
    return Scenario(name="t", seed=kw.pop("seed", 0), width=w, height=h,
                    uavs=tuple(UavSpec(*u) for u in uavs), **kw)


@pytest.mark.parametrize("cell,r,w,h,expected", [
    ((0, 0), 2, 5, 5, 9),          # corner: 3 x 3 left of the clip
    ((2, 2), 1, 5, 5, 9),          # inside: (2r+1)^2
    ((4, 4), 3, 5, 5, 16),         # far corner, r = 3: 4 x 4
    ((0, 2), 1, 5, 5, 6),          # edge: 2 x 3
    ((1, 0), 5, 3, 2, 6),          # radius larger than the grid: the whole grid
    ((7, 0), 1, 8, 1, 2),          # one-row grid
])
def test_footprint_is_the_clipped_chebyshev_ball(cell, r, w, h, expected):
    m = footprint_mask(cell, r, w, h)
    assert m.shape == (h, w) and int(m.sum()) == expected
    for y, x in itertools.product(range(h), range(w)):
        assert m[y, x] == (chebyshev((x, y), cell) <= r)


def test_candidates_are_every_free_cell_within_radius_staying_included():
    rng = np.random.default_rng(3)
    for _ in range(200):
        w, h = int(rng.integers(1, 12)), int(rng.integers(1, 12))
        r = int(rng.integers(1, 4))
        obstacles = rng.random((h, w)) < 0.3
        cell = (int(rng.integers(w)), int(rng.integers(h)))
        obstacles[cell[1], cell[0]] = False                  # a UAV's own cell is never blocked
        got = candidate_cells(cell, r, obstacles)
        want = [(x, y) for y in range(h) for x in range(w)
                if chebyshev((x, y), cell) <= r and not obstacles[y, x]]
        assert got == want                                   # row-major order, nothing else
        assert cell in got and len(got) <= (2 * r + 1) ** 2


def test_world_actions_include_staying_and_skip_obstacles():
    s = _scenario(6, 6, [(0, 1, (2, 2))], static_obstacles=((3, 3), (1, 2)))
    acts = World(s).actions(0)
    assert (2, 2) in acts and (3, 3) not in acts and (1, 2) not in acts and len(acts) == 7


def _two_uavs(on_failure: str) -> World:
    """UAV 0 starts at (2, 2), UAV 1 at (3, 2), r = 1: both cover x = 2..3. Then UAV 0 moves
    left to (0, 2) and UAV 1 right to (5, 2), so the shared cells lie in no footprint when
    UAV 1 fails at step 3."""
    s = _scenario(12, 6, [(0, 1, (2, 2)), (1, 1, (3, 2))], on_failure=on_failure,
                  events=(Event(step=3, fail=1),))
    w = World(s)
    w.apply({0: (1, 2), 1: (4, 2)})
    w.apply({0: (0, 2), 1: (5, 2)})
    return w


def test_lose_coverage_uncovers_only_the_cells_only_the_failed_uav_covered():
    w = _two_uavs("lose_coverage")
    before = w.covered.copy()
    only_1 = w.uavs[1].marked & ~w.uavs[0].marked
    shared = w.uavs[1].marked & w.uavs[0].marked
    assert only_1.sum() == 3 * 3 and shared.sum() == 3 * 2     # x = 4..6 alone, x = 2..3 shared
    w.apply({})                                                  # step 3: UAV 1 fails
    assert w.alive_ids() == [0] and 1 not in w.positions()
    assert not (w.covered & only_1).any()
    assert (w.covered & shared).sum() == shared.sum()
    assert np.array_equal(w.covered, before & ~only_1)
    assert w.coverage_history[-1] < w.coverage_history[-2]
    assert {"step": 3, "fail": 1} in w.events_log


def test_keep_coverage_keeps_the_failed_uavs_cells():
    w = _two_uavs("keep_coverage")
    before = w.covered.copy()
    w.apply({})
    assert w.alive_ids() == [0]
    assert np.array_equal(w.covered, before)
    assert w.coverage_history[-1] == w.coverage_history[-2]


def test_fail_between_steps_updates_the_current_coverage():
    w = _two_uavs("lose_coverage")
    c = w.coverage_history[-1]
    w.fail_uav(1)
    assert w.coverage_history[-1] < c and len(w.coverage_history) == w.step + 1
    assert w.coverage_history[-1] == w.coverage()
    with pytest.raises(ValueError, match="not alive"):
        w.fail_uav(1)


@pytest.mark.parametrize("step", [0, 1, 4])
def test_a_join_happens_at_its_step_and_keeps_the_past(step):
    s = _scenario(10, 10, [(0, 1, (0, 0))],
                  events=(Event(step=step, join=UavSpec(5, 2, (7, 7))),))
    w = World(s)
    for t in range(step):
        assert w.alive_ids() == [0], f"joined early at step {t}"
        w.apply({})
    assert w.step == step and w.alive_ids() == [0, 5]
    assert w.positions()[5] == (7, 7)
    assert w.covered[5:10, 5:10].all()
    assert w.coverage_history[:step] == [4 / 100] * step       # C(t) before the join unchanged
    assert w.coverage_history[-1] == (4 + 25) / 100
    assert w.steps_to_threshold() is None


def test_a_join_onto_a_taken_start_goes_to_the_nearest_free_cell():
    s = _scenario(5, 5, [(0, 1, (2, 2))], static_obstacles=((2, 1),),
                  events=(Event(step=1, join=UavSpec(1, 1, (2, 2))),))
    w = World(s)
    w.apply({})
    cell = w.positions()[1]
    assert cell != (2, 2) and chebyshev(cell, (2, 2)) == 1 and cell != (2, 1)


def test_given_starts_are_honoured_beside_drawn_ones():
    for seed in range(30):
        s = _scenario(2, 1, [(0, 1), (1, 1, (0, 0))], seed=seed)      # UAV 0 drawn, UAV 1 given
        assert World(s).positions() == {0: (1, 0), 1: (0, 0)}, f"seed {seed}"


def test_dynamic_obstacles_never_onto_a_uav_and_movers_persist():
    s = _scenario(5, 5, [(0, 1, (0, 0)), (1, 1, (4, 4)), (2, 1)], seed=11,
                  dynamic=DynamicObstacles(count=6, move_prob=1.0, appear_rate=0.3, lifetime=2))
    w = World(s)
    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(60):
        before = list(w.dynamic.movers)
        moves = {i: w.actions(i)[int(rng.integers(len(w.actions(i))))] for i in w.alive_ids()}
        w.apply(moves)
        moved += sum(a != b for a, b in zip(before, w.dynamic.movers))
        assert len(set(w.dynamic.movers)) == 6                  # no mover lost or merged
        for x, y in w.positions().values():
            assert not w.obstacles[y, x]
        assert all(end > w.step for end in w.dynamic.transient.values())
    assert moved > 0                              # candidates never hit an obstacle:
    assert w.rejected["obstacle"] == w.rejected["outside"] == w.rejected["too_far"] == 0


def test_dynamic_obstacles_are_seeded():
    s = _scenario(8, 8, [(0, 1, (0, 0))], seed=5,
                  dynamic=DynamicObstacles(count=4, move_prob=0.5, appear_rate=0.05, lifetime=3))
    runs = []
    for _ in range(2):
        w = World(s)
        masks = []
        for _ in range(15):
            w.apply({})
            masks.append(w.obstacles.copy())
        runs.append(masks)
    assert all(np.array_equal(a, b) for a, b in zip(*runs))
    other = World(_scenario(8, 8, [(0, 1, (0, 0))], seed=6, dynamic=s.dynamic))
    assert other.dynamic.movers != World(s).dynamic.movers


def test_resolve_in_place_keeps_the_uav_already_on_the_contested_cell():
    # UAV 0 (first in the order) moves onto (2, 0) where UAV 1 stays: UAV 1 keeps its cell
    s = _scenario(6, 3, [(0, 1, (1, 0)), (1, 1, (2, 0)), (2, 1, (3, 0))])
    w = World(s)
    assert w.resolve_in_place({0: (2, 0), 1: (2, 0)}) == {0: (1, 0), 1: (2, 0), 2: (3, 0)}
    # a chain: 2 wants 1's cell, 1 wants 0's cell, 0 stays -> all stay
    assert w.resolve_in_place({1: (1, 0), 2: (2, 0)}) == {0: (1, 0), 1: (2, 0), 2: (3, 0)}
    # two UAVs onto an empty cell: the first in decision order gets it
    assert w.resolve_in_place({1: (2, 1), 2: (2, 1)}) == {0: (1, 0), 1: (2, 1), 2: (3, 0)}
    # an illegal move stays, and whoever wanted its cell yields to it
    assert w.resolve_in_place({0: (9, 0), 1: (1, 0)}) == {0: (1, 0), 1: (2, 0), 2: (3, 0)}
    result = w.apply({0: (2, 0), 2: (2, 0)})
    assert w.positions() == {0: (1, 0), 1: (2, 0), 2: (3, 0)}
    assert [(v.uav_id, v.kind, v.other) for v in result.violations] == [
        (1, "collision", 0), (2, "collision", 0)]       # reported against the first claimant


def test_check_moves_names_each_kind():
    s = _scenario(6, 6, [(0, 1, (0, 0)), (1, 2, (3, 3)), (2, 1, (5, 5))], static_obstacles=((4, 4),))
    w = World(s)
    kinds = {v.uav_id: v.kind for v in w.check_moves({0: (-1, 0), 1: (4, 4), 2: (5, 2)})}
    assert kinds == {0: "outside", 1: "obstacle", 2: "too_far"}
    v = w.check_moves({0: (1, 1), 2: (4, 5), 1: (4, 5)})
    assert [(x.uav_id, x.kind, x.other) for x in v] == [(2, "collision", 1)]


def test_a_resolver_may_fix_a_move_and_is_checked_again():
    s = _scenario(6, 3, [(0, 1, (0, 0)), (1, 1, (1, 0))])
    w = World(s)
    calls = []

    def resolver(world, violations, moves):
        calls.append([v.kind for v in violations])
        return {1: (2, 1)} if len(calls) == 1 else {}

    res = w.apply({0: (1, 0), 1: (1, 0)}, resolver)
    assert calls == [["collision"]]
    assert w.positions() == {0: (1, 0), 1: (2, 1)}
    assert [v.kind for v in res.violations] == ["collision"] and w.rejected["collision"] == 1
