"""A 3-UAV ROS mission flown through three MAVLink bridges, all real processes: the simulator
and one greedy policy node per UAV (runner.ros_mission.RosMission), three bridge_node
processes (command lines from runner.mavlink_args.bridge_commands) and three test autopilots
on UDP 127.0.0.1 (tests/mavlink_peer.py):
* UAV 0: ArduPilot GUIDED; its autopilot goes silent mid-mission -> hold (BRAKE), /uav0/link_lost,
  and the simulator fails the UAV through /swarm/fail_uav;
* UAV 1: PX4 OFFBOARD (its EKF origin away from the grid's origin), flies its whole path;
* UAV 2: ArduPilot mission mode: its whole path uploaded when the mission is over, then flown.
Every setpoint's lat/lon (and every waypoint's) is its cell's centre to 0.1 m, computed
independently (tests/geodesy_ref.py), and inside the geofence. Own ROS domain, LOCALHOST.
"""
import random
import subprocess
import threading
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from geodesy_ref import cell_latlon, distance_m
from mavlink_harness import ALT, CELL_M, HEADING, ORIGIN, dedup, setpoint_cells
from mavlink_peer import AutopilotPeer

import rclpy  # noqa: E402  (a missing rclpy is a broken install: an error, not a skip)
from geometry_msgs.msg import PointStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy,  # noqa: E402
                       qos_profile_sensor_data)
from std_msgs.msg import Bool, Int32  # noqa: E402
from uav_coverage_msgs.msg import AgentStates  # noqa: E402

from uav_coverage_tools.runner.mavlink_args import bridge_commands  # noqa: E402
from uav_coverage_tools.runner.ros_mission import RosMission  # noqa: E402
from uav_coverage_tools.runner.ros_processes import (Domain, NodeProcess,  # noqa: E402
                                                    stop_processes)
from uav_coverage_core.workspace import workspace_env  # noqa: E402

DOMAIN = 221   # away from the 100..200 the runner draws from
SCENARIO = """name: mavlink3
seed: 3
grid: {width: 12, height: 12}
threshold: 0.95
max_steps: 30
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [11, 0]}
  - {id: 2, radius: 1, start: [0, 11]}
"""
COMMON = {"origin_lat": ORIGIN[0], "origin_lon": ORIGIN[1], "cell_size_m": CELL_M,
          "heading_deg": HEADING, "altitude_m": ALT, "heartbeat_timeout_s": 1.5,
          "command_timeout_s": 0.3, "mission_item_timeout_s": 0.3, "geofence_margin_m": 5.0,
          "takeoff_check_alt_m": 0.0}   # straight up: the setpoints counted are the moves
PER_UAV = {0: {"autopilot": "ardupilot"}, 1: {"autopilot": "px4"},
           2: {"autopilot": "ardupilot", "mode": "mission"}}
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def start_peers():
    """Three peers on consecutive ports base + uav id (a free base picked at random)."""
    for _ in range(20):
        base = random.randrange(20000, 40000)
        peers = {}
        try:
            peers[0] = AutopilotPeer(base, "ardupilot", seed=1)
            peers[1] = AutopilotPeer(base + 1, "px4", local_origin=(47.3981, 8.5449), seed=2)
            peers[2] = AutopilotPeer(base + 2, "ardupilot", seed=3)
        except OSError:
            for p in peers.values():
                p.sock.close()
            continue
        return base, {u: p.start() for u, p in peers.items()}
    raise RuntimeError("no three free UDP ports")


class Watcher:
    """The test's own node: the bridges' topics and the simulator's last state."""

    def __init__(self):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=DOMAIN)
        self.node = rclpy.create_node("mavlink_test_watcher", context=self.ctx)
        self.positions = {u: [] for u in PER_UAV}
        self.flags = {(u, f): [] for u in PER_UAV for f in ("arrived", "link_lost")}
        self.steps = {u: [] for u in PER_UAV}
        self.state = None
        for u in PER_UAV:
            self.node.create_subscription(PointStamped, f"/uav{u}/vehicle_state",
                                          lambda m, u=u: self.positions[u].append(m),
                                          qos_profile_sensor_data)
            for f in ("arrived", "link_lost"):
                self.node.create_subscription(Bool, f"/uav{u}/{f}",
                                              lambda m, k=(u, f): self.flags[k].append(m.data),
                                              LATCHED)
            self.node.create_subscription(Int32, f"/uav{u}/arrived_step",
                                          lambda m, u=u: self.steps[u].append(m.data), LATCHED)
        self.node.create_subscription(AgentStates, "/swarm/state", self._on_state,
                                      QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on_state(self, m):
        self.state = m

    def _spin(self):
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:
                break

    def path(self, uid):
        from uav_mavlink_bridge.bridge_node import state_path

        a = next(a for a in self.state.agents if a.id == uid)
        return list(state_path(self.state, a, self.state.width)), bool(a.alive)

    def close(self):
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
        self.thread.join(timeout=2)


def wait(pred, timeout_s, what):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def test_three_uav_ros_mission_through_three_bridges(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(DOMAIN))
    env = workspace_env()
    env.update(ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    scenario = tmp_path / "mavlink3.yaml"
    scenario.write_text(SCENARIO)
    base, peers = start_peers()
    watcher = Watcher()
    bridges, mission = [], None
    t0 = time.monotonic()
    try:
        for uid, extra in PER_UAV.items():
            [(u, argv)] = bridge_commands(f"udpout:127.0.0.1:{base}", [uid], {**COMMON, **extra},
                                          env=env)
            assert f"connection:=udpout:127.0.0.1:{base + uid}" in argv
            bridges.append(NodeProcess(f"bridge{u}", argv, tmp_path / "logs" / f"bridge{u}.log")
                           .start(env))
        # 3 policy nodes + 3 bridges + this watcher subscribe /swarm/state before step 0
        mission = RosMission(scenario, tmp_path / "run", policy="greedy", uav_ids=(0, 1, 2),
                             step_period_s=0.3, record=False, env=env, domain=Domain(DOMAIN),
                             sim_params={"wait_for_subscribers": 7})
        mission.start()
        wait(lambda: len(peers[0].setpoints) >= 4, 40, "UAV 0's first moves")
        peers[0].heartbeats = False                       # UAV 0's autopilot goes silent
        wait(lambda: peers[0].failsafes.events, 8, "UAV 0's own failsafe")
        st = mission.wait_done(60)
        assert 0 not in st["alive"], st                   # the simulator failed UAV 0
        wait(lambda: watcher.state is not None and len(watcher.state.decision_order) == 0, 5,
             "the final state")
        wait(lambda: True in watcher.flags[(1, "arrived")][-1:], 20, "UAV 1 at its last cell")
        wait(lambda: True in watcher.flags[(2, "arrived")][-1:], 30, "UAV 2's mission flown")
        modes = {u: p.mode for u, p in peers.items()}   # (once the bridges stop, their
    finally:
        stop_processes(bridges, grace_s=3.0)
        if mission is not None:
            mission.stop()
        for p in peers.values():
            p.stop()
        watcher.close()
    wall = time.monotonic() - t0
    logs = {b.name: b.tail(40) for b in bridges}
    assert all(b.popen.returncode in (0, -2) for b in bridges), logs

    # UAV 0 (ArduPilot GUIDED): its cells in order until the link was lost, then a hold
    path0, alive0 = watcher.path(0)
    assert not alive0
    cells0, worst0 = setpoint_cells(peers[0].setpoints, 12, 12, margin=3)
    assert all(0 <= x < 12 and 0 <= y < 12 for x, y in cells0)          # inside the fence
    assert dedup(cells0) == dedup(path0)[:len(dedup(cells0))] and len(dedup(cells0)) >= 3
    # after its heartbeat timeout (1.5 s) the bridge sent nothing, not even its heartbeat, so
    # the vehicle's own GCS failsafe (FS_GCS_ENABLE 7: BRAKE, FS_GCS_TIMEOUT 2 s) acted
    t_silent = peers[0].hb_out_t + 1.5 + 0.3          # the timeout, with scheduling slack
    late = [(t, k) for t, k in peers[0].rx_log if t > t_silent]
    assert late == [], late[:5]
    t_fs, which, action = peers[0].failsafes.events[0]
    assert (which, action) == ("gcs_loss", "BRAKE") and peers[0].mode == "BRAKE"
    assert 2.0 <= t_fs - peers[0].heartbeats_in[-1] <= 2.0 + 0.2
    assert all(s["t"] < t_silent for s in peers[0].setpoints)
    assert watcher.flags[(0, "link_lost")][-1] is True

    # UAV 1 (PX4 OFFBOARD): its whole path, each setpoint on a cell centre
    path1, alive1 = watcher.path(1)
    cells1, worst1 = setpoint_cells(peers[1].setpoints, 12, 12, margin=3)
    assert alive1 and dedup(cells1) == dedup(path1)
    assert all(0 <= x < 12 and 0 <= y < 12 for x, y in cells1)
    assert watcher.flags[(1, "link_lost")] == [False]
    steps1 = watcher.steps[1]
    assert steps1[0] == -1 and steps1 == sorted(steps1) and steps1[-1] == watcher.state.step

    # UAV 2 (mission): the uploaded waypoints are its path's cell centres, flown to the end
    path2, _ = watcher.path(2)
    wps = [m for m in peers[2].mission if m.command == M.MAV_CMD_NAV_WAYPOINT and m.seq > 0]
    assert len(wps) == len(dedup(path2))
    for m, cell in zip(wps, dedup(path2)):
        assert distance_m((m.x * 1e-7, m.y * 1e-7), cell_latlon(ORIGIN, CELL_M, HEADING, *cell)) < 0.1
    assert modes[2] == "AUTO" and peers[2].setpoints == []   # vehicles' failsafes act)
    last = watcher.positions[2][-1].point
    assert abs(last.x - path2[-1][0]) < 0.2 and abs(last.y - path2[-1][1]) < 0.2
    assert watcher.positions[2][-1].header.frame_id == "map"
    assert max(worst0, worst1) < 0.1
    print(f"\n3-UAV ROS mission through 3 bridges: {wall:.1f} s wall; setpoints "
          f"{len(peers[0].setpoints)}/{len(peers[1].setpoints)}, worst offset "
          f"{max(worst0, worst1) * 1e3:.1f} mm; UAV 2 mission {len(wps)} waypoints")


@pytest.mark.parametrize("arg,needle", [
    ("autopilot:=px5", "parameter 'autopilot' = 'px5' is not one of ardupilot, px4"),
    ("heartbeat_timeout_s:=0.5", "parameter 'heartbeat_timeout_s' is outside its range"),
    ("connection:=serial0", "parameter 'connection'"),
    ("cell_size_m:=5", "parameter 'cell_size_m' must be a decimal number"),
])
def test_bad_parameter_stops_the_bridge_naming_it(arg, needle):
    from uav_coverage_core.workspace import ros_executable

    env = workspace_env()
    env.update(ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    exe = ros_executable("uav_mavlink_bridge", "bridge_node", env=env)
    r = subprocess.run([str(exe), "--ros-args", "-r", "__ns:=/uav0", "-p", arg], env=env,
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and needle in r.stdout + r.stderr, r.stdout + r.stderr
