"""The project's vehicle model as a runnable part: its flight physics (maximum speed and
acceleration, wind pushing it off a held point), the ``vehicle_sim`` console script flown by
the bridge core over UDP 127.0.0.1 (10 Hz positions, the speed limit seen in its reports,
its own failsafe when the bridge goes away, bad arguments refused with one line), and
``uav-coverage run --ros --mavlink sim`` starting one per UAV."""
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from mavlink_harness import CELL_M, HEADING, ORIGIN, PathFeed, flown, make_core, run
from ros_helpers import processes_mentioning
from uav_coverage_tools.runner.mavlink_args import free_udp_base
from uav_coverage_tools.runner.ros_mission import pick_domain
from uav_coverage_core.workspace import ros_executable, workspace_env
from uav_mavlink_bridge.vehicle_model import PointMass


def test_body_keeps_its_speed_and_acceleration_limits():
    b = PointMass(speed=5.0, accel=2.5, gain=1.0)
    b.goal = [20.0, 0.0, 0.0]
    dt, t, vs = 0.01, 0.0, [0.0]
    while math.dist(b.pos, b.goal) > 0.05 and t < 30:
        b.step(dt, airborne=True)
        t += dt
        vs.append(math.hypot(*b.vel[:2]))
    assert max(vs) <= 5.0 + 1e-9
    acc = [abs(b2 - a) / dt for a, b2 in zip(vs, vs[1:])]
    assert max(acc) <= 2.5 + 1e-6
    # at least: accelerate to 5 m/s (2 s, 5 m), cruise 10 m (2 s), brake (2 s, 5 m)
    assert 5.5 <= t <= 9.0, t


def test_wind_pushes_it_off_a_held_point_by_wind_over_gain():
    b = PointMass(speed=5.0, accel=2.5, gain=1.0, wind=(0.0, 1.5))
    b.goal = [0.0, 0.0, 10.0]
    b.pos = [0.0, 0.0, 10.0]
    for _ in range(3000):
        b.step(0.01, airborne=True)
    assert abs(b.pos[1] - 1.5) < 0.05 and abs(b.pos[0]) < 1e-6      # east, by 1.5 m
    b.step(0.01, airborne=False)                                       # on the ground: no drift


def _vehicle(port: int, *args: str):
    exe = ros_executable("uav_mavlink_bridge", "vehicle_sim", env=workspace_env())
    grid = f"{ORIGIN[0]},{ORIGIN[1]},{CELL_M},{HEADING}"
    return subprocess.Popen([str(exe), "--port", str(port), "--grid", grid, "--cell", "0,0",
                             *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)


def test_console_vehicle_flies_at_its_speed_and_lands_when_the_bridge_goes():
    port = free_udp_base(1)
    proc = _vehicle(port, "--speed", "5", "--accel", "2.5", "--param", "FS_GCS_ENABLE=5",
                    "--param", "FS_GCS_TIMEOUT=2")
    try:
        core = make_core(SimpleNamespace(port=port, autopilot="ardupilot"),
                         position_rate_hz=0.0, command_timeout_s=0.5)
        path = [(0, 0), (2, 0), (2, 2)]
        seen = []

        def note(c):
            if c.position is not None and (not seen or seen[-1][0] != c.position.t):
                seen.append((c.position.t, c.position.fx, c.position.fy))
        assert run(core, lambda: flown(core, path[-1]), 40, PathFeed(path, period_s=0.5),
                   each=note), core.stats()
        reports = [s for s in seen if s[0] > seen[-1][0] - 5.0]
        rate = (len(reports) - 1) / (reports[-1][0] - reports[0][0])
        assert 8.0 <= rate <= 12.0, rate                              # 10 Hz position reports
        speeds = [CELL_M * math.dist(a[1:], b[1:]) / (b[0] - a[0]) for a, b in zip(seen, seen[1:])
                  if b[0] - a[0] > 0.05]
        assert 3.0 < max(speeds) <= 5.0 * 1.15, max(speeds)         # cruising at its 5 m/s
        core.link.close()                                              # the bridge is gone
        time.sleep(3.0)                                    # its FS_GCS_TIMEOUT (2 s) + slack
    finally:
        proc.send_signal(signal.SIGTERM)
        text, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, text
    assert "failsafe gcs_loss: LAND" in text and "mode LAND" in text, text
    assert text.index("mode GUIDED") < text.index("mode LAND")


@pytest.mark.parametrize("args,needle", [
    (["--port", "0"], "--port 0 is outside 1..65535"),
    (["--port", "14550", "--param", "FS_GCS_ENABLE"], "write NAME=NUMBER"),
    (["--port", "14550", "--cell", "1,1"], "--cell and --grid go together"),
    (["--port", "14550", "--wind", "3"], "--wind '3': write 2 comma-separated numbers"),
    (["--port", "14550", "--drop", "1.5"], "--drop 1.5 must be in 0..1")])
def test_bad_vehicle_arguments_exit_2_with_one_line(args, needle):
    exe = ros_executable("uav_mavlink_bridge", "vehicle_sim", env=workspace_env())
    r = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and needle in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


SCENARIO = """\
name: simloop
seed: 7
grid: {width: 8, height: 6}
threshold: 0.95
max_steps: 40
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [7, 5]}
"""


def _run_sim(tmp_path: Path, *args: str):
    sc = tmp_path / "simloop.yaml"
    sc.write_text(SCENARIO)
    out = tmp_path / "run"
    domain = pick_domain({}, ids=range(225, 230))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    try:
        r = subprocess.run([sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros",
                            "--scenario", str(sc), "--out", str(out), "--quiet", "--policy",
                            "greedy", "--mavlink", "sim", "--mavlink-linger", "1", *args],
                           env=env, capture_output=True, text=True, timeout=150)
    finally:
        domain.release()
    return out, r


def test_run_ros_mavlink_sim_flies_one_vehicle_model_per_uav(tmp_path):
    out, r = _run_sim(tmp_path, "--wait-for-arrival")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "reached tau=0.95" in r.stdout and "0 violations" in r.stdout, r.stdout
    s = json.loads((out / "summary.json").read_text())
    conns = s["ros"]["mavlink"]
    assert sorted(conns) == ["0", "1"]
    p0 = int(conns["0"].rsplit(":", 1)[1])
    assert conns["1"] == f"udpout:127.0.0.1:{p0 + 1}"
    for uid in (0, 1):
        vlog = (out / "logs" / f"vehicle{uid}.log").read_text()
        assert f"on udp 127.0.0.1:{p0 + uid}" in vlog and "mode GUIDED" in vlog, vlog
        blog = (out / "logs" / f"bridge{uid}.log").read_text()
        # the model starts with the firmware's default (FS_GCS_ENABLE 0); the bridge wrote LAND
        assert "failsafe: FS_GCS_ENABLE set to 5" in blog, blog[-2000:]
    assert "did not reach" not in (out / "logs" / "sim.log").read_text()
    assert processes_mentioning(str(out)) == []


def test_run_ros_mavlink_sim_refuses_a_vehicle_without_failsafe(tmp_path):
    out, r = _run_sim(tmp_path, "--wait-for-arrival", "--mavlink-param", "failsafe_set=false")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "exited with status 2" in r.stderr and "mission refused: FS_GCS_ENABLE = 0" in r.stderr
    assert processes_mentioning(str(out)) == []


def test_a_drifting_vehicle_is_seen_off_its_cell_by_the_bridge():
    """Wind stronger than the ideal point mass holds (gain 1/s: 3 m/s settles 3 m downwind,
    past the 2 m arrival tolerance read from WPNAV_RADIUS) and a pilot's push: the bridge's
    position follows the vehicle and 'arrived' drops, so a simulator waiting for arrival sees
    it lag. Lock-step simulated time (``mavlink_harness``): the peer is not started."""
    from mavlink_peer import AutopilotPeer

    peer = AutopilotPeer(0, gain=1.0, accel_mps2=5.0, speed_mps=10.0)
    try:
        core = make_core(peer, lockstep=True, hold_limit_m=0.0)   # seen, not landed (watch off)
        path = [(0, 0), (1, 0)]
        feed = PathFeed(path, period_s=0.3)            # one feed: the same mission throughout
        assert run(core, lambda: flown(core, path[-1]), 30, feed)
        peer.wind = (0.0, 3.0)                                  # 3 m/s toward east
        assert run(core, lambda: not core.arrived, 10, feed)
        run(core, lambda: False, 6.0, feed)   # it settles downwind
        n, e, _ = peer.body.pos
        goal_n, goal_e, _ = peer.body.goal
        assert abs(math.hypot(n - goal_n, e - goal_e) - 3.0) < 0.3      # wind / gain
        p = core.position
        off_m = CELL_M * math.dist((p.fx, p.fy), path[-1])
        assert abs(off_m - 3.0) < 0.4 and not core.arrived
        peer.wind = (0.0, 0.0)
        assert run(core, lambda: core.arrived, 15, feed)   # back on it
        peer.displace(0.0, -4.0)                                # a pilot pushes it 4 m west
        assert run(core, lambda: not core.arrived, 3, feed)
    finally:
        peer.stop()
