"""The decision order (``world.order``): ``id`` (the default) or ``waves``, a colouring that keeps
interacting UAVs in different decision waves.

- no two UAVs that interact share a colour, so under the local wave rule no UAV waits for more
  sequential hops than there are colours; a line of 8 UAVs that ``id`` chains into 8 waves
  takes 2;
- the scenario field: validated with one clear line, read back equal, left out when default;
- the order changes who has priority, not the rules: greedy flies the same trajectories in
  waves as strictly chained under it, and about as many steps as under ``id``;
- ``run --decision-order`` overrides the scenario; ``--chaining`` is for ``--ros`` and strict for
  the live teacher.
"""
from __future__ import annotations

import dataclasses
import json
import random

import numpy as np
import pytest

from uav_coverage_core.planners import waves
from uav_coverage_core.planners.base import decide_team
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_tools.runner import headless
from uav_coverage_core.scenario.generator import random_scenario
from uav_coverage_core.scenario.loader import ScenarioError, load_scenario, save_scenario, \
    scenario_from_dict
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.order import colour_order, decision_order, interact_reach
from uav_coverage_core.world.world import World

from cli_helpers import run_cli


def _line(n=8, gap=6, order="waves", side=50):
    return Scenario("line", 3, side, side, tuple(UavSpec(i, 2, (0, i * gap)) for i in range(n)),
                    decision_order=order, max_steps=200)


def _hops(snap, rule="local"):
    return max(waves.wave_index(snap, waves.wait_lists(snap, rule)).values()) + 1


def test_colours_keep_interacting_uavs_apart():
    """Greedy colouring: a UAV's colour is below the number of interacting UAVs before it, so
    under the local rule the waves are at most the largest number of interacting neighbours
    plus one, whatever the ids."""
    rng = random.Random(4)
    for _ in range(150):
        n = rng.randint(1, 12)
        uavs = tuple(UavSpec(uid, rng.randint(1, 3), (rng.randrange(40), rng.randrange(40)))
                     for uid in rng.sample(range(100), n))
        if len({u.start for u in uavs}) < n:
            continue
        world = World(Scenario("r", 0, 40, 40, uavs, decision_order="waves"))
        snap = snapshot_roundtrip(world.snapshot())
        assert sorted(snap.order) == sorted(u.id for u in uavs)
        degree = max(sum(1 for b in uavs if b.id != a.id and max(
            abs(a.start[0] - b.start[0]), abs(a.start[1] - b.start[1]))
            <= interact_reach(a.radius, b.radius)) for a in uavs)
        assert _hops(snap) <= degree + 1, (uavs, snap.order)
        triples = [(u.id, u.start, u.radius) for u in uavs]
        assert colour_order(triples) == list(snap.order)
        assert decision_order("id", triples) == sorted(u.id for u in uavs)
    with pytest.raises(ValueError, match="id, waves"):
        decision_order("random", [])


def test_a_line_of_eight_takes_two_waves_instead_of_eight():
    ordered = World(_line()).decision_order()
    assert ordered == [0, 2, 4, 6, 1, 3, 5, 7]
    by_id = snapshot_roundtrip(World(_line(order="id")).snapshot())
    coloured = snapshot_roundtrip(World(_line()).snapshot())
    assert _hops(by_id) == 8 and _hops(coloured) == 2


def test_waves_under_the_coloured_order_fly_the_strict_mission():
    """Greedy, its own (far-field) rule, on the line and on random missions with obstacles,
    failures and joins: every step's waves decide as the strict chain does, and far fewer
    sequential hops than strict chaining on the line."""
    planner = GreedyPlanner()
    mean_hops = {}
    scenarios = [_line(order="id"), _line()] + [dataclasses.replace(
        random_scenario(300 + s, static=True, dynamic=s == 0, fail=True, join=s != 1),
        decision_order="waves") for s in range(3)]
    for sc in scenarios:
        world, hops = World(sc), []
        while not world.done:
            snap = snapshot_roundtrip(world.snapshot())
            strict = decide_team(planner, snap)
            lists = waves.wait_lists(snap, waves.GREEDY)
            assert waves.decide_team_waves(planner, snap, lists) == strict, sc.name
            if snap.agents:
                hops.append(_hops(snap))     # the local rule (expert, student)
            world.apply({i: d.cell for i, d in strict.items()})
        if sc.name == "line":
            assert world.reached
            mean_hops[sc.decision_order] = np.mean(hops)
    assert mean_hops["waves"] < 0.75 * mean_hops["id"], mean_hops


def test_the_order_costs_about_nothing_in_steps():
    from uav_coverage_core.scenario.table3 import TABLE3
    ratios = []
    for sc in [row.scenario(s) for row in TABLE3 for s in (0, 1)]:
        steps = {o: headless.run_mission(dataclasses.replace(sc, decision_order=o),
                                         GreedyPlanner()).world.steps_to_threshold()
                 for o in ("id", "waves")}
        assert None not in steps.values(), sc.name
        ratios.append(steps["waves"] / steps["id"])
    assert 0.9 < float(np.exp(np.mean(np.log(ratios)))) < 1.1, ratios


def test_the_scenario_field(tmp_path):
    base = {"grid": {"width": 10, "height": 10}, "uavs": [{"id": 0, "radius": 1}]}
    assert scenario_from_dict(base).decision_order == "id"
    assert "decision_order" not in scenario_from_dict(base).to_dict()
    sc = scenario_from_dict({**base, "decision_order": "waves"})
    assert load_scenario(save_scenario(sc, tmp_path / "s.yaml")) == sc
    with pytest.raises(ScenarioError, match=r"decision_order: must be one of id, waves, got"):
        scenario_from_dict({**base, "decision_order": "fastest"})


def test_run_flags(tmp_path):
    sc = tmp_path / "s.yaml"
    save_scenario(_line(n=4, gap=5, order="id", side=20), sc)
    out = tmp_path / "run"
    proc = run_cli("run", "--scenario", str(sc), "--out", str(out), "--quiet",
                   "--decision-order", "waves")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "summary.json").read_text())["decision_order"] == "waves"
    for extra, needle in ((["--chaining", "waves"], "--chaining is for --ros"),
                          (["--ros", "--policy", "llm", "--llm-backend", "expert", "--chaining",
                            "waves"], "needs strict chaining")):
        proc = run_cli("run", "--scenario", str(sc), "--out", str(tmp_path / "x"), *extra)
        assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
