"""``uav-coverage run --ros`` with the teacher node and with MAVLink bridges, real processes on
real DDS (a domain of the test's own, LOCALHOST discovery):
* ``--policy llm --llm-backend expert``: ONE teacher node decides for every UAV in the policy
  nodes' place and records its own bag (``teacher_bags/``), read back here with every intent's
  candidate values and reasons; the mission flies as the expert flies it headless;
* ``--policy greedy --mavlink udpout:127.0.0.1:PORT``: one bridge_node per UAV (UAV i on
  PORT + i) against the test autopilots of tests/mavlink_peer.py, which receive a setpoint on
  the centre of every cell of their UAV's path; with ``--wait-for-arrival`` the simulator
  holds every round until both (slow) vehicles have reached their cells.
"""
import json
import math
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest

from geodesy_ref import cell_latlon, distance_m
from mavlink_harness import ALT, CELL_M, HEADING, ORIGIN, dedup, setpoint_cells
from mavlink_peer import AutopilotPeer
from ros_helpers import processes_mentioning
from uav_coverage_core.bags.reader import read_mission
from uav_coverage_core.planners.registry import make_planner
from uav_coverage_tools.runner.headless import run_mission, summary
from uav_coverage_tools.runner.ros_mission import pick_domain
from uav_coverage_core.scenario.loader import load_scenario

TEST_DOMAINS = range(230, 233)   # 232 is the largest id DDS allows; lock files share them
NO_VIOLATIONS = {"collision": 0, "obstacle": 0, "outside": 0, "too_far": 0,
                 "swap": 0, "separation": 0}
SCENARIO = """\
name: {name}
seed: 7
grid: {{width: {w}, height: {h}}}
threshold: 0.95
max_steps: 60
obstacles:
  static: [[4, 3], [4, 4]]
uavs:
  - {{id: 0, radius: 1, start: [0, 0]}}
  - {{id: 1, radius: 1, start: [{x1}, {y1}]}}
"""




def run_cli(tmp_path: Path, name: str, w: int, h: int, *args, timeout_s: float = 90):
    """``uav-coverage run --ros`` on a 2-UAV scenario: (out folder, process, wall [s])."""
    scenario = tmp_path / f"{name}.yaml"
    scenario.write_text(SCENARIO.format(name=name, w=w, h=h, x1=w - 1, y1=h - 1))
    out = tmp_path / "run"
    domain = pick_domain({}, ids=TEST_DOMAINS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    for key in ("GEMINI_API_KEY", "GOOGLE_API_KEY", "OPENAI_API_KEY"):
        env.pop(key, None)
    t0 = time.monotonic()
    try:
        proc = subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros",
                               "--scenario", str(scenario), "--out", str(out), "--quiet", *args],
                              env=env, capture_output=True, text=True, timeout=timeout_s)
    finally:
        domain.release()
    return out, proc, time.monotonic() - t0


def test_ros_llm_expert_runs_one_teacher_node_and_records_its_bag(tmp_path):
    out, proc, _ = run_cli(tmp_path, "teach2", 10, 8, "--policy", "llm",
                              "--llm-backend", "expert")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "reached tau=0.95" in proc.stdout and "0 violations" in proc.stdout, proc.stdout
    assert f"teacher bag: {out / 'teacher_bags'}" in proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["policy"] == "llm" and s["reached"] and s["violations"] == NO_VIOLATIONS
    assert s["rejected"] == NO_VIOLATIONS and not s["ros"]["missing"]
    assert s["coverage"][s["steps"]] >= 0.95 > max(s["coverage"][:s["steps"]])
    # one teacher node, no policy node; the simulator waited for it, not for a timeout
    logs = sorted(p.name for p in (out / "logs").iterdir())
    assert logs == ["recorder.log", "sim.log", "teacher.log"], logs
    sim_log = (out / "logs" / "sim.log").read_text()
    assert "wait_for_publishers:=1" in sim_log and "starting without" not in sim_log
    assert "backend:=expert" in (out / "logs" / "teacher.log").read_text()
    # the teacher's sums in summary.json and on stdout
    t = s["teacher"]
    assert t["decisions"] == t["calls"] == 2 * s["steps_run"] and t["fallbacks"] == 0
    assert t["dollars"] == 0 and t["backend"]["backend"] == "expert"
    assert f"teacher expert (expert): {t['calls']} calls" in proc.stdout

    # the teacher's own bag: every step, one first intent per UAV with every candidate's
    # value and reason
    rec = read_mission(out / "teacher_bags")
    assert not rec.recovered and [m.step for m in rec.steps] == list(range(s["steps_run"] + 1))
    assert rec.final_status.done and rec.final_status.reached
    deciding = [m for m in rec.steps if m.snapshot.order]
    assert len(deciding) == s["steps_run"] and rec.decisions == 2 * s["steps_run"]
    for m in deciding:
        first = [i for i in m.intents if i.attempt == 0]
        assert sorted(i.uav_id for i in first) == [0, 1], m.step
        for i in first:
            v = i.values
            assert i.source == "expert" and i.cell in v.cells
            assert v.cells == tuple(m.snapshot.actions(i.uav_id))
            assert len(v.scores) == len(v.cells) == len(v.reasons)
            assert all(math.isfinite(x) and 0 <= x <= 100 for x in v.scores)
            assert all(r.strip() for r in v.reasons)
    assert json.loads(rec.custom_data["teacher_costs"])["decisions"] == rec.decisions
    (bag,) = [d for d in (out / "teacher_bags").iterdir() if d.is_dir()]
    assert len((bag / "teacher_traces.jsonl").read_text().splitlines()) == rec.decisions

    # the expert teacher over ROS flies exactly as the expert planner headless
    head = summary(run_mission(load_scenario(out / "scenario.yaml"), make_planner("expert")))
    assert s["trajectories"] == head["trajectories"] and s["steps"] == head["steps"]
    assert processes_mentioning(str(out)) == []


def start_peers(n: int, homes=None, **peer_args):
    """``n`` ArduPilot test autopilots on consecutive UDP ports base + uav id (``homes[uid]``:
    UAV uid's home (lat, lon) [deg]; ``peer_args``: more AutopilotPeer settings)."""
    for _ in range(20):
        base = random.randrange(41000, 60000)
        peers = []
        try:
            for uid in range(n):
                if homes is not None:
                    peer_args["home"] = homes[uid]
                peers.append(AutopilotPeer(base + uid, "ardupilot", seed=uid, **peer_args))
        except OSError:
            for p in peers:
                p.sock.close()
            continue
        return base, [p.start() for p in peers]
    raise RuntimeError(f"no {n} free consecutive UDP ports")


def test_ros_mavlink_starts_one_bridge_per_uav_and_every_cell_is_sent(tmp_path):
    base, peers = start_peers(2)
    params = {"origin_lat": ORIGIN[0], "origin_lon": ORIGIN[1], "cell_size_m": CELL_M,
              "heading_deg": HEADING, "altitude_m": ALT, "command_timeout_s": 0.3}
    flags = [x for k, v in params.items() for x in ("--mavlink-param", f"{k}={v}")]
    try:
        out, proc, _ = run_cli(tmp_path, "mav2", 8, 6, "--policy", "greedy", "--mavlink",
                                  f"udpout:127.0.0.1:{base}", *flags, "--mavlink-linger", "8")
    finally:
        for p in peers:
            p.stop()
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 violations" in proc.stdout and "MAVLink bridge(s) stay up 8 s" in proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and s["violations"] == NO_VIOLATIONS
    assert s["ros"]["mavlink"] == {"0": f"udpout:127.0.0.1:{base}",
                                   "1": f"udpout:127.0.0.1:{base + 1}"}
    sim_log = (out / "logs" / "sim.log").read_text()
    # 2 policy nodes + 2 bridges + the recorder subscribe /swarm/state before step 0
    assert "wait_for_subscribers:=5" in sim_log and "starting without" not in sim_log
    for uid, peer in enumerate(peers):
        log = (out / "logs" / f"bridge{uid}.log").read_text()
        assert f"connection:=udpout:127.0.0.1:{base + uid}" in log and "__ns:=/uav" in log
        path = [(x, y) for _, x, y in s["trajectories"][str(uid)]]
        cells, worst = setpoint_cells(peer.setpoints, 8, 6, margin=3)
        # a setpoint on the centre of every cell of the path, in order, none outside the grid
        assert dedup(cells) == dedup(path), (uid, dedup(cells), dedup(path), log[-2000:])
        assert worst < 0.1 and all(0 <= x < 8 and 0 <= y < 6 for x, y in cells)
        # GUIDED while the bridge ran; 2 s after it stopped the vehicle's own GCS failsafe brakes
        assert peer.armed and [m for _, m in peer.modes][:1] == ["GUIDED"]
        assert peer.mode == "GUIDED" or peer.failsafes.events[0][1:] == ("gcs_loss", "BRAKE")
        assert {sp["mode"] for sp in peer.setpoints} == {"GUIDED"}
        last = cell_latlon(ORIGIN, CELL_M, HEADING, *path[-1])
        assert distance_m(tuple(peer.pos[:2]), last) < 1.0      # flown to its last cell
    assert processes_mentioning(str(out)) == []


SLOW_MPS = 8.0       # [m/s] the test vehicles' speed with --wait-for-arrival
TOLERANCE_M = 1.0    # [m] the bridges' arrival_tolerance_m (bridge.yaml's default)


def test_ros_mavlink_wait_for_arrival_holds_every_round_for_the_vehicles(tmp_path):
    w, h = 8, 6
    homes = [cell_latlon(ORIGIN, CELL_M, HEADING, 0, 0),
             cell_latlon(ORIGIN, CELL_M, HEADING, w - 1, h - 1)]   # each on its start cell
    base, peers = start_peers(2, homes=homes, speed_mps=SLOW_MPS)
    params = {"origin_lat": ORIGIN[0], "origin_lon": ORIGIN[1], "cell_size_m": CELL_M,
              "heading_deg": HEADING, "altitude_m": ALT, "command_timeout_s": 0.3,
              "arrival_tolerance_m": TOLERANCE_M}
    flags = [x for k, v in params.items() for x in ("--mavlink-param", f"{k}={v}")]
    try:
        out, proc, _ = run_cli(tmp_path, "slow2", w, h, "--policy", "greedy", "--mavlink",
                                  f"udpout:127.0.0.1:{base}", *flags, "--mavlink-linger", "1",
                                  "--wait-for-arrival")
    finally:
        for p in peers:
            p.stop()
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "reached tau=0.95" in proc.stdout and "0 violations" in proc.stdout, proc.stdout
    s = json.loads((out / "summary.json").read_text())
    assert s["reached"] and s["violations"] == NO_VIOLATIONS and not s["ros"]["missing"]
    sim_log = (out / "logs" / "sim.log").read_text()
    assert "wait_for_arrival:=true" in sim_log and "did not reach" not in sim_log, sim_log[-3000:]
    cells = {int(u): {t: (x, y) for t, x, y in tr} for u, tr in s["trajectories"].items()}
    rec = read_mission(out / "bag")
    statuses = {m.step: m.status for m in rec.steps if m.status is not None}
    n = s["steps_run"]
    assert sorted(statuses) == list(range(n + 1))
    # round k (state k out -> state k+1 out) lasts until both vehicles reached their cells of
    # state k: at least the flight from cell k-1 (k = 0: the climb) less twice the tolerance
    for k in range(n):
        if k == 0:
            need_m = ALT - TOLERANCE_M
        else:
            need_m = max(CELL_M * math.dist(c[k - 1], c[k]) for c in cells.values())
            need_m -= 2 * TOLERANCE_M
        took_s = statuses[k + 1].round_time_ms / 1e3
        assert took_s >= need_m / SLOW_MPS - 0.02, (k, took_s, need_m)
    moved = sum(1 for k in range(1, n) if any(c[k - 1] != c[k] for c in cells.values()))
    assert moved >= n // 2, (moved, n)          # the rounds were held for real flights
    for uid, peer in enumerate(peers):          # and every vehicle is on its last cell
        last = cell_latlon(ORIGIN, CELL_M, HEADING, *cells[uid][n])
        assert distance_m(tuple(peer.pos[:2]), last) < TOLERANCE_M + 0.1
    assert processes_mentioning(str(out)) == []


def test_mavlink_flag_errors_exit_2_before_any_node(tmp_path):
    sc = tmp_path / "one.yaml"
    sc.write_text(SCENARIO.format(name="one", w=6, h=5, x1=5, y1=4))
    cases = [(["--mavlink", "udpout:127.0.0.1:14550"], "--mavlink needs --ros"),
             (["--ros", "--mavlink", "udpout:127.0.0.1:65535"], "outside 1..65535"),
             (["--ros", "--mavlink", "serial0"], "write KIND:HOST:PORT"),
             (["--ros", "--mavlink", "udp:a:1,udp:b:2,udp:c:3"], "3 connections for 2 UAVs"),
             (["--ros", "--mavlink", "udpout:h:1", "--mavlink-param", "uav_id=3"],
              "set per UAV"),
             (["--ros", "--mavlink-linger", "3"], "--mavlink-linger is for --mavlink only"),
             (["--ros", "--wait-for-arrival"], "--wait-for-arrival is for --mavlink only"),
             (["--ros", "--mavlink", "udpout:h:1", "--mavlink-param", "mode=mission",
               "--wait-for-arrival"], "needs the bridges in guided mode")]
    for args, needle in cases:
        out = tmp_path / "x"
        r = subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", "run",
                            "--scenario", str(sc), "--out", str(out), "--quiet", *args],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and needle in r.stderr, (args, r.stderr)
        assert "Traceback" not in r.stderr and not (out / "logs").exists(), args


@pytest.mark.parametrize("backend,n,deadline,budget", [
    ("expert", 3, 1.0, 1.0), ("gemini", 1, 60.0, 54.0), ("openai", 4, 60.0, 13.5)])
def test_teacher_deadlines_fit_every_decision_in_a_round(backend, n, deadline, budget):
    from uav_coverage_tools.runner.ros_mission import teacher_deadlines
    assert teacher_deadlines(backend, n) == (deadline, budget)
    assert n * budget <= deadline or backend == "expert"
