"""The onboard lane plan behind the ``plan_steps`` feature, and the ``compactness`` feature.

- ``PlanTracker`` gives a UAV the same costs whether the process scores every UAV (headless)
  or only its own (one policy node per UAV), and its next waypoint costs 0;
- the inputs the flying student feeds its network (``StudentPlanner.encode_inputs`` with its
  tracker, step by step) equal the rows training encodes from the mission's bag.
"""
from __future__ import annotations

import numpy as np
import pytest

from uav_coverage_core.bags.reader import read_mission
from uav_coverage_core.bags.writer import MissionBagWriter
from uav_coverage_core.features.encoder import ACTION_NAMES, encode
from uav_coverage_core.features.onnx_io import INPUT_NAMES
from uav_coverage_tools.learning import dataset as ds
from uav_coverage_core.planners.base import Planner, decide_team
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_tools.runner.collect import EpisodeRecorder, TimedPlanner
from uav_coverage_tools.runner.headless import run_mission
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.world import World

A = {n: i for i, n in enumerate(ACTION_NAMES)}


def test_plan_steps_feature_is_scaled_shifted_far_off_the_plan_clipped_and_checked():
    world = World(Scenario("p", 1, 12, 10, (UavSpec(0, 1), UavSpec(1, 2))))
    snap = snapshot_roundtrip(world.snapshot())
    k = len(snap.actions(0))
    steps = np.arange(k, dtype=float)
    f = encode(snap, 0, {}, steps)
    np.testing.assert_allclose(f.actions[:, A["plan_steps"]], np.minimum(steps / 10, 1))
    one = encode(snap, 0, {}, steps + 1).actions[:, A["plan_steps"]]      # cheapest 1: as is
    np.testing.assert_allclose(one, np.minimum((steps + 1) / 10, 1), rtol=1e-6)
    # off the plan (version 2 read J / 10, 1.0 for every candidate once 10 off): the cheapest
    # reads 0.1 (not 0, the plan's waypoint), the others their steps beyond it, clipped at 10
    near = encode(snap, 0, {}, steps + 6).actions[:, A["plan_steps"]]
    np.testing.assert_allclose(near, np.minimum((steps + 1) / 10, 1), rtol=1e-6)
    far = encode(snap, 0, {}, np.where(steps < 3, 14.0 + steps, 40.0)).actions[:, A["plan_steps"]]
    np.testing.assert_allclose(far, np.where(steps < 3, 0.1 + steps / 10, 1.0), rtol=1e-6)
    assert encode(snap, 0, {}).actions[:, A["plan_steps"]].sum() == 0
    with pytest.raises(ValueError, match="plan_steps has shape"):
        encode(snap, 0, {}, steps[:-1])


def _scenario(seed=4):
    return Scenario("plan", seed, 16, 14, (UavSpec(0, 1), UavSpec(1, 2), UavSpec(2, 1)),
                    static_obstacles=((7, 7), (8, 7)), max_steps=80)


def test_one_node_per_uav_gets_the_costs_of_the_headless_tracker():
    """Headless: one tracker scores every UAV. Over ROS: each node's tracker scores only its
    own UAV, on its own copy of the snapshot. Their costs must agree at every step."""
    world = World(_scenario())
    shared = PlanTracker()
    nodes = {u.id: PlanTracker() for u in world.scenario.uavs}
    greedy = GreedyPlanner()
    zero_at_waypoint = 0
    while not world.done:
        snap = snapshot_roundtrip(world.snapshot())
        decisions = decide_team(greedy, snap)
        for uid in decisions:
            a = shared.costs(snap, uid)
            b = nodes[uid].costs(snapshot_roundtrip(world.snapshot()), uid)
            np.testing.assert_array_equal(a, b, err_msg=f"UAV {uid} at step {snap.step}")
            assert a.shape == (len(snap.actions(uid)),) and (a >= 0).all()
            zero_at_waypoint += int((a == 0).any())
        world.apply({uid: d.cell for uid, d in decisions.items()})
    assert shared.plans_made >= 1 and zero_at_waypoint > 0


class _StudentPath(Planner):
    """Decides like greedy, and encodes every decision as ``StudentPlanner.score`` does (its
    own tracker, in flight), keeping the inputs."""

    name = "greedy"

    def __init__(self):
        self.greedy = GreedyPlanner()
        self.inputs: list[dict] = []

    def reset(self, seed: int = 0) -> None:
        self.plan = PlanTracker()

    def score(self, snap, uav_id, claimed):
        inputs, _ = StudentPlanner.encode_inputs(snap, uav_id, claimed, self.plan)
        self.inputs.append(inputs)
        return self.greedy.score(snap, uav_id, claimed)


def test_flying_student_inputs_equal_the_training_rows_of_its_bag(tmp_path):
    path = _StudentPath()
    timer = TimedPlanner(path)
    with MissionBagWriter(tmp_path / "ep_00000") as bag:
        rec = EpisodeRecorder(bag, timer)
        result = run_mission(_scenario(), timer, on_decide=rec.on_decide)
        rec.finish(result.world)
    ep = ds.encode_bag_episode(tmp_path, tmp_path / "ep_00000")
    assert ep.rows == len(path.inputs) > 10
    plan_used = 0
    for r, flown in enumerate(path.inputs):
        f = ep.features(r)
        row = {"spatial": f.spatial, "agents": f.agents, "agent_mask": f.agent_mask,
               "actions": f.actions, "action_mask": f.action_mask, "global_ctx": f.global_ctx}
        for name in INPUT_NAMES:
            np.testing.assert_array_equal(flown[name][0], row[name], err_msg=f"{name}, row {r}")
        plan_used += int(f.actions[:, A["plan_steps"]].max() > 0)
    assert plan_used > 0                 # the plan feature is live, not a constant 0
    assert read_mission(tmp_path / "ep_00000").steps



def test_a_uav_in_transit_towards_its_next_waypoint_keeps_the_plan():
    """A route's next waypoint can lie several moves away (the waypoints between were swept
    already and are skipped). Every move that gets UAV 1 closer to it follows the plan, even
    through cells that are not waypoints (a zigzag): no new plan. Moving away from it, far
    off the route, is off the plan: a new one."""
    world = World(Scenario("transit", 1, 40, 6, (UavSpec(0, 1, (0, 0)), UavSpec(1, 1, (1, 0))),
                           max_steps=100))
    plan = PlanTracker()
    plan.costs(snapshot_roundtrip(world.snapshot()), 1)
    track = plan._expert._state.tracks[1]
    track.route, track.ptr = [(x, 1) for x in range(20, 40)], 0      # a far lane
    for k in range(5):
        x, y = world.snapshot().agent(1).cell
        world.apply({0: (0, 0), 1: (x + 1, 1 - y)})                  # closer, a zigzag
        plan.costs(snapshot_roundtrip(world.snapshot()), 1)
        assert world.snapshot().agent(1).cell == (x + 1, 1 - y)
        assert plan.plans_made == 1, (k, plan._expert.last_replan_reason)
    x, y = world.snapshot().agent(1).cell
    world.apply({0: (0, 0), 1: (x - 1, y)})
    plan.costs(snapshot_roundtrip(world.snapshot()), 1)
    assert plan.plans_made == 2 and "off its route" in plan._expert.last_replan_reason
