"""Onboard coordination over ROS on one host (``coordination:=onboard``): every policy node
applies the rounds on its own world replica; the ground node only observes. The mission is the
headless one, every drone ends on the same state, and killing the ground node mid-mission
changes nothing the drones do."""
import json
import signal
import time

from ros_helpers import bag_messages

from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.scenario.loader import load_scenario
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_mission import RosMission
from uav_coverage_tools.runner.ros_summary import summary_from_bag

TEST_DOMAINS = range(180, 190)


def scenario_file(folder, side=24, n=5, order="waves", max_steps=150):
    lines = [f"name: onboard-{side}", "seed: 5", f"grid: {{width: {side}, height: {side}}}",
             "threshold: 0.99", f"max_steps: {max_steps}", f"decision_order: {order}",
             "obstacles:", "  static: [[10, 10], [10, 11], [11, 10]]", "uavs:"]
    lines += [f"  - {{id: {i}, radius: 1, start: [0, {4 * i}]}}" for i in range(n)]
    path = folder / "scenario.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _drones(mission, wait_s: float = 15.0):
    """Every drone's last status; the mission ends when the most advanced drone is done, so
    wait (up to ``wait_s``) until each has written its final one."""
    end = time.monotonic() + wait_s
    while True:
        out = [json.loads(mission.drone_status_path(u).read_text()) for u in mission.uav_ids]
        if all(d.get("done") for d in out) or time.monotonic() > end:
            return out
        time.sleep(0.2)


def test_onboard_flies_the_headless_mission(tmp_path, domain):
    sc = scenario_file(tmp_path)
    m = RosMission(sc, tmp_path / "run", uav_ids=tuple(range(5)), policy="greedy",
                   domain=domain, coordination="onboard")
    with m:
        m.start()
        m.wait_done(150)
        time.sleep(0.5)
    ros = summary_from_bag(m.bag_dir, load_scenario(sc), "greedy")
    head = summary(run_mission(load_scenario(sc), GreedyPlanner()))
    assert ros["reached"] and ros["steps"] == head["steps"]
    # the drones fly the headless mission (their replicas' paths, audited)
    from uav_coverage_tools.runner.ros_onboard import summary_from_drones
    flown = summary_from_drones(m, load_scenario(sc), "greedy")
    assert flown["trajectories"] == head["trajectories"] and flown["steps"] == head["steps"]
    # the ground observer's bag holds every step of it: when the observer missed an intent
    # (its reader matched a drone's writer late) it took a drone's state and published the
    # steps between, rebuilt from that state's paths
    assert ros["trajectories"] == head["trajectories"]
    drones = _drones(m)
    assert {(d["step"], d["fingerprint"]) for d in drones} == {(drones[0]["step"],
                                                                 drones[0]["fingerprint"])}
    assert all(d["resyncs"] == 0 and d["disagreement_rounds"] == 0 for d in drones)
    status = bag_messages(m.bag_dir, "/swarm/status")
    assert status[-1].coordination == "onboard" and status[-1].resyncs == 0
    # no drone asked for a state (the observer may have: nobody waits for it)
    from uav_coverage_core.topics import GROUND_ID
    assert all(q.from_uav == GROUND_ID for q in bag_messages(m.bag_dir, "/swarm/sync"))


def test_killing_the_ground_changes_nothing_the_drones_do(tmp_path, domain):
    sc = scenario_file(tmp_path)
    head = summary(run_mission(load_scenario(sc), GreedyPlanner()))
    m = RosMission(sc, tmp_path / "run", uav_ids=tuple(range(5)), policy="greedy",
                   domain=domain, coordination="onboard", sim_params={"step_period_s": 0.0})
    with m:
        m.start()
        m.wait_until(lambda s: s["step"] >= 5, 60, "step 5")
        m.kill("sim", signal.SIGKILL)
        m.wait_done(120)
    drones = _drones(m)
    assert all(d["done"] and d["reached"] for d in drones)
    assert {d["steps_to_threshold"] for d in drones} == {head["steps"]}
    assert len({d["fingerprint"] for d in drones}) == 1
    final = {int(u): tuple(c) for u, c in drones[0]["positions"].items()}
    assert final == {int(u): tuple(t[-1][1:]) for u, t in head["trajectories"].items()}


def test_a_restarted_ground_still_records_every_step(tmp_path, domain):
    """The ground observer killed and started again mid-mission: its new replica hears only
    the drones' last intents (their writers keep 8), takes a drone's state, and publishes the
    steps it never applied, rebuilt from that state's paths: the bag holds the whole mission."""
    sc = scenario_file(tmp_path, side=40, max_steps=300)
    m = RosMission(sc, tmp_path / "run", uav_ids=tuple(range(5)), policy="greedy",
                   domain=domain, coordination="onboard", sim_params={"step_period_s": 0.0})
    with m:
        m.start()
        m.wait_until(lambda s: s["step"] >= 3, 60, "step 3")
        m.kill("sim", signal.SIGKILL)
        killed_at = max(d["step"] for d in _drones(m, wait_s=0.0))
        m.start_sim()
        m.wait_done(120)
        time.sleep(1.0)
    log = (m.out_dir / "logs" / "sim.log").read_text()
    ground = json.loads(m.status_path.read_text())
    assert ground["done"] and ground["observer_resyncs"] >= 1, log[-3000:]
    assert ground["observer_rebuilt_steps"] >= 1, log[-3000:]
    ros = summary_from_bag(m.bag_dir, load_scenario(sc), "greedy")
    # every step the drones flew (their replicas' audited paths; on a loaded machine a drone
    # may decide once without a late peer, so this mission need not be the headless one)
    from uav_coverage_tools.runner.ros_onboard import summary_from_drones
    flown = summary_from_drones(m, load_scenario(sc), "greedy")
    assert ros["trajectories"] == flown["trajectories"], (killed_at, log[-3000:])
    assert ros["steps"] == flown["steps"] and len(ros["trajectories"]["0"]) > killed_at + 20
