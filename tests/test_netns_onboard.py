"""Onboard coordination across hosts (``run --ros --hosts netns --coordination onboard``):
every drone in a network namespace of its own applies the rounds on its world replica; the
ground namespace holds only an observer and the recorder. Each fault of issue 23 over the
radio medium: the ground killed mid-mission, one drone partitioned for 10 s on a lossy link,
one drone's node killed and restarted (its new replica disagrees with the swarm's on purpose
and must resync), and the first round on a lossy link in both coordinations. Skips only where
network namespaces cannot be made (not root, no /dev/net/tun)."""
import json

import pytest

from test_netns_swarm import NO_VIOLATIONS, command, manifest, run, scenario
from uav_coverage_core.bags.reader import read_mission
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.scenario.loader import load_scenario
from uav_coverage_tools.hosts.netns import leftovers, namespaces_unavailable
from uav_coverage_tools.runner.headless import run_mission, summary

WHY = namespaces_unavailable()
pytestmark = pytest.mark.skipif(WHY is not None,
                                reason=f"network namespaces cannot be made here: {WHY}")
LOSSY = "delay=35ms,jitter=10ms,loss=8%,rate=1mbit"


def _fly(sc, out, *extra, coordination="onboard", timeout=300):
    p = run(command(sc, out, "--coordination", coordination, *extra), timeout=timeout)
    assert p.returncode == 0, p.stdout + p.stderr
    data = json.loads((out / "summary.json").read_text())
    assert data["violations"] == NO_VIOLATIONS
    assert leftovers(manifest(out)) == []
    return data, p


def _headless(sc):
    return summary(run_mission(load_scenario(sc), GreedyPlanner()))


def test_killing_the_ground_at_step_5_changes_nothing_the_drones_do(tmp_path):
    sc = scenario(tmp_path, side=20, max_steps=150)
    head = _headless(sc)
    data, p = _fly(sc, tmp_path / "run", "--link", "delay=20ms,jitter=5ms",
                   "--fault", "kill-sim@step5")
    onboard = data["ros"]["onboard"]
    assert data["ros"]["hosts"]["sim_killed"]
    assert onboard["agree"] and onboard["steps_to_threshold"] == head["steps"]
    assert all(d["done"] and d["resyncs"] == 0 for d in onboard["drones"].values())
    # the ground may die before it recorded a state: then the summary is the drones' replica
    assert data["reached"] and data["steps"] == head["steps"]


def test_a_drone_cut_off_10_s_holds_rejoins_and_the_rest_fly_on(tmp_path):
    sc = scenario(tmp_path, side=44, max_steps=400, name="netns-long")
    data, p = _fly(sc, tmp_path / "run", "--link", LOSSY,
                   "--fault", "partition:uav1@step3+10s", timeout=400)
    assert data["reached"]
    faults = [(f["fault"], f["host"]) for f in data["ros"]["hosts"]["faults"]]
    assert faults == [("partition", "uav1"), ("heal", "uav1")]
    onboard = data["ros"]["onboard"]
    assert onboard["agree"] and onboard["drones"]["1"]["resyncs"] >= 1
    log = (tmp_path / "run" / "logs" / "uav1.log").read_text()
    # cut off, it flew no blind move: either it closed rounds alone and held its cell, or (a
    # loaded machine: its round still open when the heal came) it waited; either way it then
    # took the swarm's state from a peer (resyncs >= 1 above)
    assert "heard no other UAV; holding the cell" in log or "asking UAV" in log
    rounds = [s.status for s in read_mission(tmp_path / "run" / "bag").steps
              if s.status is not None]
    assert not [s.step for s in rounds if len(s.alive) and set(s.missing) >= set(s.alive)]


def test_a_restarted_drone_disagrees_and_takes_the_swarm_state(tmp_path):
    """uav2's node is killed at step 4 and started again 2 s later: its new replica starts at
    step 0 (a state the swarm left long ago), hears the swarm ahead, asks a peer for its
    state, returns, and every drone ends on one state."""
    sc = scenario(tmp_path, side=30, max_steps=300, name="netns-restart")
    data, p = _fly(sc, tmp_path / "run", "--link", "delay=20ms,jitter=5ms",
                   "--fault", "kill:uav2@step4+2s")
    onboard = data["ros"]["onboard"]
    assert data["reached"] and onboard["agree"]
    assert onboard["drones"]["2"]["resyncs"] >= 1
    log = (tmp_path / "run" / "logs" / "uav2.log").read_text()
    assert "asking UAV" in log and "took UAV" in log


@pytest.mark.parametrize("coordination", ["ground", "onboard"])
def test_the_first_round_on_a_lossy_link_is_the_headless_one(tmp_path, coordination):
    """35 +- 10 ms, 8 % loss, 1 mbit: the first decisions come late (cold nodes, resends);
    the first round waits for them (first_round_deadline_s), so nobody stays in round 1."""
    sc = scenario(tmp_path, max_steps=60)
    head = _headless(sc)
    data, p = _fly(sc, tmp_path / "run", "--link", LOSSY, coordination=coordination)
    first = [s.status for s in read_mission(tmp_path / "run" / "bag").steps
             if s.status is not None and s.status.step == 1]
    if first:
        assert not list(first[0].missing)
    else:   # onboard: the observer's bag may start later on this link; the drones' mission
        assert coordination == "onboard"
        assert data["trajectories"] == head["trajectories"]   # nobody stayed in round 1
    assert data["steps"] == head["steps"]
