"""Separation in the air (world.separation): swaps and moves flown at the same time that pass
closer than the scenario's min_separation are new violation kinds, refused by the world,
blamed on the mover (of two movers the later), settled by keeping UAVs in place, counted by
the independent audit, refused over ROS with their own reason codes, and avoided by the
planners' chain (blocked cells)."""
import random

import pytest

from uav_coverage_core.planners.base import blocked_cells, decide_team
from uav_coverage_core.planners.registry import make_planner
from uav_coverage_core.planners.student import default_model_path
from uav_coverage_tools.runner.headless import air_conflicts, audit, run_mission
from uav_coverage_core.scenario.generator import random_scenario
from uav_coverage_core.scenario.loader import ScenarioError, load_scenario
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.separation import closest_approach, conflict
from uav_coverage_core.world.world import World


def world(cells, radii=None, min_sep=1.0, w=8, h=8):
    radii = radii or [1] * len(cells)
    sc = Scenario(name="sep", seed=1, width=w, height=h, min_separation=min_sep,
                  uavs=tuple(UavSpec(i, r, c) for i, (c, r) in enumerate(zip(cells, radii))))
    return World(sc)


def kinds(w, moves):
    return sorted((v.uav_id, v.kind, v.other) for v in w.check_moves(moves)
                  if v.kind in ("swap", "separation"))


def test_swap_is_refused_and_settled_by_staying():
    w = world([(0, 0), (1, 0)])
    assert kinds(w, {0: (1, 0), 1: (0, 0)}) == [(1, "swap", 0)]
    w.apply({0: (1, 0), 1: (0, 0)})                    # no resolver: the world settles it
    assert w.positions() == {0: (0, 0), 1: (1, 0)} and w.rejected["swap"] == 1


def test_crossing_diagonals_and_passing_through_a_hovering_uav_are_refused():
    w = world([(0, 0), (1, 0)])
    assert kinds(w, {0: (1, 1), 1: (0, 1)}) == [(1, "separation", 0)]
    w2 = world([(0, 0), (1, 0)], radii=[2, 1])         # UAV 0 flies through UAV 1's cell
    assert kinds(w2, {0: (2, 0)}) == [(0, "separation", 1)]          # the mover is blamed
    w2.apply({0: (2, 0)})
    assert w2.positions() == {0: (0, 0), 1: (1, 0)}
    # into the cell a UAV leaves sideways: the two pass 0.71 cells apart
    assert kinds(world([(0, 0), (1, 0)]), {0: (1, 0), 1: (1, 1)}) == [(1, "separation", 0)]


def test_following_parallel_and_ending_next_to_each_other_pass():
    w = world([(0, 0), (1, 0), (4, 0)])
    assert kinds(w, {0: (1, 0), 1: (2, 0)}) == []                    # a train
    assert kinds(w, {0: (0, 1), 1: (1, 1)}) == []                    # side by side
    assert kinds(w, {1: (2, 0), 2: (3, 0)}) == []                    # end 1 cell apart
    assert kinds(w, {}) == []                                         # staying always passes


def test_min_separation_is_the_scenarios():
    assert kinds(world([(0, 0), (1, 0)], min_sep=0.0), {0: (1, 1), 1: (0, 1)}) == []
    assert kinds(world([(0, 0), (1, 0)], min_sep=0.0), {0: (1, 0), 1: (0, 0)}) == [(1, "swap", 0)]
    w = world([(0, 0), (3, 0)], min_sep=1.5)                          # may not end adjacent
    assert kinds(w, {0: (1, 0), 1: (2, 0)}) == [(1, "separation", 0)]
    assert w.snapshot().min_separation == 1.5


def test_resolution_stops_the_other_when_staying_is_not_enough():
    w = world([(0, 0), (1, 0)], radii=[2, 1])
    # UAV 1 is blamed (later mover) but staying at (1, 0) leaves UAV 0 flying through it
    w.apply({0: (2, 0), 1: (1, 1)})
    assert not w.check_moves(w.positions())
    assert w.positions() in ({0: (0, 0), 1: (1, 0)}, {0: (0, 0), 1: (1, 1)})


def test_closed_form_and_the_audits_sampling_agree():
    rng = random.Random(4)
    for _ in range(3000):
        a0 = (rng.randrange(8), rng.randrange(8))
        b0 = (rng.randrange(8), rng.randrange(8))
        if a0 == b0:
            continue
        a1 = (a0[0] + rng.randint(-3, 3), a0[1] + rng.randint(-3, 3))
        b1 = (b0[0] + rng.randint(-3, 3), b0[1] + rng.randint(-3, 3))
        if a1 == b1:
            continue
        sep = rng.choice((0.0, 1.0, 1.5, 2.0))
        world_kind = conflict(a0, a1, b0, b1, sep)
        sampled = air_conflicts({0: a0, 1: b0}, {0: a1, 1: b1}, sep)
        assert {k for _, k in sampled} == ({world_kind} if world_kind else set()), \
            (a0, a1, b0, b1, sep, closest_approach(a0, a1, b0, b1))


@pytest.mark.parametrize("policy", ["greedy", "expert", "random", "sweep", "student"])
def test_planners_never_propose_a_swap_or_a_close_pass(policy):
    if policy == "student":
        assert default_model_path().exists(), f"no shipped student at {default_model_path()}"
    for seed in range(3):
        sc = random_scenario(seed, uavs=(4, 7), sides=(20, 25), max_steps=60)
        res = run_mission(sc, make_planner(policy))
        found = {k: n for k, n in audit(res).items() if n}
        assert found == {}, (policy, seed, found)
        w, planner = World(sc), make_planner(policy)   # every step's first proposals
        for _ in range(30):
            if w.done:
                break
            moves = {u: d.cell for u, d in decide_team(planner, w.snapshot()).items()}
            assert kinds(w, moves) == [], (policy, seed, w.step)
            w.apply(moves)


def test_blocked_cells_hold_the_air_conflicts():
    w = world([(0, 0), (1, 0), (5, 5)])
    snap = w.snapshot()
    blocked = blocked_cells(snap, 1, {0: (1, 1)})       # UAV 0 goes up-right, next to UAV 1
    # (0, 1): crossing UAV 0's diagonal; (1, 1): claimed; (0, 0): its old cell, swap-like pass
    assert {(1, 1), (0, 1), (0, 0)} <= blocked and (2, 0) not in blocked and (2, 1) not in blocked


def test_scenario_field_is_validated_and_saved(tmp_path):
    p = tmp_path / "s.yaml"
    text = "grid: {width: 5, height: 5}\nmin_separation: %s\nuavs:\n  - {id: 0, radius: 1}\n"
    p.write_text(text % "1.5")
    sc = load_scenario(p)
    assert sc.min_separation == 1.5 and sc.to_dict()["min_separation"] == 1.5
    p.write_text(text % "4")
    with pytest.raises(ScenarioError, match=r"min_separation: out of range: must be a number in "
                                            r"\[0, 3\]"):
        load_scenario(p)


def test_near_moves_and_first_unblocked_match_their_definitions():
    """The pre-filter of the separation check keeps exactly the moves whose box is within
    ``reach + max(min_sep, 1)`` (Chebyshev gap), and the lazy test of the expert's decision
    finds the first ranked candidate that ``blocked_cells`` leaves free."""
    from uav_coverage_core.planners.base import first_unblocked
    from uav_coverage_core.world.separation import near_moves

    def gap(cell, b0, b1):
        dx = max(min(b0[0], b1[0]) - cell[0], cell[0] - max(b0[0], b1[0]), 0)
        dy = max(min(b0[1], b1[1]) - cell[1], cell[1] - max(b0[1], b1[1]), 0)
        return max(dx, dy)

    rng = random.Random(7)
    for _ in range(3000):
        c = (rng.randint(0, 12), rng.randint(0, 12))
        others = [((rng.randint(0, 12), rng.randint(0, 12)), (rng.randint(0, 12), rng.randint(0, 12)))
                  for _ in range(rng.randint(0, 5))]
        r, sep = rng.randint(0, 4), rng.choice([0.0, 0.5, 1.0, 1.5, 2.0, 3.0])
        want = [m for m in others if gap(c, *m) < r + max(sep, 1.0)]
        assert near_moves(c, others, r, sep) == want
    for seed in range(40):
        n = rng.randint(2, 6)
        cells = rng.sample([(x, y) for x in range(7) for y in range(7)], n)
        w = world(cells, [rng.randint(1, 2) for _ in cells], min_sep=rng.choice([0.0, 1.0, 1.5]), w=7, h=7)
        snap = w.snapshot()
        claimed = {i: rng.choice(snap.actions(i)) for i in range(rng.randint(0, n - 1))}
        me = len(claimed)
        acts = snap.actions(me)
        blocked = blocked_cells(snap, me, claimed)
        ranked = rng.sample(range(len(acts)), len(acts))
        free = [k for k in ranked if acts[k] not in blocked]
        assert first_unblocked(snap, me, claimed, acts, ranked) == (free[0] if free else None)
