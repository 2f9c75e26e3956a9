"""Faults over ROS, with real processes and DDS on a domain of the test's own: a policy node
SIGKILLed mid-mission (the rounds keep their deadline, the status names the missing UAV, the
mission goes on, a restarted node rejoins), a failure and a join asked through the
simulator's services, which take effect at the step the answers give, and a UAV added with
no policy node, which the rounds stop waiting for after one warning that says how to start
its node."""
import json
import signal
import subprocess
import sys
import time

from uav_coverage_core.bags.reader import read_mission
from uav_coverage_tools.runner.ros_mission import RosMission
from uav_coverage_tools.runner.ros_summary import summary_from_bag
from uav_coverage_core.scenario.loader import load_scenario

TEST_DOMAINS = range(215, 230)
DEADLINE_S = 1.0
NO_VIOLATIONS = {"collision": 0, "obstacle": 0, "outside": 0, "too_far": 0,
                 "swap": 0, "separation": 0}


def scenario_file(folder, side, uavs, max_steps=120):
    lines = [f"name: faults-{side}", "seed: 5", f"grid: {{width: {side}, height: {side}}}",
             "threshold: 0.99", f"max_steps: {max_steps}", "obstacles:", "  static: [[4, 4]]",
             "uavs:"]
    lines += [f"  - {{id: {u}, radius: 1, start: [{x}, {y}]}}" for u, (x, y) in uavs.items()]
    path = folder / "scenario.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def swarm_ctl_all(mission, *commands, timeout_s=20.0):
    """Run ``python -m uav_coverage_sim.swarm_ctl CMD...`` for each command at once on the
    mission's domain; their JSON answers in order."""
    procs = [subprocess.Popen([sys.executable, "-m", "uav_coverage_sim.swarm_ctl", "--timeout",
                               str(timeout_s), *map(str, cmd)], env=mission.env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for cmd in commands]
    answers = []
    for p in procs:
        out, err = p.communicate(timeout=timeout_s + 20)
        assert out.strip(), err
        answers.append(json.loads(out.strip().splitlines()[-1]))
    return answers


def test_killed_policy_node_is_missing_then_rejoins(tmp_path, domain):
    sc = scenario_file(tmp_path, 16, {0: (0, 0), 1: (15, 0), 2: (0, 15)})
    mission = RosMission(sc, tmp_path / "run", uav_ids=(0, 1, 2), deadline_s=DEADLINE_S,
                         step_period_s=0.15, domain=domain)
    with mission:
        mission.start()
        killed_at = mission.wait_until(lambda s: s["step"] >= 3, 60, "step 3")["step"]
        mission.kill("uav1", signal.SIGKILL)
        t_kill = time.monotonic()
        seen = mission.wait_until(lambda s: 1 in s["missing"], 10, "UAV 1 reported missing")
        assert seen["step"] <= killed_at + 2 and 1 in seen["alive"]
        mission.wait_until(lambda s: s["step"] >= seen["step"] + 2, 10, "two more rounds")
        restarted_at = mission.status()["step"]
        mission.start_policy(1)
        back = mission.wait_until(lambda s: s["step"] > restarted_at and not s["missing"], 30,
                                  "UAV 1 back in the rounds")
        assert time.monotonic() - t_kill < 40
        mission.wait_done(90)
        time.sleep(0.5)
    rec = read_mission(mission.bag_dir)
    by_step = {m.step: m for m in rec.steps}
    missing_rounds = [m.step for m in rec.steps if m.status is not None and 1 in m.status.missing]
    assert missing_rounds and all(killed_at <= t <= back["step"] for t in missing_rounds)
    # the first such round closed at its deadline; later ones may close without waiting
    # once DDS has noticed that nothing listens for UAV 1 any more (sim_node attendance)
    assert by_step[missing_rounds[0]].status.round_time_ms >= DEADLINE_S * 1e3
    for t in missing_rounds:
        assert by_step[t].status.round_time_ms <= DEADLINE_S * 1e3 + 600
        # no intent: it stayed. The one exception is the round it was restarted in: the new
        # node takes the latched state mid-round, waits its chain wait for intents sent before
        # it was up, and its intent comes after the round closed (recorded, not executed)
        late_restart = t - 1 >= restarted_at
        assert late_restart or 1 not in {r.uav_id for r in by_step[t - 1].intents}
        assert by_step[t].snapshot.agent(1).cell == by_step[t - 1].snapshot.agent(1).cell
        assert {0, 2} <= {r.uav_id for r in by_step[t - 1].intents}  # the others flew on
    rounds = [m.status.round_time_ms for m in rec.steps[1:]]
    assert max(rounds) <= DEADLINE_S * 1e3 + 600            # no round stalls past it
    rejoined = [m.step for m in rec.steps if m.step >= back["step"]
                and 1 in {r.uav_id for r in m.intents}]
    assert rejoined, "the restarted node sent no intent"
    path1 = [tuple(p[1:]) for p in summary_from_bag(
        mission.bag_dir, load_scenario(sc), "greedy")["trajectories"]["1"]]
    assert len(set(path1[back["step"]:])) > 1, "UAV 1 did not move after it rejoined"
    s = summary_from_bag(mission.bag_dir, load_scenario(sc), "greedy")
    assert s["violations"] == NO_VIOLATIONS and s["reached"] and s["ros"]["done"]


def test_fail_and_join_through_the_services_take_effect_at_the_reported_step(tmp_path, domain):
    sc = scenario_file(tmp_path, 18, {0: (0, 0), 1: (17, 0), 2: (0, 17)})
    # UAV 5's node runs from the start and idles until its UAV joins; 0.3 s a step leaves
    # time for the four service calls (a process each) before the mission ends
    mission = RosMission(sc, tmp_path / "run", uav_ids=(0, 1, 2, 5), deadline_s=DEADLINE_S,
                         step_period_s=0.3, domain=domain)
    with mission:
        mission.start()
        mission.wait_until(lambda s: s["step"] >= 2, 60, "step 2")
        # two calls at a time (each is a process of its own): a good and a refused one
        fail, busy = swarm_ctl_all(mission, ("fail", 1), ("add", 0, 1))
        assert fail["success"], fail
        assert not busy["success"] and "already flying" in busy["message"], busy
        join, again = swarm_ctl_all(mission, ("add", 5, 2, "--start", 17, 17), ("fail", 1))
        assert join["success"] and (join["x"], join["y"]) == (17, 17), join
        assert not again["success"] and "already failed" in again["message"], again
        mission.wait_done(90)
        time.sleep(0.5)
    assert fail["step"] < join["step"]
    rec = read_mission(mission.bag_dir)
    by_step = {m.step: m for m in rec.steps}
    agents = {t: {int(a.id): a for a in m.states.agents} for t, m in by_step.items()}
    f, j = fail["step"], join["step"]
    assert agents[f - 1][1].alive and not agents[f][1].alive
    assert 1 not in by_step[f].snapshot.order and 1 not in by_step[f].status.alive
    assert all(r.uav_id != 1 for t in by_step if t >= f for r in by_step[t].intents)
    assert 5 not in agents[j - 1]
    a5 = agents[j][5]
    assert a5.alive and (a5.x, a5.y) == (17, 17) and a5.radius == 2
    assert 5 in by_step[j].snapshot.order
    assert any(r.uav_id == 5 and r.attempt == 0 for r in by_step[j].intents)  # decided at once
    # every step's states, and one first intent per deciding UAV
    assert [m.step for m in rec.steps] == list(range(len(rec.steps)))
    for m in rec.steps[:-1]:
        firsts = sorted(r.uav_id for r in m.intents if r.attempt == 0)
        assert firsts == sorted(m.snapshot.order), m.step
    s = summary_from_bag(mission.bag_dir, load_scenario(sc), "greedy")
    assert s["violations"] == NO_VIOLATIONS
    assert {"step": f, "fail": 1} in s["events_log"]
    assert {"step": j, "join": 5, "cell": [17, 17]} in s["events_log"]


# A stand-in for UAV 2's policy node (and for a simulator's rejection to UAV 1), run as a
# process of its own: at step 2 it asks for a cell out of UAV 2's reach, answers the rejection
# by staying; at step 3 it rejects UAV 1's intent itself, to see UAV 1 decide again.
ROGUE = r'''
import json, sys, time
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from uav_coverage_msgs.msg import AgentStates, Intent, MissionStatus, Rejection
rclpy.init()
n = Node("rogue")
q = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
intents = n.create_publisher(Intent, "/swarm/intents", q)
to_uav1 = n.create_publisher(Rejection, "/uav1/rejection", q)
out = {"rejections": [], "uav1_attempts": [], "done": False}
cell = {}
def intent(step, x, y, attempt):
    m = Intent(step=step, uav_id=2, x=x, y=y, attempt=attempt, source="rogue")
    m.header.frame_id = "map"
    intents.publish(m)
def on_state(s):
    if 2 not in s.decision_order:
        return
    a = {int(a.id): a for a in s.agents}[2]
    cell[s.step] = (a.x, a.y)
    if s.step == 2:
        intent(s.step, a.x + 5, a.y, 0)          # farther than radius 1
    else:
        intent(s.step, a.x, a.y, 0)              # stay
def on_rejection(r):
    out["rejections"].append({"step": r.step, "reason": r.reason, "attempt": r.attempt,
                              "blocked": list(r.blocked), "other": r.other_uav_id,
                              "detail": r.detail})
    x, y = cell[r.step]
    intent(r.step, x, y, r.attempt + 1)          # decide again: stay
def on_intent(m):
    if m.uav_id != 1:
        return
    out["uav1_attempts"].append([m.step, m.attempt, m.x, m.y])
    if m.step == 3 and m.attempt == 0:
        r = Rejection(step=3, uav_id=1, x=m.x, y=m.y, reason=Rejection.COLLISION,
                      other_uav_id=2, attempt=0, blocked=[m.y * 10 + m.x], detail="test")
        r.header.frame_id = "map"
        to_uav1.publish(r)
def on_status(s):
    out["done"] = out["done"] or s.done
n.create_subscription(Rejection, "/uav2/rejection", on_rejection, q)
n.create_subscription(Intent, "/swarm/intents", on_intent, q)
n.create_subscription(MissionStatus, "/swarm/status", on_status, q)
end = time.monotonic() + float(sys.argv[1])
# as a policy node does: join (subscribe to the states, which the simulator waits for) once
# the simulator, the recorder, both policy nodes and this one hear this UAV's intents
while intents.get_subscription_count() < 5 and time.monotonic() < end:
    rclpy.spin_once(n, timeout_sec=0.05)
n.create_subscription(AgentStates, "/swarm/state", on_state,
                      QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
while not out["done"] and time.monotonic() < end:
    rclpy.spin_once(n, timeout_sec=0.05)
print(json.dumps(out))
'''


def test_rejections_make_the_uav_decide_again(tmp_path, domain):
    sc = scenario_file(tmp_path, 10, {0: (0, 0), 1: (9, 0), 2: (0, 9)}, max_steps=12)
    # UAV 2 is the rogue's: the simulator waits for its subscription and publisher too
    mission = RosMission(sc, tmp_path / "run", uav_ids=(0, 1), deadline_s=DEADLINE_S,
                         step_period_s=0.4, domain=domain,
                         sim_params={"wait_for_subscribers": 4, "wait_for_publishers": 3})
    with mission:
        mission.start()
        rogue = subprocess.run([sys.executable, "-c", ROGUE, "40"], env=mission.env,
                               capture_output=True, text=True, timeout=80)
        mission.wait_done(60)
        time.sleep(0.5)
    assert rogue.returncode == 0, rogue.stderr
    seen = json.loads(rogue.stdout.strip().splitlines()[-1])
    rec = read_mission(mission.bag_dir)
    by_step = {m.step: m for m in rec.steps}
    # the simulator refused UAV 2's step-2 move, naming the rule and the cells to avoid
    (r,) = [r for r in seen["rejections"] if r["step"] == 2]
    assert r["reason"] == 4 and r["attempt"] == 0 and "farther than its radius" in r["detail"]
    w = 10
    others = {(a.x, a.y) for a in by_step[3].states.agents if a.id != 2}
    assert others <= {(i % w, i // w) for i in r["blocked"]}
    attempts2 = sorted(x.attempt for x in by_step[2].intents if x.uav_id == 2)
    assert attempts2 == [0, 1]
    assert by_step[3].snapshot.agent(2).cell == by_step[2].snapshot.agent(2).cell
    assert list(by_step[3].status.rejected) == [2] and not list(by_step[4].status.rejected)
    # UAV 1's policy node decided again after the rejection, avoiding the blocked cell
    a1 = {(s, a): (x, y) for s, a, x, y in seen["uav1_attempts"]}
    assert (3, 0) in a1 and (3, 1) in a1 and a1[(3, 1)] != a1[(3, 0)]
    s = summary_from_bag(mission.bag_dir, load_scenario(sc), "greedy")
    assert s["violations"] == NO_VIOLATIONS and s["rejected"]["too_far"] == 1


def test_a_uav_added_with_no_policy_node_costs_no_deadline_a_round(tmp_path, domain):
    """``/swarm/add_uav`` of a UAV no node decides for (a launch starts none for it): one
    warning names the command that starts its node, and the rounds do not wait for it (it
    stays where it joined), so a step costs what it cost before the join."""
    sc = scenario_file(tmp_path, 16, {0: (0, 0), 1: (15, 0)}, max_steps=400)
    deadline_s = 2.0
    mission = RosMission(sc, tmp_path / "run", uav_ids=(0, 1), deadline_s=deadline_s,
                         step_period_s=0.1, domain=domain)
    with mission:
        mission.start()
        mission.wait_until(lambda s: s["step"] >= 2, 60, "step 2")
        (join,) = swarm_ctl_all(mission, ("add", 7, 1, "--start", 15, 15))
        assert join["success"], join
        mission.wait_done(90)
        time.sleep(0.5)
    log = (mission.out_dir / "logs" / "sim.log").read_text()
    warnings = [line for line in log.splitlines() if "UAV 7 has no policy node" in line]
    assert len(warnings) == 1, log[-3000:]
    assert ("ros2 run uav_policy_node policy_node --ros-args -r __ns:=/uav7 -p uav_id:=7"
            in warnings[0])
    rec = read_mission(mission.bag_dir)
    after = [m for m in rec.steps if m.step > join["step"] + 1 and m.status is not None]
    assert len(after) >= 3
    for m in after:
        assert 7 in m.status.alive and 7 in m.status.missing
        assert m.status.round_time_ms < deadline_s * 1e3 / 2, m.step   # nobody waited for 7
        a7 = {int(a.id): a for a in m.states.agents}[7]
        assert (a7.x, a7.y) == (15, 15)               # it stays where it joined
    s = summary_from_bag(mission.bag_dir, load_scenario(sc), "greedy")
    assert s["violations"] == NO_VIOLATIONS and s["ros"]["done"]
