"""The built-in expert planner: its Q values, its decisions, its plan, and its missions."""

import numpy as np
import pytest

from uav_coverage_core.planners.base import blocked_cells, decide_team
from uav_coverage_core.planners.expert import ExpertPlanner
from uav_coverage_core.planners.expert_lanes import Rect, leaf_route, make_plan, simulate
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_tools.runner.headless import audit, run_mission
from uav_coverage_core.scenario.model import DynamicObstacles, Event, Scenario, UavSpec
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.grid import chebyshev, footprint_slices
from uav_coverage_core.world.snapshot import AgentView, Snapshot
from uav_coverage_core.world.world import World


def scenario(w, h, radii, seed=0, **kw):
    return Scenario(name="t", seed=seed, width=w, height=h,
                    uavs=tuple(UavSpec(i, r) for i, r in enumerate(radii)), **kw)


def fly(sc, planner):
    result = run_mission(sc, planner)
    return result, result.world.steps_to_threshold()


def test_every_candidate_scored_in_range_with_a_reason():
    world = World(scenario(20, 15, (1, 2, 3), seed=4))
    planner = ExpertPlanner()
    for _ in range(6):
        snap = world.snapshot()
        decisions = decide_team(planner, snap)
        for uid, d in decisions.items():
            v = d.values
            assert v.source == "expert" and v.uav_id == uid
            assert list(v.cells) == snap.actions(uid)  # every candidate, in the snapshot's order
            assert all(0.0 <= s <= 100.0 and np.isfinite(s) for s in v.scores)
            assert all(isinstance(r, str) and r for r in v.reasons)
        world.apply({uid: d.cell for uid, d in decisions.items()})


def test_scores_are_graded_and_the_chosen_cell_scores_highest():
    snap = World(scenario(30, 30, (3,), seed=1)).snapshot()
    v = ExpertPlanner().score(snap, 0, {})
    scores = np.array(v.scores)
    assert scores.max() == pytest.approx(100.0)
    assert len(np.unique(np.round(scores, 3))) >= 10  # graded, not one-hot
    chosen = decide_team(ExpertPlanner(), snap)[0].cell
    assert v.scores[v.cells.index(chosen)] == pytest.approx(100.0)
    # a move with no new cell ranks below every move that gains cells
    stay = v.scores[v.cells.index(snap.agent(0).cell)]
    assert stay < 50.0


def test_blocked_cells_score_zero_and_are_never_chosen():
    sc = scenario(12, 12, (2, 2, 2, 1, 1), seed=3)
    world, planner = World(sc), ExpertPlanner()
    for _ in range(12):
        if world.done:
            break
        snap = world.snapshot()
        claimed = {}
        for uid in snap.order:
            v = planner.score(snap, uid, claimed)
            blocked = blocked_cells(snap, uid, claimed)
            for c, s, why in zip(v.cells, v.scores, v.reasons):
                if c in blocked:
                    assert s == 0.0 and why.startswith("blocked")
        decisions = decide_team(planner, snap)
        cells = [d.cell for d in decisions.values()]
        assert len(set(cells)) == len(cells)
        claimed = {}
        for uid in snap.order:
            assert decisions[uid].cell not in blocked_cells(snap, uid, claimed)
            claimed[uid] = decisions[uid].cell
        assert not world.check_moves({u: d.cell for u, d in decisions.items()})
        world.apply({u: d.cell for u, d in decisions.items()})


def test_claims_of_earlier_uavs_lower_the_gain():
    agents = (AgentView(0, (5, 5), 2, ((5, 5),)), AgentView(1, (9, 5), 2, ((9, 5),)))
    snap = Snapshot(0, 15, 11, 0.99, np.zeros((11, 15), bool), np.zeros((11, 15), bool), agents, (0.0,))
    planner = ExpertPlanner()
    alone = planner.score(snap, 1, {})
    shared = planner.score(snap, 1, {0: (7, 5)})
    i = alone.cells.index((8, 5))
    assert "+25 new cells" in alone.reasons[i]
    assert "+5 new cells" in shared.reasons[i]  # columns 5..9 claimed: column 10 is left
    j = shared.cells.index((7, 5))
    assert shared.scores[j] == 0.0 and shared.reasons[j] == "blocked: UAV 0 claimed it"


def test_radius_below_one_is_rejected_clearly():
    agents = (AgentView(0, (1, 1), 0, ((1, 1),)),)
    snap = Snapshot(0, 4, 4, 0.99, np.zeros((4, 4), bool), np.zeros((4, 4), bool), agents, (0.0,))
    with pytest.raises(ValueError, match="radius"):
        ExpertPlanner().score(snap, 0, {})


def test_lane_route_covers_its_rectangle():
    for (w, h, r, p) in ((30, 10, 3, (3, 3)), (25, 20, 2, (12, 9)), (17, 9, 1, (16, 0)), (8, 40, 3, (0, 39))):
        uncovered = np.ones((h, w), bool)
        route = leaf_route(uncovered, Rect(0, w, 0, h), p, r)
        seen = np.zeros_like(uncovered)
        prev = p
        for c in [p] + route:
            assert chebyshev(prev, c) <= r
            seen[footprint_slices(c, r, w, h)] = True
            prev = c
        assert seen.all(), (w, h, r)
        # zigzag lanes: close to r(3r+1) new cells a step on a long free band
        if (w, h, r) == (30, 10, 3):
            assert len(route) <= 10


def test_plan_splits_the_grid_among_the_uavs():
    sc = scenario(30, 25, (3, 2, 3, 2, 2, 1), seed=0)
    snap = World(sc).snapshot()
    uncovered = snap.free & ~snap.covered
    plan = make_plan(uncovered, [a.cell for a in snap.agents], [a.radius for a in snap.agents])
    owner = np.full(uncovered.shape, -1)
    for k, rc in enumerate(plan.regions):
        assert (owner[rc.y0:rc.y1, rc.x0:rc.x1] == -1).all()  # disjoint rectangles
        owner[rc.y0:rc.y1, rc.x0:rc.x1] = k
    assert (owner[uncovered] >= 0).all()  # every uncovered cell has an owner
    assert plan.makespan < 2 * World(sc).lower_bound() + 2


def test_missions_fly_the_plan():
    """Without obstacles the mission reaches tau when the plan's own simulation says (+-1)."""
    for ri, seed in ((1, 0), (4, 1), (6, 2)):
        sc = TABLE3[ri].scenario(seed)
        snap = World(sc).snapshot()
        uncovered = snap.free & ~snap.covered
        allowed = int((1 - snap.threshold) * snap.free.sum() + 1e-9)
        radii = [a.radius for a in snap.agents]
        plan = make_plan(uncovered, [a.cell for a in snap.agents], radii, allowed=allowed)
        planned = simulate(uncovered, radii, plan.routes, allowed)
        _, flown = fly(sc, ExpertPlanner())
        assert abs(flown - planned) <= 1, (ri, seed, flown, planned)


@pytest.mark.parametrize("name, sc", [
    ("failure", scenario(25, 20, (1, 2, 3), seed=2, events=(Event(step=6, fail=2),))),
    ("join", scenario(25, 20, (1, 2), seed=5, events=(Event(step=4, join=UavSpec(7, 3, (24, 19))),))),
    ("dynamic", scenario(25, 25, (2, 3, 1), seed=6,
                         dynamic=DynamicObstacles(count=6, move_prob=0.5, appear_rate=0.003, lifetime=6))),
    ("walls", scenario(20, 20, (2, 2), seed=7, static_obstacles=tuple((x, 10) for x in range(2, 18)),
                       dynamic=DynamicObstacles(count=3, move_prob=0.3))),
    ("tiny", scenario(1, 1, (1,), seed=0)),
    ("one column", scenario(1, 30, (1, 2), seed=1)),
    ("radius 10", scenario(6, 5, (10, 1), seed=2)),
])
def test_missions_reach_tau_without_violations(name, sc):
    planner = ExpertPlanner()
    result, steps = fly(sc, planner)
    assert steps is not None, name
    assert audit(result) == {"collision": 0, "obstacle": 0, "outside": 0, "too_far": 0,
                             "swap": 0, "separation": 0}
    assert sum(result.world.rejected.values()) == 0, name  # it never asked for a bad move


def test_lost_coverage_and_joins_make_a_new_plan():
    sc = scenario(30, 30, (2, 3, 2), seed=8, events=(Event(step=5, fail=1),
                                                     Event(step=9, join=UavSpec(9, 2, (0, 29)))))
    planner = ExpertPlanner()
    world = World(sc)
    reasons = []
    while not world.done:
        before = planner.plans_made
        decisions = decide_team(planner, world.snapshot())
        if planner.plans_made > before:
            reasons.append((world.step, planner.last_replan_reason))
        world.apply({u: d.cell for u, d in decisions.items()})
    assert world.reached
    assert reasons[0] == (0, "no plan yet")
    assert (5, "the UAVs changed") in reasons and (9, "the UAVs changed") in reasons


def test_a_restarted_expert_decides_from_the_snapshot_alone():
    sc = TABLE3[6].scenario(1)
    _, kept = fly(sc, ExpertPlanner())
    world, planner = World(sc), ExpertPlanner()
    while not world.done:
        if world.step == 4:
            planner = ExpertPlanner()  # a restarted process: no memory of the plan
        snap = world.snapshot()
        decisions = decide_team(planner, snap)
        world.apply({u: d.cell for u, d in decisions.items()})
    assert world.reached and world.steps_to_threshold() <= kept + 3
    # a plan from a mismatched step is not trusted
    stale = ExpertPlanner()
    w2 = World(sc)
    decide_team(stale, w2.snapshot())
    for _ in range(3):
        w2.apply({})
    decide_team(stale, w2.snapshot())
    assert stale.last_replan_reason == "the plan is for step 0, the snapshot is step 3"


def test_same_scenario_same_mission():
    sc = TABLE3[4].scenario(2)
    a, _ = fly(sc, ExpertPlanner())
    b, _ = fly(sc, ExpertPlanner())
    assert a.positions == b.positions


def test_beats_greedy_on_table3_rows():
    """3 Table III rows x 3 random starts: a clear margin in steps to 99%."""
    expert, greedy = ExpertPlanner(), GreedyPlanner()
    rows = {}
    for ri in (1, 3, 6):
        e, g = [], []
        for seed in range(3):
            sc = TABLE3[ri].scenario(seed)
            e.append(fly(sc, expert)[1])
            g.append(fly(sc, greedy)[1])
        assert None not in e and None not in g
        rows[ri] = (np.mean(e), np.mean(g))
    for ri, (e, g) in rows.items():
        assert e < g, (ri, rows)
    mean_e = np.mean([e for e, _ in rows.values()])
    mean_g = np.mean([g for _, g in rows.values()])
    assert mean_e <= 0.85 * mean_g, rows


def test_team_decisions_8_uavs_50x50():
    """Every UAV of a team of 8 on 50 x 50 decides a legal cell each step (its decision time,
    target < 50 ms, is benchmarks/bench_team_decision.py's figure)."""
    world = World(scenario(50, 50, (1, 2, 3, 1, 2, 3, 2, 3), seed=0))
    planner = ExpertPlanner()
    for _ in range(15):
        snap = world.snapshot()
        decisions = decide_team(planner, snap)
        assert sorted(decisions) == world.alive_ids()
        assert all(d.cell in world.actions(u) for u, d in decisions.items())
        assert not world.apply({u: d.cell for u, d in decisions.items()}).violations
