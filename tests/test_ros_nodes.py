"""The nodes one by one, as real processes: a subscriber that comes after the simulator's only
map still gets it (RELIABLE + TRANSIENT_LOCAL), and every node refuses to start on a bad
parameter or scenario with an error that names it."""
import json
import subprocess
import sys
import time

from uav_coverage_tools.runner.ros_mission import NodeProcess, RosMission, node_command
from uav_coverage_core.workspace import workspace_env

TEST_DOMAINS = range(230, 233)


def simulator_alone(sc, tmp_path, domain, record: bool) -> RosMission:
    """The simulator (and the recorder) with no policy node: each round ends at 0.1 s."""
    return RosMission(sc, tmp_path / "run", uav_ids=(), deadline_s=0.1, record=record,
                      domain=domain, sim_params={"start_timeout_s": 0.5, "start_settle_s": 0.0})


def test_late_subscriber_gets_the_latched_map(tmp_path, domain):
    sc = tmp_path / "static.yaml"
    sc.write_text("name: latched\nseed: 2\ngrid: {width: 9, height: 7}\nthreshold: 0.99\n"
                  "max_steps: 200\nobstacles:\n  static: [[2, 3], [3, 3], [8, 6]]\n"
                  "uavs:\n  - {id: 0, radius: 1, start: [0, 0]}\n")
    # no policy node: every round ends at its (short) deadline, the UAV stays, the obstacles
    # never change, so /occupancy goes out once, at step 0
    mission = simulator_alone(sc, tmp_path, domain, record=False)
    with mission:
        mission.start()
        mission.wait_until(lambda s: s["step"] >= 5, 60, "step 5")
        t_asked = time.time()
        proc = subprocess.run([sys.executable, "-m", "uav_coverage_sim.swarm_ctl", "--timeout",
                               "15", "map", "/occupancy"], env=mission.env,
                              capture_output=True, text=True, timeout=40)
        cov = subprocess.run([sys.executable, "-m", "uav_coverage_sim.swarm_ctl", "--timeout",
                              "15", "map", "/coverage"], env=mission.env,
                             capture_output=True, text=True, timeout=40)
        assert mission.status()["step"] >= 5
    grid = json.loads(proc.stdout.strip().splitlines()[-1])
    assert proc.returncode == 0 and grid["success"], proc.stdout + proc.stderr
    assert (grid["width"], grid["height"], grid["frame_id"]) == (9, 7, "map")
    assert grid["stamp"] < t_asked - 0.3          # the step-0 map, sent long before we asked
    cells = {(i % 9, i // 9) for i, v in enumerate(grid["data"]) if v == 100}
    assert cells == {(2, 3), (3, 3), (8, 6)} and grid["occupied"] == 3
    c = json.loads(cov.stdout.strip().splitlines()[-1])
    assert c["success"] and sum(1 for v in c["data"] if v == 100) == 4   # (0,0) r=1: 4 cells


def _run(env, pkg, exe, params, tmp_path, name):
    cmd = node_command(pkg, exe, env=env, params=params)
    return NodeProcess(name, cmd, tmp_path / f"{name}.log").start(env)


def test_bad_parameters_and_scenarios_stop_the_nodes_with_a_named_error(tmp_path, domain):
    env = workspace_env()
    env.update(ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    good = tmp_path / "good.yaml"
    good.write_text("name: g\nseed: 1\ngrid: {width: 5, height: 5}\n"
                    "uavs:\n  - {id: 0, radius: 1}\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: b\nseed: 1\ngrid: {width: -5, height: 5}\n"
                   "uavs:\n  - {id: 0, radius: 1}\n")
    cases = {
        "deadline_range": ("uav_coverage_sim", "sim_node",
                           {"scenario": str(good), "intent_deadline_s": 100.0},
                           "intent_deadline_s"),
        "deadline_type": ("uav_coverage_sim", "sim_node",
                          {"scenario": str(good), "intent_deadline_s": 1}, "intent_deadline_s"),
        "retries_range": ("uav_coverage_sim", "sim_node",
                          {"scenario": str(good), "max_retries": -1}, "max_retries"),
        "no_scenario": ("uav_coverage_sim", "sim_node", {}, "scenario"),
        "missing_file": ("uav_coverage_sim", "sim_node",
                         {"scenario": str(tmp_path / "nope.yaml")}, "nope.yaml"),
        "bad_scenario": ("uav_coverage_sim", "sim_node", {"scenario": str(bad)}, "grid"),
        "backend": ("uav_policy_node", "policy_node", {"uav_id": 0, "backend": "nope"}, "backend"),
        "no_uav_id": ("uav_policy_node", "policy_node", {}, "uav_id"),
        "threads": ("uav_policy_node", "policy_node", {"uav_id": 0, "ort_threads": 0},
                    "ort_threads"),
        "no_bag_path": ("uav_coverage_sim", "recorder_node", {}, "bag_path"),
    }
    procs = {k: _run(env, pkg, exe, params, tmp_path, k)
             for k, (pkg, exe, params, _) in cases.items()}
    try:
        for k, p in procs.items():
            rc = p.popen.wait(timeout=60)
            text = p.log.read_text()
            assert rc != 0, f"{k}: started anyway:\n{text}"
            errors = [line for line in text.splitlines() if "[ERROR]" in line]
            assert errors and cases[k][3] in errors[0], f"{k}:\n{text}"
    finally:
        from uav_coverage_tools.runner.ros_mission import stop_processes
        stop_processes(list(procs.values()), grace_s=1.0)


PROBE = """
import json, sys, time
import rclpy
rclpy.init()
node = rclpy.create_node('qos_probe')
topics = json.loads(sys.argv[1])
out, end = {}, time.monotonic() + 20
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.2)
    out = {t: {'pub': sorted({(i.node_name, int(i.qos_profile.durability))
                              for i in node.get_publishers_info_by_topic(t)}),
               'sub': sorted({(i.node_name, int(i.qos_profile.durability))
                              for i in node.get_subscriptions_info_by_topic(t)})}
           for t in topics}
    # until both ends are known by name (discovery may list an endpoint before its node)
    if all(any(n == 'recorder_node' for n, _ in v['sub'])
           and any(n == 'sim_node' for n, _ in v['pub']) for v in out.values()):
        break
print(json.dumps(out))
"""


def test_the_recorder_asks_for_what_each_simulator_topic_offers(tmp_path, domain):
    """One table (``uav_coverage_ros.qos.MISSION_TOPICS``) gives the simulator's publishers
    their profiles and the recorder its subscriptions: over DDS, the recorder's subscription to
    each of the simulator's topics has the durability the simulator offers (a latched state or
    map asked for as volatile is what lost the recorder-restart test its state)."""
    from rclpy.qos import DurabilityPolicy

    sc = tmp_path / "s.yaml"
    sc.write_text("name: qos\nseed: 2\ngrid: {width: 9, height: 7}\nthreshold: 0.99\n"
                  "max_steps: 200\nuavs:\n  - {id: 0, radius: 1, start: [0, 0]}\n")
    topics = ["/swarm/state", "/swarm/status", "/occupancy", "/coverage", "/swarm/markers"]
    mission = simulator_alone(sc, tmp_path, domain, record=True)
    with mission:
        mission.start()
        mission.wait_until(lambda s: s["step"] >= 2, 60, "step 2")
        probe = subprocess.run([sys.executable, "-c", PROBE, json.dumps(topics)],
                               env=mission.env, capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    seen = json.loads(probe.stdout.strip().splitlines()[-1])
    latched = int(DurabilityPolicy.TRANSIENT_LOCAL)
    for topic in topics:
        pub = dict(seen[topic]["pub"])
        sub = dict(seen[topic]["sub"])
        assert "sim_node" in pub and "recorder_node" in sub, (topic, seen[topic])
        assert sub["recorder_node"] == pub["sim_node"], (topic, seen[topic])
    assert {t for t in topics if dict(seen[t]["pub"])["sim_node"] == latched} == {
        "/swarm/state", "/swarm/status", "/occupancy", "/coverage"}
