"""The onboard lane plans of a swarm stay in agreement (``PlanTracker.fingerprint``, the state's
``plan_epoch``), ROS-free:

- trackers fed the same snapshots have the same fingerprint at every step, whichever UAV
  each one scores; a planner without a plan reports 0;
- a tracker restarted mid-mission (it makes its plan from the state it finds) disagrees, and
  once the state's ``plan_epoch`` moves to a later step every tracker plans anew from that
  state and all agree again until the end of the mission;
- a packed state (bit grids, paths as moves) rebuilds the same snapshot as an unpacked one.
"""
from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from uav_coverage_core.planners.base import decide_team
from uav_coverage_core.planners.expert import ExpertPlanner
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.planners.plan_tracker import PlanTracker, disagreements, plan_fingerprint
from uav_coverage_core.scenario.generator import random_scenario
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.msg_codec import snapshot_from_states, snapshot_roundtrip, states_fields
from uav_coverage_core.world.world import World


def _mission_snapshots(scenario, epochs=None):
    """The snapshots of an expert-flown mission; ``epochs`` {step: plan_epoch} from that step."""
    world, expert, epoch = World(scenario), ExpertPlanner(), 0
    while not world.done:
        epoch = (epochs or {}).get(world.step, epoch)
        snap = dataclasses.replace(snapshot_roundtrip(world.snapshot()), plan_epoch=epoch)
        yield snap
        world.apply({u: d.cell for u, d in decide_team(expert, snap).items()})


def test_trackers_fed_the_same_states_agree():
    sc = TABLE3[6].scenario(2)
    trackers = [PlanTracker() for _ in sc.uavs]
    assert all(t.fingerprint() == 0 for t in trackers)
    seen = set()
    for snap in _mission_snapshots(sc):
        prints = set()
        for k, t in enumerate(trackers):
            uid = snap.order[k % len(snap.order)]
            t.costs(snap, uid)
            prints.add(t.fingerprint())
        assert len(prints) == 1 and 0 not in prints, snap.step
        seen |= prints
    assert len(seen) > 3      # the plan advances: its fingerprint changes along the mission
    assert plan_fingerprint(GreedyPlanner()) == 0


def test_a_restarted_tracker_agrees_again_after_the_epoch_moves():
    sc = random_scenario(7, static=True, fail=True, uavs=(4, 6))
    restart, epoch_step = 6, 7
    steady, restarted = PlanTracker(), PlanTracker()
    after = []
    for snap in _mission_snapshots(sc, {epoch_step: epoch_step}):
        steady.costs(snap, snap.order[0])
        if snap.step == restart:
            restarted = PlanTracker()          # the node came back with no plan
        if snap.step >= restart:
            restarted.costs(snap, snap.order[-1])
            if snap.step == restart:
                assert restarted.fingerprint() != steady.fingerprint()
        else:
            restarted.costs(snap, snap.order[-1])
        if snap.step >= epoch_step:
            after.append(steady.fingerprint() == restarted.fingerprint())
            np.testing.assert_array_equal(steady.costs(snap, snap.order[0]),
                                          restarted.costs(snap, snap.order[0]))
    assert after and all(after)


def test_packed_states_rebuild_the_same_snapshot():
    """Unpacked, packed and packed + deflated states rebuild one snapshot; deflated is the
    smallest once the grids have structure; a stream that does not inflate is a ValueError."""
    for seed in range(4):
        world, greedy = World(random_scenario(seed, static=True, dynamic=True, fail=True,
                                              join=True)), GreedyPlanner()
        while not world.done:
            snap = world.snapshot()
            a, b = snapshot_roundtrip(snap), snapshot_roundtrip(snap, packed=True)
            c = snapshot_roundtrip(snap, packed=True, compressed=True)
            for other in (b, c):
                assert a.agents == other.agents and a.coverage_history == other.coverage_history
                np.testing.assert_array_equal(a.obstacles, other.obstacles)
                np.testing.assert_array_equal(a.covered, other.covered)
            world.apply({u: d.cell for u, d in decide_team(greedy, a).items()})
    size = {}
    for mode in ("packed", "compressed"):
        f = states_fields(snap, packed=True, compressed=mode == "compressed")
        size[mode] = (len(f["obstacles"]) + len(f["covered"])
                      + sum(len(a["moves"]) for a in f["agents"]))
    assert size["compressed"] < 0.6 * size["packed"], size
    bad = states_fields(snap, packed=True, compressed=True)
    bad["covered"] = np.frombuffer(b"\xff\xff\x00\x13", np.uint8)
    with pytest.raises(ValueError, match="does not inflate"):
        snapshot_from_states(SimpleNamespace(**{**bad, "agents": [
            SimpleNamespace(**a) for a in bad["agents"]]}))


def test_disagreements_count_the_plans_off_the_most_common():
    assert disagreements([]) == disagreements([0, 0]) == 0
    assert disagreements([5, 5, 5, 0]) == 0
    assert disagreements([5, 9, 5, 5]) == 1
    assert disagreements([5, 9]) == 1 and disagreements([5, 9, 7, 9]) == 2
