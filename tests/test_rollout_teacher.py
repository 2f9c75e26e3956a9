"""The rollout teacher (planners/rollout.py): deterministic, legal, a valid teacher output, and
never slower than the expert where its model of the world is the world (by construction)."""
import math

import numpy as np
import pytest

from uav_coverage_core.bags import iter_decisions, read_mission
from uav_coverage_tools.cli.errors import CliError
from uav_coverage_tools.cli.run_checks import check_ros_policy
from uav_coverage_core.planners.base import blocked_cells, choose
from uav_coverage_core.planners.expert import ExpertPlanner
from uav_coverage_core.planners.registry import make_planner, planner_names
from uav_coverage_core.planners.rollout import BASE_KIND, RolloutPlanner, scenario_threshold
from uav_coverage_tools.runner.collect import CollectConfig, collect, episode_dir
from uav_coverage_tools.runner.headless import audit, run_mission
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.world import World


def mission(seed, side=10, radii=(1, 1), **kw):
    """A small static mission without events (where the rollout's model is exact)."""
    uavs = tuple(UavSpec(id=i, radius=r) for i, r in enumerate(radii))
    return Scenario(name=f"rollout-test-{seed}", seed=seed, width=side, height=side + 2,
                    uavs=uavs, threshold=0.99, max_steps=200, **kw)


def steps(result):
    s = result.world.steps_to_threshold()
    return s if s is not None else result.scenario.max_steps


def test_threshold_read_back_as_the_scenario_gave_it():
    assert scenario_threshold(float(np.float32(0.99))) == 0.99
    assert scenario_threshold(0.95) == 0.95


def test_registered_and_parameters_checked():
    assert "rollout" in planner_names()
    p = make_planner("rollout", k=2, horizon=None)
    assert isinstance(p, RolloutPlanner) and p.k == 2 and p.horizon is None
    with pytest.raises(ValueError, match="k must be"):
        RolloutPlanner(k=0)
    with pytest.raises(ValueError, match="horizon"):
        RolloutPlanner(horizon=0)


def test_same_scenario_same_trajectory_and_no_violation():
    sc = mission(5, radii=(1, 2))
    a = run_mission(sc, RolloutPlanner(k=3, horizon=8))
    b = run_mission(sc, RolloutPlanner(k=3, horizon=8))
    assert a.positions == b.positions and len(a.positions) > 2
    assert a.world.reached
    assert sum(audit(a).values()) == 0


def test_every_candidate_scored_in_range_with_a_reason():
    sc = mission(2, radii=(1, 2, 1))
    planner = RolloutPlanner(k=3, horizon=6)
    seen = 0

    def check(world, snap, decisions):
        nonlocal seen
        claimed = {}
        for uid in snap.order:
            v = decisions[uid].values
            assert v.source == "rollout" and v.cells == tuple(snap.actions(uid))
            assert all(0.0 <= s <= 100.0 and math.isfinite(s) for s in v.scores)
            assert all(r for r in v.reasons)
            blocked = blocked_cells(snap, uid, claimed)
            assert all(s == 0.0 for c, s in zip(v.cells, v.scores) if c in blocked)
            free = [s for c, s in zip(v.cells, v.scores) if c not in blocked]
            if free:      # the move taken is the best scored, at 100
                assert max(free) == 100.0
                assert decisions[uid].cell == choose(v, blocked, snap.agent(uid).cell)
            claimed[uid] = decisions[uid].cell
            seen += sum(r.startswith("rollout:") for r in v.reasons)

    result = run_mission(sc, planner, on_decide=check)
    assert result.world.reached and seen > 0


@pytest.mark.parametrize("sc", [mission(0, radii=(1, 2)), mission(1, radii=(1, 2)),
                                TABLE3[1].scenario(0)], ids=["small0", "small1", "table3-1-0"])
def test_the_expert_picks_rollout_is_the_experts_own_flight(sc):
    """The model is exact here: rolling the expert's own first pick out to the end gives the
    steps the expert flies in the real world (Table III row 1 at seed 0 reaches tau = 0.99 with
    exactly 594 of 600 cells: the state carries tau as float32, 0.99000001)."""
    expert = run_mission(sc, ExpertPlanner(plan_kind=BASE_KIND))   # the rollout's base
    planner = RolloutPlanner(k=3, horizon=None)
    planner.reset(sc.seed)
    snap = snapshot_roundtrip(World(sc).snapshot())
    first = snap.order[0]
    v = planner.base.score(snap, first, {})
    pick = choose(v, blocked_cells(snap, first, {}), snap.agent(first).cell)
    _, flown, reached = planner.rollout(snap, planner.base.fork(), {first: pick})
    assert reached and flown == steps(expert)


@pytest.mark.parametrize("seed,radii,opts", [(0, (1, 1), {}), (3, (1, 2), {}), (4, (2, 1, 1), {}),
                                             (3, (1, 2), {"replan": True}),
                                             (6, (1, 2), {"plans": True})])
def test_never_slower_than_the_expert_with_whole_mission_rollouts(seed, radii, opts):
    """At every decision the chosen move's rollout needs no more steps than the expert's pick's
    (the pick is among those rolled out); the next decision's expert pick flies on what was
    chosen (the model is exact), so the mission needs no more steps than the expert's."""
    sc = mission(seed, radii=radii)
    planner = RolloutPlanner(k=3, horizon=None, **opts)
    chain = []          # per decision with a choice: (step, expert pick's steps, chosen's steps)

    orig = planner.score

    def spy(snap, uav_id, claimed):
        v = orig(snap, uav_id, claimed)
        if planner.last:
            chain.append((snap.step, planner.last["expert"][1], planner.last["chosen"][1]))
        return v

    planner.score = spy
    result = run_mission(sc, planner)
    expert = run_mission(sc, ExpertPlanner(plan_kind=BASE_KIND))   # the rollout's base
    assert len(chain) > 5 and sum(audit(result).values()) == 0
    assert all(chosen <= pick for _, pick, chosen in chain)
    for (t0, _, chosen), (t1, pick, _) in zip(chain, chain[1:]):
        assert pick == chosen - (t1 - t0)       # the chosen rollout is what then happens
    assert steps(result) <= steps(expert)
    assert steps(result) == chain[-1][0] + chain[-1][2] <= chain[0][0] + chain[0][2]


def test_collect_with_the_rollout_teacher_writes_bags(tmp_path):
    cfg = CollectConfig(teacher="rollout", seed=1, sides=(8,), radii=(1,), uavs=(2, 2),
                        max_steps=40, dynamic_share=0.0, events_share=0.0, static_share=0.0,
                        compare_greedy=False)
    data = collect(tmp_path, cfg, 1, jobs=1, progress=False)
    assert not data["missing"] and data["violations"] == 0 and data["rows"] > 0
    rec = read_mission(episode_dir(tmp_path, 0))
    assert rec.custom_data["teacher"] == "rollout"
    decisions = list(iter_decisions(rec))
    assert decisions and all(d.values.source == "rollout" for d in decisions)
    assert any(r.startswith("rollout:") for d in decisions for r in d.values.reasons)


def test_ros_refuses_the_rollout_teacher():
    with pytest.raises(CliError, match="headless"):
        check_ros_policy("rollout")
    check_ros_policy("expert")
