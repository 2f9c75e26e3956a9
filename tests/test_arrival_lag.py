"""The simulator waiting for the vehicles (``wait_for_arrival``), real processes on real DDS
(a domain of the test's own, LOCALHOST discovery) and the vehicle model on UDP 127.0.0.1: a
vehicle slowed down misses its arrival timeout, is reported lagging in the status, and after
``arrival_max_timeouts`` timeouts in a row its UAV is failed through the /swarm/fail_uav path
(its bridge then holds); the other UAV flies on. Also the ROS-free bookkeeping."""

from mavlink_harness import ALT, CELL_M, HEADING, ORIGIN
from mavlink_peer import AutopilotPeer
from geodesy_ref import cell_latlon
from ros_helpers import processes_mentioning
from uav_coverage_tools.runner.mavlink_args import free_udp_base
from uav_coverage_tools.runner.ros_mission import RosMission, pick_domain
from uav_coverage_sim.arrival import Arrivals

SCENARIO = """\
name: lag
seed: 3
grid: {width: 8, height: 6}
threshold: 0.95
max_steps: 30
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 1, start: [7, 5]}
"""


def test_timeouts_in_a_row_fail_and_an_arrival_resets():
    a = Arrivals()
    assert a.round_closed([0, 1], [1], 2) == [] and a.lagging() == [1]
    assert a.round_closed([0, 1], [], 2) == [] and a.lagging() == []      # it caught up
    assert a.round_closed([0, 1], [1], 2) == []
    assert a.round_closed([0, 1], [1], 2) == [1]
    assert a.round_closed([0, 1], [0, 1], 0) == []                         # 0: never


def test_a_slowed_vehicle_lags_then_its_uav_is_failed(tmp_path):
    (tmp_path / "lag.yaml").write_text(SCENARIO)
    base = free_udp_base(2)
    homes = [cell_latlon(ORIGIN, CELL_M, HEADING, 0, 0), cell_latlon(ORIGIN, CELL_M, HEADING, 7, 5)]
    peers = [AutopilotPeer(base, seed=1, home=homes[0]).start(),
             AutopilotPeer(base + 1, seed=2, home=homes[1]).start()]
    domain = pick_domain({}, ids=range(220, 225))
    params = {"origin_lat": ORIGIN[0], "origin_lon": ORIGIN[1], "cell_size_m": CELL_M,
              "heading_deg": HEADING, "altitude_m": ALT, "command_timeout_s": 0.3,
              "takeoff_check_alt_m": 0.0}   # straight up: the 2 s timeouts are for the moves
    mission = RosMission(tmp_path / "lag.yaml", tmp_path / "run", policy="greedy",
                         uav_ids=(0, 1), record=False, domain=domain,
                         mavlink=f"udpout:127.0.0.1:{base}", mavlink_params=params,
                         sim_params={"wait_for_arrival": True, "arrival_timeout_s": 2.0,
                                     "arrival_max_timeouts": 2})
    lagging = []
    try:
        mission.start()
        mission.wait_until(lambda st: st["step"] >= 1, 90, "the first step")
        peers[1].speed = 0.3                      # UAV 1's vehicle crawls from now on
        st = mission.wait_done(120, progress=lambda st: lagging.append(
            (st["step"], tuple(st.get("lagging", ())), tuple(st["alive"]))))
    finally:
        mission.stop()
        for p in peers:
            p.stop()
    sim_log = (tmp_path / "run" / "logs" / "sim.log").read_text()
    assert "UAV 1: its vehicle missed 2 arrival timeouts in a row; failing it" in sim_log
    assert "UAV 1 failed at step" in sim_log and 1 not in st["alive"] and 0 in st["alive"]
    assert any(lag == (1,) and 1 in alive for _, lag, alive in lagging), lagging[-10:]
    assert "did not reach" in sim_log
    # its bridge commanded the hold (BRAKE) once the UAV failed
    assert any(c["command"] == 176 and c["params"][1] == 17.0 for c in peers[1].commands)
    assert processes_mentioning(str(tmp_path / "run")) == []
