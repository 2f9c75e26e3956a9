"""A whole mission over ROS: ``uav-coverage run --ros`` starts the simulator, one policy node
per UAV and the recorder as separate processes on real DDS (a domain of the test's own,
LOCALHOST discovery), and the result is checked from what it wrote: summary.json, the bag read
back from disk, and the same scenario flown headless."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from ros_helpers import processes_mentioning, sigint_as_in_a_terminal
from uav_coverage_core.bags.reader import read_mission
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_core.planners.registry import make_planner
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_mission import pick_domain
from uav_coverage_core.scenario.loader import load_scenario

TEST_DOMAINS = range(200, 215)
NO_VIOLATIONS = {"collision": 0, "obstacle": 0, "outside": 0, "too_far": 0,
                 "swap": 0, "separation": 0}

SCENARIO = """\
name: ros-three
seed: 11
grid: {width: 12, height: 12}
threshold: 0.95
max_steps: 80
obstacles:
  static: [[5, 5], [5, 6], [6, 5], [9, 2]]
  dynamic: {count: 2, move_prob: 0.3, appear_rate: 0.002, lifetime: 5}
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [11, 0]}
  - {id: 2, radius: 2}
"""




def fly_ros(folder, policy: str, *extra: str):
    """``uav-coverage run --ros`` of SCENARIO in ``folder`` with ``policy`` (and ``extra``
    arguments), on a domain of its own: (out folder, completed process, wall time [s], domain
    id)."""
    scenario = folder / "three.yaml"
    scenario.write_text(SCENARIO)
    out = folder / "run"
    domain = pick_domain({}, ids=TEST_DOMAINS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    t0 = time.monotonic()
    try:
        proc = subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros",
                               "--scenario", str(scenario), "--policy", policy, "--out",
                               str(out), "--quiet", *extra], env=env, capture_output=True, text=True,
                              timeout=150)
    finally:
        domain.release()
    return out, proc, time.monotonic() - t0, domain.id


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """The greedy mission, flown once for the module, recording the candidates' values."""
    return fly_ros(tmp_path_factory.mktemp("ros_mission"), "greedy", "--record-values")


def test_three_uav_mission_reaches_tau_with_zero_violations(flown):
    out, proc, _, domain = flown
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "reached tau=0.95" in proc.stdout and "0 violations" in proc.stdout, proc.stdout
    assert f"bag: {out / 'bag'}" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and s["violations"] == NO_VIOLATIONS
    assert s["coverage"][s["steps"]] >= 0.95 > max(s["coverage"][:s["steps"]])
    assert s["lower_bound"] <= s["steps"] == s["steps_run"]
    assert s["ros"]["done"] and s["ros"]["domain_id"] == domain and not s["ros"]["missing"]
    assert s["rejected"] == NO_VIOLATIONS and s["ros"]["state_gaps"] == []
    for name in ("coverage.png", "paths.png", "bag/metadata.yaml", "scenario.yaml",
                 "logs/sim.log", "logs/uav2.log", "logs/recorder.log"):
        assert (out / name).is_file(), name


def test_same_trajectory_as_headless(flown):
    out, proc, _, _ = flown
    assert proc.returncode == 0, proc.stderr
    ros = json.loads((out / "summary.json").read_text())
    head = summary(run_mission(load_scenario(out / "scenario.yaml"), GreedyPlanner()))
    assert ros["trajectories"] == head["trajectories"]
    assert ros["steps"] == head["steps"] and ros["events_log"] == head["events_log"]
    assert ros["final_map"] == head["final_map"]
    assert max(abs(a - b) for a, b in zip(ros["coverage"], head["coverage"])) < 1e-6
    assert len(ros["coverage"]) == len(head["coverage"])


@pytest.mark.parametrize("policy", ["student", "expert"])
def test_plan_keeping_policies_over_ros_fly_the_headless_mission(tmp_path, policy):
    """One policy node per UAV, each keeping its own lane plan (the shipped ONNX student with
    its ``PlanTracker``; the expert): the same mission as one headless planner deciding for
    every UAV."""
    out, proc, _, _ = fly_ros(tmp_path, policy)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    ros = json.loads((out / "summary.json").read_text())
    head = summary(run_mission(load_scenario(out / "scenario.yaml"), make_planner(policy)))
    assert ros["violations"] == NO_VIOLATIONS and ros["rejected"] == NO_VIOLATIONS
    assert ros["trajectories"] == head["trajectories"]
    assert ros["steps"] == head["steps"] and ros["final_map"] == head["final_map"]
    assert processes_mentioning(str(out)) == []
    # values off by default: the chain's intents carry only the cell and the plan's fingerprint
    rec = read_mission(out / "bag")
    assert rec.counts["/swarm/intent_values"] == 0 and not rec.rows
    for m in rec.steps:
        for r in m.intents:
            assert not r.values.cells
    assert all(s.status.plan_disagreements == 0 for s in rec.steps if s.status is not None)


def test_bag_holds_every_step_states_and_intents(flown):
    out, proc, _, _ = flown
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    rec = read_mission(out / "bag")
    steps = [m.step for m in rec.steps]
    assert steps == list(range(s["steps_run"] + 1))
    assert rec.counts["/swarm/state"] == rec.counts["/swarm/status"] == len(steps)
    deciding = rec.steps[:-1]
    assert rec.counts["/swarm/intents"] == sum(len(m.snapshot.order) for m in deciding)
    assert rec.counts["/swarm/intent_values"] == rec.counts["/swarm/intents"]   # --record-values
    for m in deciding:
        assert sorted(r.uav_id for r in m.intents) == sorted(m.snapshot.order), m.step
        for r in m.intents:
            assert r.attempt == 0 and r.source == "greedy"
            assert r.cell in r.values.cells and r.decision_time_ms > 0
            assert set(r.values.cells) == set(m.snapshot.actions(r.uav_id))
    final = rec.steps[-1]
    assert list(final.states.decision_order) == [] and final.status.done
    assert not rec.orphans
    from rosbags.highlevel import AnyReader

    from uav_coverage_core.bags.typestore import mission_typestore
    with AnyReader([out / "bag"], default_typestore=mission_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic in ("/swarm/intents", "/swarm/state")]
        raw = [(c.topic, reader.deserialize(d, c.msgtype)) for c, _, d in reader.messages(conns)]
    # the radio format: chain intents without values, packed states with wait lists
    assert all(len(m.values) == 0 for t, m in raw if t == "/swarm/intents")
    states = [m for t, m in raw if t == "/swarm/state"]
    # packed and deflated: the covered grid inflates to one bit per cell
    from uav_coverage_core.world.msg_codec import inflate
    assert all(m.packed and m.compressed for m in states)
    assert all(len(inflate(m.covered)) == (12 * 12 + 7) // 8 for m in states)
    assert all(len(m.wait_count) == len(m.decision_order) for m in states)
    assert counts["/occupancy"] >= 1 and counts["/coverage"] == len(steps)
    assert counts["/swarm/markers"] >= 1
    assert {"/uav0/rejection", "/uav1/rejection", "/uav2/rejection"} <= set(counts)


def test_no_process_left_behind(flown):
    out, proc, _, _ = flown
    assert proc.returncode == 0, proc.stderr
    assert processes_mentioning(str(out)) == []


def test_ctrl_c_stops_every_node_and_closes_the_bag(tmp_path):
    """SIGINT to the runner mid-mission (what Ctrl-C sends): exit status 130, every node
    stopped, the bag closed with its metadata.yaml."""
    scenario = tmp_path / "long.yaml"
    scenario.write_text("name: long\nseed: 1\ngrid: {width: 60, height: 60}\nthreshold: 0.99\n"
                        "max_steps: 3000\nuavs:\n  - {id: 0, radius: 1, start: [0, 0]}\n")
    out = tmp_path / "run"
    domain = pick_domain({}, ids=TEST_DOMAINS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    try:
        proc = subprocess.Popen([sys.executable, "-m", "uav_coverage_tools.cli.main", "run",
                                 "--ros", "--scenario", str(scenario), "--out", str(out),
                                 "--quiet"], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True,
                                preexec_fn=sigint_as_in_a_terminal)
        end = time.monotonic() + 60
        step = -1
        while step < 5 and time.monotonic() < end and proc.poll() is None:
            try:
                step = json.loads((out / "status.json").read_text())["step"]
            except (OSError, ValueError, KeyError):
                pass
            time.sleep(0.02)
        assert step >= 5 and proc.poll() is None, "the mission did not get going"
        assert len(processes_mentioning(str(out))) >= 3      # sim, policy node, recorder
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=40)
    finally:
        if proc.poll() is None:
            proc.kill()
        domain.release()
    assert proc.returncode == 130 and "interrupted" in err, err
    assert processes_mentioning(str(out)) == []
    assert (out / "bag" / "metadata.yaml").is_file()
    rec = read_mission(out / "bag")
    assert len(rec.steps) >= 5 and not rec.recovered
