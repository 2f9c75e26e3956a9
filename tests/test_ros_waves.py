"""Decision waves and plan agreement over ROS, with real nodes in separate processes on real DDS
(a domain of the test's own, LOCALHOST discovery):

- the same scenario flown with ``chaining:=strict`` and ``chaining:=waves`` (greedy, the rule
  with the far-field term) gives the same trajectories, and the waves' states do let UAVs
  skip UAVs ahead of them;
- a student policy node killed mid-mission and restarted makes its lane plan from the state
  it finds: its fingerprint disagrees for a round, the simulator counts it and moves the
  plan epoch, and from then on every intent carries the same fingerprint (0 disagreements),
  tau is reached with 0 violations.
"""
import signal
import time
from pathlib import Path

import pytest

from ros_helpers import bag_messages

from uav_coverage_core.bags.reader import read_mission
from uav_coverage_core.planners.student import default_model_path
from uav_coverage_tools.runner.ros_mission import RosMission
from uav_coverage_tools.runner.ros_summary import summary_from_bag
from uav_coverage_core.scenario.loader import load_scenario

TEST_DOMAINS = range(170, 180)   # lock files keep concurrent runs apart


def scenario_file(folder, side, uavs, max_steps=150, seed=3):
    lines = [f"name: waves-{side}", f"seed: {seed}", f"grid: {{width: {side}, height: {side}}}",
             "threshold: 0.99", f"max_steps: {max_steps}", "obstacles:",
             "  static: [[10, 10], [10, 11], [11, 10]]", "uavs:"]
    lines += [f"  - {{id: {u}, radius: {r}, start: [{x}, {y}]}}"
              for u, (x, y, r) in uavs.items()]
    path = folder / "scenario.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _fly(sc, out, domain, **kw):
    mission = RosMission(sc, out, uav_ids=tuple(kw.pop("uav_ids")), domain=domain, **kw)
    with mission:
        mission.start()
        mission.wait_done(150)
        time.sleep(0.3)
    return mission


def test_waves_fly_the_strict_mission_over_ros(tmp_path, domain):
    uavs = {0: (0, 0, 1), 1: (31, 0, 2), 2: (0, 31, 1), 3: (31, 31, 1), 4: (16, 16, 1)}
    sc = scenario_file(tmp_path, 32, uavs)
    runs = {}
    for chaining in ("strict", "waves"):
        m = _fly(sc, tmp_path / chaining, domain, uav_ids=uavs, policy="greedy",
                 sim_params={"chaining": chaining})
        runs[chaining] = (m, summary_from_bag(m.bag_dir, load_scenario(sc), "greedy"))
    (ms, strict), (mw, waves) = runs["strict"], runs["waves"]
    for s in (strict, waves):
        assert s["reached"] and not s["ros"]["missing"], s["ros"]
        assert all(v == 0 for v in s["violations"].values())
    assert waves["trajectories"] == strict["trajectories"]
    assert waves["steps"] == strict["steps"]
    # strict states carry no lists; in waves, UAVs far apart skip the ones ahead of them
    assert all(len(m.wait_count) == 0 for m in bag_messages(ms.bag_dir, "/swarm/state"))
    states = [m for m in bag_messages(mw.bag_dir, "/swarm/state") if len(m.decision_order)]
    skipped = sum(k - int(c) for m in states for k, c in enumerate(m.wait_count))
    assert skipped > len(states), skipped       # more than one skipped UAV a round on average


@pytest.mark.skipif(not default_model_path().exists(), reason="no shipped student model")
def test_restarted_student_node_agrees_with_the_others_plans(tmp_path, domain):
    uavs = {0: (0, 0, 1), 1: (23, 0, 2), 2: (0, 23, 1), 3: (23, 23, 2)}
    sc = scenario_file(tmp_path, 24, uavs, seed=4)
    mission = RosMission(sc, tmp_path / "run", uav_ids=tuple(uavs), policy="student",
                         deadline_s=1.0, step_period_s=0.2, domain=domain)
    with mission:
        mission.start()
        mission.wait_until(lambda s: s["step"] >= 3, 60, "step 3")
        mission.kill("uav2", signal.SIGKILL)
        seen = mission.wait_until(lambda s: 2 in s["missing"], 15, "UAV 2 reported missing")
        mission.start_policy(2)
        back = mission.wait_until(lambda s: s["step"] > seen["step"] and not s["missing"], 40,
                                  "UAV 2 back in the rounds")
        mission.wait_done(120)
        time.sleep(0.3)
    rec = read_mission(mission.bag_dir)
    s = summary_from_bag(mission.bag_dir, load_scenario(sc), "student")
    assert s["reached"] and all(v == 0 for v in s["violations"].values())
    prints: dict[int, dict[int, int]] = {}
    for msg in bag_messages(mission.bag_dir, "/swarm/intents"):
        if msg.attempt == 0:
            prints.setdefault(int(msg.step), {})[int(msg.uav_id)] = int(msg.plan_fingerprint)
    assert all(f != 0 for per in prints.values() for f in per.values())
    statuses = {m.step: int(m.status.plan_disagreements) for m in rec.steps if m.status}
    before = [t for t in prints if t < seen["step"] - 1]
    assert before and all(len(set(prints[t].values())) == 1 for t in before)
    # the restarted node's first round the simulator hears (a round that began before the
    # new node was discovered leaves UAV 2 out and ignores its intent): its fresh plan
    # disagrees, the simulator counts it
    missing = {m.step: set(m.status.missing) for m in rec.steps if m.status}
    rejoined = min(t for t in prints if t >= seen["step"] and 2 in prints[t]
                   and 2 not in missing.get(t + 1, {2}))
    assert len(set(prints[rejoined].values())) == 2 and statuses[rejoined + 1] == 1
    # one round later every node plans anew from the state's epoch: all agree to the end
    after = [t for t in prints if t > rejoined]
    assert after and all(len(set(prints[t].values())) == 1 for t in after), \
        {t: prints[t] for t in after}
    assert all(statuses[t + 1] == 0 for t in after if t + 1 in statuses)
    assert int(rec.steps[rejoined + 1].states.plan_epoch) == rejoined + 1
    assert back["step"] > seen["step"]


def test_the_coloured_decision_order_flies_the_headless_mission_over_ros(tmp_path, domain):
    """``decision_order: waves`` (``world.order``) is a world rule: over ROS in waves the
    simulator sends the coloured order and the swarm flies the headless trajectories."""
    from uav_coverage_core.planners.greedy import GreedyPlanner
    from uav_coverage_tools.runner.headless import run_mission, summary

    uavs = {i: (0, 4 * i, 1) for i in range(5)}       # a line: by id, one long chain
    sc = scenario_file(tmp_path, 24, uavs)
    sc.write_text(sc.read_text() + "decision_order: waves\n")
    m = _fly(sc, tmp_path / "run", domain, uav_ids=uavs, policy="greedy",
             sim_params={"chaining": "waves"})
    ros = summary_from_bag(m.bag_dir, load_scenario(sc), "greedy")
    head = summary(run_mission(load_scenario(sc), GreedyPlanner()))
    assert ros["reached"] and not ros["ros"]["missing"]
    assert ros["trajectories"] == head["trajectories"] and ros["steps"] == head["steps"]
    orders = [list(s.decision_order) for s in bag_messages(m.bag_dir, "/swarm/state")
              if len(s.decision_order)]
    assert orders[0] == [0, 2, 4, 1, 3]
    assert ros["decision_order"] == "waves"


@pytest.mark.skipif(not default_model_path().exists(), reason="no shipped student model")
def test_a_long_strict_chain_of_students_is_not_cut_short(tmp_path, domain):
    """Ten student nodes on one host in one strict chain (each waits for every UAV before it),
    with a round deadline of 0.5 s and chain waits of 0.25 s, less than the chain takes: each
    wait restarts with every intent it waits for, and no node works ahead on the shared cores
    (``prepare_while_waiting`` off under ``RosMission``), so no UAV decides without the ones
    ahead and the swarm flies the headless mission. Before (waits counted from the state, the
    waiting nodes preparing), the same run had 141 early decisions and took 37 steps, not 43."""
    from uav_coverage_core.planners.student import StudentPlanner
    from uav_coverage_tools.runner.headless import run_mission, summary

    path = Path(__file__).resolve().parents[1] / "scenarios" / "student10_60x60.yaml"
    sc = load_scenario(path)
    m = _fly(path, tmp_path / "run", domain,
             uav_ids=[u.id for u in sc.uavs], policy="student", deadline_s=0.5,
             sim_params={"chaining": "strict"})
    ros = summary_from_bag(m.bag_dir, sc, "student")
    early = [line for log in (tmp_path / "run" / "logs").glob("uav*.log")
             for line in log.read_text().splitlines() if "deciding without them" in line]
    assert not early and not ros["ros"]["missing"], early[:3]
    head = summary(run_mission(sc, StudentPlanner()))
    assert ros["trajectories"] == head["trajectories"] and ros["steps"] == head["steps"]
