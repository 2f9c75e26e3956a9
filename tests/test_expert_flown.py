"""The expert's ``flown`` plan kind (the default): it flies each kind of plan whole from the
snapshot (lanes, regions, nearest, greedy's moves) and keeps the fastest. Where the flight model
is the world (static obstacles, no events) the mission then takes exactly the steps of the best
kind flown alone, never more than greedy; a dynamic world still reaches tau."""
from pathlib import Path

import pytest

from uav_coverage_core.planners.expert import FLOWN_KINDS, ExpertPlanner
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.scenario.loader import scenario_from_dict
from uav_coverage_core.scenario.model import DynamicObstacles, Scenario, UavSpec
from uav_coverage_tools.runner.headless import audit, run_mission

MAPS = Path(__file__).resolve().parents[1] / "maps" / "movingai"


def map_mission(name: str, radii, site=True) -> Scenario:
    d = {"name": name, "seed": 4, "map": {"file": str(MAPS / f"{name}.map")},
         "uavs": [{"id": i, "radius": r} for i, r in enumerate(radii)], "max_steps": 400}
    if site:
        d["launch"] = {"site": [0, 0]}
    return scenario_from_dict(d)


def steps(result) -> int:
    return result.world.steps_to_threshold()


@pytest.mark.parametrize("sc", [
    map_mission("maze-32-32-4", (3, 2, 2, 3, 1, 1, 1, 1)),       # greedy's moves win here
    map_mission("room-32-32-4", (2, 2, 3, 2, 2, 1)),             # regions
    map_mission("random-32-32-20", (3, 1, 1, 3, 2), site=False),  # lanes
], ids=["maze-site", "room-site", "random-scattered"])
def test_flown_flies_the_fastest_kind(sc):
    alone = {k: steps(run_mission(sc, GreedyPlanner() if k == "greedy"
                                  else ExpertPlanner(plan_kind=k))) for k in FLOWN_KINDS}
    expert = ExpertPlanner()
    result = run_mission(sc, expert)
    assert expert.plan_kind == "flown" and expert.last_plan_kind in FLOWN_KINDS
    assert steps(result) == min(alone.values()) == alone[expert.last_plan_kind]
    assert expert.last_flights[expert.last_plan_kind] == (steps(result), 0)
    assert steps(result) <= alone["greedy"]
    assert sum(audit(result).values()) == 0


def test_the_kinds_differ_somewhere():
    """The control: the three maps above do not all favour one kind."""
    chosen = set()
    for sc in (map_mission("maze-32-32-4", (3, 2, 2, 3, 1, 1, 1, 1)),
               map_mission("room-32-32-4", (2, 2, 3, 2, 2, 1))):
        e = ExpertPlanner()
        run_mission(sc, e)
        chosen.add(e.last_plan_kind)
    assert len(chosen) == 2


def test_a_dynamic_world_still_reaches_tau_with_the_flown_plan():
    sc = Scenario(name="flown-dyn", seed=3, width=24, height=20,
                  uavs=(UavSpec(0, 2, (0, 0)), UavSpec(1, 1, (23, 19)), UavSpec(2, 1, None)),
                  max_steps=200, static_obstacles=((5, 5), (5, 6), (12, 10)),
                  dynamic=DynamicObstacles(count=3, move_prob=0.5, appear_rate=0.01, lifetime=6))
    result = run_mission(sc, ExpertPlanner())
    assert result.world.reached and sum(audit(result).values()) == 0
