"""Decision waves (``planners.waves``): a UAV that waits only for the earlier UAVs within its
interaction distance decides exactly as under strict chaining.

- the wait lists: strict lists every earlier UAV; the local rule's distance is exact at its
  boundary; the rule a swarm needs is the widest of its backends' (an LLM: strict);
- input level: for random snapshots and random claims, the student's encoded features and the
  greedy / expert values of a UAV are the same with every earlier claim as with only those of
  its wait list;
- mission level: greedy, expert and the shipped student fly the Table III configurations and
  random scenarios with obstacles, dynamic obstacles, failures and joins with the same
  trajectories and the same values at every decision, strict or in waves, and waves need
  fewer sequential hops than strict chaining on a 50 x 50 grid with 8 UAVs;
- the greedy planner's far-field term is needed: with the local rule alone a greedy mission
  decides differently.
"""
from __future__ import annotations

import numpy as np
import pytest

from uav_coverage_core.features.encoder import encode
from uav_coverage_core.planners import waves
from uav_coverage_core.planners.base import decide_team
from uav_coverage_core.planners.expert import ExpertPlanner
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.planners.registry import make_planner
from uav_coverage_core.planners.student import default_model_path
from uav_coverage_tools.runner import headless
from uav_coverage_core.scenario.generator import random_scenario
from uav_coverage_core.scenario.model import DynamicObstacles, Scenario, UavSpec
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.world import World


def _snap(width, height, cells, radii, covered=None, obstacles=()):
    uavs = tuple(UavSpec(i, r, start=c) for i, (c, r) in enumerate(zip(cells, radii)))
    world = World(Scenario("w", 0, width, height, uavs, static_obstacles=tuple(obstacles)))
    if covered is not None:
        world.covered[:] = covered
    return snapshot_roundtrip(world.snapshot())


def test_wait_lists_strict_local_boundary_and_rules():
    # UAV 1 (r=1) at Chebyshev 2*(2+1)+1 = 7 from UAV 0 (r=2) waits; UAV 2 at 8 from both does not
    snap = _snap(30, 30, [(5, 5), (12, 5), (5, 20)], [2, 1, 1])
    assert waves.wait_lists(snap, "strict") == {0: (), 1: (0,), 2: (0, 1)}
    assert waves.wait_lists(snap, "local") == {0: (), 1: (0,), 2: ()}
    assert waves.local_reach(2, 1) == 7
    assert waves.wave_index(snap, waves.wait_lists(snap, "local")) == {0: 0, 1: 1, 2: 0}
    assert waves.rule_for(["onnx", "expert"]) == "local"
    assert waves.rule_for(["onnx", "greedy"]) == "greedy"
    assert waves.rule_for(["onnx", "gemini"]) == "strict"
    with pytest.raises(ValueError, match="unknown wave rule"):
        waves.wait_lists(snap, "fast")
    # on the wire: per UAV of the order its count, the lists flat; none: strict
    lists = waves.wait_lists(snap, "local")
    counts, flat = waves.flatten(snap.order, lists)
    assert (counts, flat) == ([0, 1, 0], [0])
    assert [waves.wait_list_of(snap.order, counts, flat, u) for u in snap.order] == [(), (0,), ()]
    assert waves.wait_list_of(snap.order, [], [], 2) == (0, 1)


def test_greedy_rule_waits_for_far_uavs_when_little_is_left():
    # all covered but one corner cell: UAV 2's nearest new cell is far, UAV 0 may claim it
    covered = np.ones((30, 30), dtype=bool)
    covered[0, 0] = False
    snap = _snap(30, 30, [(1, 1), (28, 28), (24, 28)], [1, 1, 1], covered)
    assert waves.wait_lists(snap, "local")[2] == (1,)
    assert waves.wait_lists(snap, "greedy")[2] == (0, 1)
    # nothing left to cover: no far field
    snap = _snap(30, 30, [(1, 1), (28, 28), (24, 28)], [1, 1, 1], np.ones((30, 30), bool))
    assert waves.wait_lists(snap, "greedy") == waves.wait_lists(snap, "local")


def _random_snapshots(n_snaps, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n_snaps):
        w, h = int(rng.integers(20, 45)), int(rng.integers(20, 45))
        n = int(rng.integers(3, 9))
        free = [(int(x), int(y)) for x, y in zip(rng.permutation(w)[:n], rng.permutation(h)[:n])]
        obstacles = [(int(rng.integers(w)), int(rng.integers(h))) for _ in range(25)]
        obstacles = [c for c in obstacles if c not in free]
        covered = rng.random((h, w)) < rng.uniform(0.0, 0.98)
        yield rng, _snap(w, h, free, [int(r) for r in rng.integers(1, 4, n)], covered, obstacles)


def test_claims_beyond_the_wait_list_change_no_input_or_value():
    greedy, expert = GreedyPlanner(), ExpertPlanner(track_advice=False)
    for rng, snap in _random_snapshots(40, 3):
        claims = {a.id: snap.actions(a.id)[int(rng.integers(len(snap.actions(a.id))))]
                  for a in snap.agents}
        for rule, planners in (("local", (expert,)), ("greedy", (greedy, expert))):
            lists = waves.wait_lists(snap, rule)
            for k, uid in enumerate(snap.order):
                full = {j: claims[j] for j in snap.order[:k]}
                mine = {j: claims[j] for j in lists[uid]}
                a, b = encode(snap, uid, full), encode(snap, uid, mine)
                for name in ("spatial", "agents", "actions", "global_ctx"):
                    np.testing.assert_array_equal(getattr(a, name), getattr(b, name), name)
                for p in planners:
                    assert p.score(snap, uid, full).scores == p.score(snap, uid, mine).scores


def _fly(scenario, policy, rule, monkeypatch):
    """The headless mission, strict (rule None) or in waves; (positions, per-step decisions as
    {uid: (cell, cells, scores)}, hops per step)."""
    hops, steps = [], []

    def in_waves(planner, snap):
        lists = waves.wait_lists(snap, rule)
        hops.append(max(waves.wave_index(snap, lists).values()) + 1)
        return waves.decide_team_waves(planner, snap, lists)

    monkeypatch.setattr(headless, "decide_team", decide_team if rule is None else in_waves)

    def record(world, snap, decisions):
        steps.append({u: (d.cell, tuple(d.values.cells), tuple(d.values.scores))
                      for u, d in decisions.items()})

    result = headless.run_mission(scenario, make_planner(policy), on_decide=record)
    return result.positions, steps, hops


def _scenarios(table_seeds, randoms):
    out = [row.scenario(s) for row in TABLE3 for s in table_seeds]
    for s in range(randoms):
        out.append(random_scenario(100 + s, static=True, dynamic=s % 2 == 0, fail=s % 3 != 1,
                                   join=s % 3 != 2))
    out.append(Scenario("big", 1, 50, 50, tuple(UavSpec(i, 1 + i % 3) for i in range(8)),
                        max_steps=200, dynamic=DynamicObstacles(count=3, move_prob=0.5)))
    return out


@pytest.mark.parametrize("policy,table_seeds,randoms", [
    ("greedy", (0, 1), 6), ("expert", (0, 1), 6), ("student", (0,), 3)])
def test_waves_fly_the_strict_missions(policy, table_seeds, randoms, monkeypatch):
    if policy == "student":
        assert default_model_path().exists(), f"no shipped student at {default_model_path()}"
    rule = waves.rule_for([policy])
    for sc in _scenarios(table_seeds, randoms):
        strict_pos, strict_steps, _ = _fly(sc, policy, None, monkeypatch)
        wave_pos, wave_steps, hops = _fly(sc, policy, rule, monkeypatch)
        assert wave_pos == strict_pos, sc.name
        assert wave_steps == strict_steps, sc.name
        if sc.name == "big":   # 8 UAVs on 50 x 50: far fewer hops than strict's 8
            assert np.mean(hops) < 5, (policy, np.mean(hops))


def test_greedy_far_field_is_needed(monkeypatch):
    differs = 0
    for sc in _scenarios((0,), 0):
        strict_pos, _, _ = _fly(sc, "greedy", None, monkeypatch)
        local_pos, _, _ = _fly(sc, "greedy", "local", monkeypatch)
        differs += local_pos != strict_pos
    assert differs > 0
