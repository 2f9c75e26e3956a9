"""Issue 15, item 8: a join that finds no free cell is a reported event, not a crash, headless
and over ROS (real simulator and policy nodes); the mission does not end while a join is still
to come, even when no UAV is left flying."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_processes import pick_domain
from uav_coverage_core.scenario.loader import scenario_from_dict
from uav_coverage_core.world.world import World

TEST_DOMAINS = range(180, 200)

# appear_rate 1.0: every free cell without a UAV turns into an obstacle at step 1, so the join
# at step 1 finds no free cell (then C(t) is 1: only the UAVs' cells are free, and covered;
# the free area vanished, which is not tau: issue 25, item 7)
FULL = {"name": "full", "seed": 2, "grid": {"width": 6, "height": 5}, "threshold": 0.99,
        "max_steps": 12,
        "obstacles": {"dynamic": {"count": 0, "move_prob": 0.0, "appear_rate": 1.0,
                                  "lifetime": 50}},
        "uavs": [{"id": 0, "radius": 1, "start": [0, 0]}],
        "events": [{"step": 1, "join": {"id": 1, "radius": 1, "start": [5, 4]}}]}

# the only UAV fails at step 2; the join comes at step 6
GAP = {"name": "gap", "seed": 1, "grid": {"width": 12, "height": 10}, "threshold": 0.99,
       "max_steps": 40, "uavs": [{"id": 0, "radius": 1, "start": [0, 0]}],
       "events": [{"step": 2, "fail": 0}, {"step": 6, "join": {"id": 1, "radius": 1}}]}


def test_a_join_without_a_free_cell_is_logged_and_waits():
    world = World(scenario_from_dict(FULL))
    while not world.done:
        world.apply({})
    blocked = [e for e in world.events_log if "join_blocked" in e]
    assert blocked == [{"step": 1, "join_blocked": 1, "reason": blocked[0]["reason"]}]
    assert "no free cell" in blocked[0]["reason"]
    assert 1 not in world.uavs and world.coverage_history[1] == 1.0    # no crash
    assert not world.reached and world.step == 12 and world.vanished_steps[0] == 1


def test_the_headless_summary_reports_it():
    s = summary(run_mission(scenario_from_dict(FULL), GreedyPlanner()))
    assert any(e.get("join_blocked") == 1 for e in s["events_log"])
    assert sum(s["violations"].values()) == 0


def test_the_mission_waits_for_a_join_after_the_last_uav_failed():
    result = run_mission(scenario_from_dict(GAP), GreedyPlanner())
    log = result.world.events_log
    assert {"step": 2, "fail": 0} in log
    assert any(e.get("join") == 1 and e["step"] == 6 for e in log)
    assert result.world.step > 6 and result.world.alive_ids() == [1]
    assert sum(summary(result)["violations"].values()) == 0


def fly_ros(tmp_path, data: dict):
    import yaml

    scenario = tmp_path / f"{data['name']}.yaml"
    scenario.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    domain = pick_domain({}, ids=TEST_DOMAINS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    try:
        proc = subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", "run",
                               "--ros", "--scenario", str(scenario), "--policy", "greedy",
                               "--out", str(out), "--quiet"], env=env, capture_output=True,
                              text=True, timeout=200)
    finally:
        domain.release()
    return out, proc


@pytest.mark.parametrize("data", [FULL, GAP], ids=["no-free-cell", "join-after-last-failure"])
def test_over_ros_the_simulator_flies_on(tmp_path, data):
    out, proc = fly_ros(tmp_path, data)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert sum(s["violations"].values()) == 0 and s["ros"]["done"]
    headless = summary(run_mission(scenario_from_dict(data), GreedyPlanner()))
    assert s["steps_run"] == headless["steps_run"]
    assert s["trajectories"] == headless["trajectories"]
    assert s.get("free_area_vanished") == headless.get("free_area_vanished")
    assert s["reached"] == headless["reached"]
    if data is FULL:
        assert any(e.get("join_blocked") == 1 for e in s["events_log"])
        assert not s["reached"] and s["free_area_vanished"][0] == 1
    else:
        assert any(e.get("join") == 1 for e in s["events_log"])
