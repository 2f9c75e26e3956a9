"""Property tests of the world over random scenarios (hypothesis).

Scenarios come from the Table II generator (and from crowded 3..6-cell grids with dense dynamic
obstacles); every step gets a random joint move that mixes legal moves with illegal ones (out of
the grid, too far, onto obstacles, onto other UAVs, moves for UAVs that do not fly), sometimes
through a resolver hook that itself proposes illegal moves. After every ``World.apply``:
- no constraint is broken (distinct cells, inside, not on an obstacle, within r of the last cell);
- the covered set loses cells only at a step where a ``lose_coverage`` failure happened;
- C(t) equals a direct count over ``World.covered`` and ``World.obstacles``;
and the same scenario with the same moves gives the same mission.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from uav_coverage_core.scenario import (ON_FAILURE_CHOICES, DynamicObstacles, ScenarioError,
                                        random_scenario, scenario_from_dict)
from uav_coverage_core.scenario.generator import START_CHOICES
from uav_coverage_core.world import World, chebyshev, footprint_mask

SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
MAX_STEPS = 40


@st.composite
def missions(draw):
    """``(scenario, move_seed, steps, use_resolver)``."""
    crowded = draw(st.booleans())
    kw = dict(static=draw(st.booleans()), dynamic=draw(st.booleans()), fail=draw(st.booleans()),
              join=draw(st.booleans()), starts=draw(st.sampled_from(START_CHOICES)),
              on_failure=draw(st.sampled_from(ON_FAILURE_CHOICES)), max_steps=MAX_STEPS)
    if crowded:
        kw["sides"] = (3, 4, 5, 6)
    scenario = random_scenario(draw(st.integers(0, 2**31 - 1)), **kw)
    if crowded and draw(st.booleans()):     # dense dynamic obstacles on a small grid
        dyn = DynamicObstacles(count=draw(st.integers(0, 4)), move_prob=draw(st.sampled_from((0.5, 1.0))),
                               appear_rate=draw(st.sampled_from((0.0, 0.02, 0.1))),
                               lifetime=draw(st.integers(1, 5)))
        try:
            scenario = scenario_from_dict(dataclasses.replace(scenario, dynamic=dyn).to_dict())
        except ScenarioError:
            assume(False)                   # too many movers for this grid
    return (scenario, draw(st.integers(0, 2**31 - 1)), draw(st.integers(1, MAX_STEPS)),
            draw(st.booleans()))


def _proposal(world: World, rng: np.random.Generator, ids) -> dict:
    """A joint move for ``ids``: each legal, absent or one of the illegal kinds."""
    moves: dict = {}
    pos = world.positions()
    obstacle_cells = np.argwhere(world.obstacles)
    for i in ids:
        u = world.uavs[i]
        (x, y), r = u.cell, u.radius
        kind = int(rng.integers(9))
        if kind == 0:
            continue                                                  # absent: stays
        if kind == 1:                                                 # outside the grid
            moves[i] = [(-1 - int(rng.integers(3)), y), (world.width, y), (x, -1),
                        (x, world.height + int(rng.integers(3)))][int(rng.integers(4))]
        elif kind == 2:                                               # too far
            moves[i] = (x + r + 1 + int(rng.integers(3)), y - int(rng.integers(r + 2)))
        elif kind == 3 and len(obstacle_cells):                       # onto an obstacle
            oy, ox = obstacle_cells[int(rng.integers(len(obstacle_cells)))]
            moves[i] = (int(ox), int(oy))
        elif kind == 4 and len(pos) > 1:                              # onto another UAV's cell
            others = [c for j, c in pos.items() if j != i]
            moves[i] = others[int(rng.integers(len(others)))]
        elif kind == 5 and moves:                                     # onto another's target
            taken = list(moves.values())
            moves[i] = taken[int(rng.integers(len(taken)))]
        else:                                                         # a legal candidate
            acts = world.actions(i)
            c = acts[int(rng.integers(len(acts)))]
            moves[i] = np.array(c) if kind == 6 else c                # numpy ints are fine too
    if rng.random() < 0.2:
        moves[10_000] = (0, 0)                                        # a UAV that does not fly
    return moves


def _run(scenario, move_seed: int, steps: int, use_resolver: bool, check: bool = True):
    """Fly ``steps`` steps; with ``check`` assert every property after every step."""
    world = World(scenario)
    rng = np.random.default_rng(move_seed)
    static = np.zeros((scenario.height, scenario.width), dtype=bool)
    for x, y in scenario.static_obstacles:
        static[y, x] = True

    def resolver(w, violations, moves):
        return _proposal(w, rng, sorted({v.uav_id for v in violations}))

    trace = [(world.positions(), world.covered.copy(), world.obstacles.copy())]
    if check:
        _check_state(world, static)
    for _ in range(steps):
        before_pos = world.positions()
        before_cov = world.covered.copy()
        before_hist = list(world.coverage_history)
        before_rejected = dict(world.rejected)
        n_log = len(world.events_log)
        moves = _proposal(world, rng, world.alive_ids())
        expected = world.check_moves(moves)
        result = world.apply(moves, resolver if use_resolver else None)
        trace.append((world.positions(), world.covered.copy(), world.obstacles.copy()))
        if not check:
            continue
        new_log = world.events_log[n_log:]
        assert result.violations == expected
        assert result.executed == world.positions()
        for kind in before_rejected:
            assert world.rejected[kind] - before_rejected[kind] == sum(v.kind == kind for v in expected)
        _check_state(world, static)
        joined = {e["join"] for e in new_log if "join" in e}
        for i, cell in world.positions().items():
            if i in before_pos and i not in joined:
                assert chebyshev(cell, before_pos[i]) <= world.uavs[i].radius, (i, before_pos[i], cell)
        for v in expected:
            event(f"violation: {v.kind}")       # shown by pytest --hypothesis-show-statistics
        if joined:
            event("join")
        lost = before_cov & ~world.covered
        if lost.any():
            event("coverage lost at a failure")
            assert scenario.on_failure == "lose_coverage"
            assert any("fail" in e and e["step"] == world.step for e in new_log), \
                f"step {world.step}: {int(lost.sum())} covered cells lost with no failure"
        assert world.coverage_history[:-1] == before_hist      # the past is never rewritten
    return world, trace


def _check_state(world: World, static: np.ndarray) -> None:
    pos = world.positions()
    cells = list(pos.values())
    assert len(set(cells)) == len(cells), f"two UAVs on one cell: {pos}"
    for i, (x, y) in pos.items():
        assert 0 <= x < world.width and 0 <= y < world.height, (i, x, y)
        assert not world.obstacles[y, x], f"UAV {i} on an obstacle at {(x, y)}"
    assert not (world.covered & static).any(), "a static obstacle counts as covered"
    footprints = np.zeros_like(world.covered)
    for i, c in pos.items():
        footprints |= footprint_mask(c, world.uavs[i].radius, world.width, world.height)
    assert not (footprints & ~world.obstacles & ~world.covered).any(), "a free cell under a UAV is uncovered"
    free = ~world.obstacles
    direct = np.count_nonzero(world.covered & free) / np.count_nonzero(free)
    assert len(world.coverage_history) == world.step + 1
    assert world.coverage_history[-1] == direct
    assert world.coverage() == direct


@SETTINGS
@given(missions())
def test_no_step_breaks_a_rule_and_coverage_is_counted_right(mission):
    _run(*mission)


@SETTINGS
@given(missions())
def test_same_scenario_and_moves_give_the_same_mission(mission):
    scenario, move_seed, steps, use_resolver = mission
    a, trace_a = _run(scenario, move_seed, steps, use_resolver, check=False)
    b, trace_b = _run(scenario, move_seed, steps, use_resolver, check=False)
    assert len(trace_a) == len(trace_b) == steps + 1
    for (pa, ca, oa), (pb, cb, ob) in zip(trace_a, trace_b):
        assert pa == pb
        assert np.array_equal(ca, cb) and np.array_equal(oa, ob)
    assert a.coverage_history == b.coverage_history
    assert a.events_log == b.events_log and a.rejected == b.rejected
    assert {i: u.path for i, u in a.uavs.items()} == {i: u.path for i, u in b.uavs.items()}


@SETTINGS
@given(st.integers(0, 2**31 - 1), st.booleans(), st.booleans())
def test_generator_is_seeded_and_its_scenarios_are_valid(seed, dynamic, events):
    a = random_scenario(seed, static=True, dynamic=dynamic, fail=events, join=events, starts="mixed")
    assert a == random_scenario(seed, static=True, dynamic=dynamic, fail=events, join=events,
                                starts="mixed")
    assert scenario_from_dict(a.to_dict()) == a
    w1, w2 = World(a), World(a)
    assert w1.positions() == w2.positions() and np.array_equal(w1.obstacles, w2.obstacles)
    for u in a.uavs:
        if u.start is not None:
            assert w1.positions()[u.id] == u.start       # a given start is honoured
