"""The swarm across hosts: ``uav-coverage run --ros --hosts netns`` with one network namespace
per drone and one for the ground, real rclpy nodes in separate processes, real Fast DDS with
its default simple discovery over the radio medium (real TAP devices), faults scripted from the
command line. Checked from what the run wrote (summary.json, the bag from disk, the node logs)
and from the machine itself: no namespace, TAP or process of the run is left behind, also when
the medium is killed mid-run or the runner gets SIGINT / SIGTERM. Skips only where network
namespaces cannot be made (not root, no /dev/net/tun), saying why."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ros_helpers import bag_messages, processes_mentioning, sigint_as_in_a_terminal
from uav_coverage_core.bags.reader import read_mission
from uav_coverage_tools.hosts.netns import leftovers, namespaces_unavailable
from uav_coverage_tools.runner.ros_mission import pick_domain

WHY = namespaces_unavailable()
pytestmark = pytest.mark.skipif(WHY is not None,
                                reason=f"network namespaces cannot be made here: {WHY}")
TEST_DOMAINS = range(230, 233)
NO_VIOLATIONS = {"collision": 0, "obstacle": 0, "outside": 0, "too_far": 0,
                 "swap": 0, "separation": 0}


def scenario(folder, side=14, max_steps=120, name="netns-four"):
    c = side - 1
    path = folder / f"{name}.yaml"
    path.write_text(f"name: {name}\nseed: 7\ngrid: {{width: {side}, height: {side}}}\n"
                    f"threshold: 0.99\nmax_steps: {max_steps}\n"
                    "obstacles:\n  static: [[6, 6], [6, 7], [7, 6]]\nuavs:\n"
                    f"  - {{id: 0, radius: 1, start: [0, 0]}}\n"
                    f"  - {{id: 1, radius: 1, start: [{c}, 0]}}\n"
                    f"  - {{id: 2, radius: 1, start: [0, {c}]}}\n"
                    f"  - {{id: 3, radius: 1, start: [{c}, {c}]}}\n")
    return path


def command(sc, out, *extra, hosts=True, policy="greedy"):
    cmd = [sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros", "--scenario",
           str(sc), "--policy", policy, "--out", str(out), "--quiet"]
    return cmd + (["--hosts", "netns"] if hosts else []) + list(extra)


def run(cmd, timeout=150, env=None):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                          env=env or dict(os.environ))


def manifest(out):
    return json.loads((out / "hosts" / "hosts.json").read_text())


def missing_rounds(bag, uav):
    return [s.step for s in read_mission(bag).steps if s.status is not None
            and uav in s.status.missing]


def test_faults_over_lossy_links_reach_tau_with_nothing_left(tmp_path):
    """4 drones, 10 ms, 2 % loss; UAV 1's policy node SIGKILLed at step 3 and started again
    at step 6; UAV 2 cut off the radio for 4 s at step 9 (on a loaded machine a 2 s cut fell
    inside one long round, after UAV 2's intent was in, and hid nothing). tau, 0 violations,
    both faults seen in the rounds, every namespace, TAP and process gone. The shipped student
    flies (it keeps the onboard lane plan, so its intents carry the plan's fingerprint): after
    recovery every drone's plan is the swarm's again."""
    out = tmp_path / "run"
    p = run(command(scenario(tmp_path), out, "--link", "delay=10ms,loss=2%",
                    "--fault", "kill:uav1@step3,restart@step6",
                    "--fault", "partition:uav2@step9+4s", policy="student"), timeout=200)
    assert p.returncode == 0, p.stdout + p.stderr
    data = json.loads((out / "summary.json").read_text())
    assert data["reached"] and data["violations"] == NO_VIOLATIONS
    assert [(f["fault"], f["host"]) for f in data["ros"]["hosts"]["faults"]] == [
        ("kill", "uav1"), ("restart", "uav1"), ("partition", "uav2"), ("heal", "uav2")]
    killed = missing_rounds(out / "bag", 1)
    assert killed and min(killed) >= 3                 # no intent once its node was gone
    cut = missing_rounds(out / "bag", 2)
    assert cut and min(cut) >= 9                      # the partition cut its traffic
    steps = read_mission(out / "bag").steps
    back = [s.step for s in steps if s.step > max(killed + cut) and s.status is not None
            and len(s.status.missing) == 0]
    assert back, "no full round after the faults"      # both decide again afterwards
    # {status step t: intents of round t-1 off the swarm's plan}: a drone back from a fault
    # may disagree in its first round (it planned from what it found; the simulator counts it
    # and moves the plan epoch); from the first full round on, 0
    disagree = data["ros"].get("plan_disagreements", {})
    assert not [t for t in disagree if int(t) > back[0]], disagree
    prints: dict[int, dict[int, int]] = {}                 # step -> {uav: plan fingerprint}
    for msg in bag_messages(out / "bag", "/swarm/intents"):
        if msg.attempt == 0:
            prints.setdefault(int(msg.step), {})[int(msg.uav_id)] = int(msg.plan_fingerprint)
    assert all(f != 0 for per in prints.values() for f in per.values())   # a plan to compare
    after = [t for t in prints if t >= back[0]]
    assert after and all(len(set(prints[t].values())) == 1 for t in after), \
        {t: prints[t] for t in after}
    assert "fault: partition uav2" in p.stderr
    assert data["ros"]["hosts"]["dds_profile"].endswith("fastdds_radio.xml")   # lossy: resend fast
    assert "heartbeatPeriod" in Path(data["ros"]["hosts"]["dds_profile"]).read_text()
    assert leftovers(manifest(out)) == []


def test_no_fault_no_loss_flies_the_loopback_trajectory(tmp_path):
    """The same scenario and seed over namespaces (5 ms +- 2 ms links, no loss, no fault)
    and over loopback (LOCALHOST, a domain of the test's own) fly the same trajectory."""
    sc = scenario(tmp_path, max_steps=60)
    over = run(command(sc, tmp_path / "netns", "--link", "delay=5ms,jitter=2ms"))
    assert over.returncode == 0, over.stdout + over.stderr
    domain = pick_domain({}, ids=TEST_DOMAINS)
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id),
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        loop = run(command(sc, tmp_path / "loop", hosts=False), env=env)
    finally:
        domain.release()
    assert loop.returncode == 0, loop.stdout + loop.stderr
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("netns", "loop"))
    assert a["reached"] and a["violations"] == NO_VIOLATIONS
    assert a["trajectories"] == b["trajectories"] and a["steps"] == b["steps"]
    assert not a["ros"]["missing"]
    assert a["ros"]["hosts"]["namespaces"]["uav3"].endswith("-uav3")
    profile = Path(a["ros"]["hosts"]["dds_profile"]).read_text()   # no loss: participants
    assert "<leaseAnnouncement>" in profile and "heartbeatPeriod" not in profile   # announce less
    assert leftovers(manifest(tmp_path / "netns")) == []


def _start(tmp_path, *extra):
    """A long mission started in the background; (process, out) once it flies step 2."""
    out = tmp_path / "run"
    proc = subprocess.Popen(command(scenario(tmp_path, side=30, max_steps=400), out,
                                    "--link", "delay=20ms", *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=sigint_as_in_a_terminal)
    end = time.monotonic() + 90
    while time.monotonic() < end:
        try:
            if json.loads((out / "status.json").read_text())["step"] >= 2:
                return proc, out
        except (OSError, ValueError, KeyError):
            pass
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.1)
    proc.kill()
    pytest.fail("the mission did not reach step 2 in 90 s")


def test_a_crash_of_the_medium_stops_the_run_and_removes_everything(tmp_path):
    proc, out = _start(tmp_path)
    m = manifest(out)
    assert m["medium_pid"] and len(m["namespaces"]) == 5
    os.kill(m["medium_pid"], signal.SIGKILL)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "radio medium exited" in err
    assert leftovers(m) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_of_the_runner_removes_everything(tmp_path, sig):
    proc, out = _start(tmp_path)
    m = manifest(out)
    proc.send_signal(sig)
    proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert leftovers(m) == []


def test_killing_the_simulator_ends_the_run_with_a_clear_line_from_every_drone(tmp_path):
    """kill-sim: each policy node logs that no state came and waits; the run ends on its own
    (no hang), with the mission as far as it got and nothing left behind."""
    out = tmp_path / "run"
    t0 = time.monotonic()
    # paced: on a quick machine the whole mission flew before the runner saw step 4
    p = run(command(scenario(tmp_path), out, "--fault", "kill-sim@step4", "--step-period",
                    "0.2"), timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert time.monotonic() - t0 < 100
    data = json.loads((out / "summary.json").read_text())
    assert not data["reached"] and data["ros"]["hosts"]["sim_killed"]
    assert data["violations"] == NO_VIOLATIONS and data["steps_run"] >= 4
    for u in range(4):
        log = (out / "logs" / f"uav{u}.log").read_text()
        assert "no /swarm/state for" in log, log[-2000:]
    assert leftovers(manifest(out)) == []


def test_a_discovery_server_on_the_ground_flies_the_headless_mission(tmp_path):
    """``--discovery-server``: a Fast DDS discovery server in the ground namespace and every
    node its client (no simple discovery over the radio: a node that cannot reach the server
    finds no peer, and the mission would not start). The mission is the headless one, the
    recorder (a super client) has every intent, and the server is gone at the end."""
    from uav_coverage_core.planners.greedy import GreedyPlanner
    from uav_coverage_tools.runner.headless import run_mission, summary
    from uav_coverage_core.scenario.loader import load_scenario

    sc = scenario(tmp_path, max_steps=60)
    out = tmp_path / "ds"
    p = run(command(sc, out, "--link", "delay=5ms", "--discovery-server"))
    assert p.returncode == 0, p.stdout + p.stderr
    data = json.loads((out / "summary.json").read_text())
    alone = summary(run_mission(load_scenario(sc), GreedyPlanner()))
    assert data["reached"] and data["violations"] == NO_VIOLATIONS and not data["ros"]["missing"]
    assert data["trajectories"] == alone["trajectories"] and data["steps"] == alone["steps"]
    assert data["ros"]["hosts"]["discovery_server"] is True
    assert (out / "logs" / "discovery_server.log").is_file()
    steps = [s for s in read_mission(out / "bag").steps if s.snapshot.agents]
    assert all(sorted(i.uav_id for i in s.intents if i.attempt == 0) == [0, 1, 2, 3]
               for s in steps[:data["steps"]]), "the recorder missed intents"
    assert leftovers(manifest(out)) == []
    assert processes_mentioning(str(out)) == []
