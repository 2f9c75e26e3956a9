"""The world follows the vehicles (``follow_vehicles``, ``world.flown``), real processes on
real DDS (a domain of the test's own, LOCALHOST discovery): the simulator node, one MAVLink
bridge per UAV, and the project's vehicle model (``AutopilotPeer``, in this process, on UDP
127.0.0.1). One mission of three UAVs: UAV 1's vehicle is slowed down (it lags, is not
credited, stays at the last cell it reached, then is failed), a strong wind blows UAV 2's
vehicle 6 m off its cell (the state follows it), and at every recorded state every covered
cell lies in the footprint of a cell that some vehicle had reported itself in by then."""
import json
import math
import time

import numpy as np
import pytest

from geodesy_ref import cell_latlon, nearest_cell
from mavlink_harness import ALT, CELL_M, ORIGIN
from mavlink_peer import AutopilotPeer
from ros_helpers import processes_mentioning
from uav_coverage_core.bags.reader import read_mission
from uav_coverage_tools.runner.mavlink_args import free_udp_base
from uav_coverage_tools.runner.ros_mission import RosMission, pick_domain
from uav_coverage_tools.runner.ros_summary import add_flight, summary_from_bag
from uav_coverage_core.scenario.loader import load_scenario
from uav_coverage_core.world.grid import footprint_slices

HEADING = 90.0      # x east, y north
W, H = 12, 6
STARTS = {0: (0, 0), 1: (11, 5), 2: (5, 3)}
SCENARIO = f"""\
name: follow
seed: 4
grid: {{width: {W}, height: {H}}}
threshold: 0.95
max_steps: 45
uavs:
""" + "".join(f"  - {{id: {u}, radius: 1, start: [{x}, {y}]}}\n" for u, (x, y) in STARTS.items())


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("follow")
    (tmp / "follow.yaml").write_text(SCENARIO)
    base = free_udp_base(3)
    home = {u: cell_latlon(ORIGIN, CELL_M, HEADING, *c) for u, c in STARTS.items()}
    peers = {0: AutopilotPeer(base, seed=1, home=home[0]),
             1: AutopilotPeer(base + 1, seed=2, home=home[1]),
             2: AutopilotPeer(base + 2, seed=3, home=home[2], gain=2.0, accel_mps2=20.0,
                              speed_mps=20.0)}
    for p in peers.values():
        p.start()
    params = {"origin_lat": ORIGIN[0], "origin_lon": ORIGIN[1], "cell_size_m": CELL_M,
              "heading_deg": HEADING, "altitude_m": ALT, "command_timeout_s": 0.3,
              "hold_limit_m": 0.0}     # UAV 2 is blown off to be followed, not landed
    mission = RosMission(tmp / "follow.yaml", tmp / "run", policy="greedy", uav_ids=(0, 1, 2),
                         domain=pick_domain({}, ids=range(226, 232)),
                         mavlink=f"udpout:127.0.0.1:{base}", mavlink_params=params,
                         sim_params={"wait_for_arrival": True, "arrival_timeout_s": 4.0,
                                     "arrival_max_timeouts": 4})
    seen = []
    clock = time.time() - time.monotonic()          # wall - monotonic [s], this machine
    try:
        mission.start()
        mission.wait_until(lambda st: st["step"] >= 2, 120, "step 2")
        peers[1].speed = 0.3                          # UAV 1's vehicle crawls from now on
        e = peers[2].body.pos[1]                      # [m] east of its home
        toward = 1.0 if (STARTS[2][0] + e / CELL_M) < W / 2 else -1.0
        peers[2].wind = (0.0, 12.0 * toward)          # 6 m downwind (wind / gain): 1.2 cells
        mission.wait_until(lambda st: 2 in st.get("drifted", ()), 60, "UAV 2 seen drifting",
                           progress=seen.append)
        peers[2].wind = (0.0, 0.0)
        done = mission.wait_done(180, progress=seen.append)
        time.sleep(0.5)
    finally:
        mission.stop()
        for p in peers.values():
            p.stop()
    sc = load_scenario(tmp / "follow.yaml")
    data = summary_from_bag(mission.bag_dir, sc, "greedy")
    tracks = add_flight(data, mission.flight_path)
    return {"tmp": tmp, "mission": mission, "peers": peers, "done": done, "seen": seen,
            "data": data, "tracks": tracks, "clock": clock, "scenario": sc,
            "flight": json.loads(mission.flight_path.read_text()),
            "sim_log": (tmp / "run" / "logs" / "sim.log").read_text()}


def test_a_slowed_vehicle_is_not_credited_kept_back_then_failed(flight):
    log, data, f = flight["sim_log"], flight["data"], flight["flight"]
    assert "UAV 1: its vehicle missed 4 arrival timeouts in a row; failing it" in log
    assert 1 not in flight["done"]["alive"] and 0 in flight["done"]["alive"]
    lags = [e for e in f["lag_events"] if e["uav"] == 1]
    assert lags and any(e["kept"] != e["commanded"] for e in lags), lags
    flown = {t: (x, y) for t, x, y in data["trajectories"]["1"]}
    commanded = {t: (x, y) for t, x, y in data["commanded_trajectories"]["1"]}
    for e in lags:      # the world's cell of that step is the one kept, not the one commanded
        if e["step"] in flown and e["step"] + 1 in flown:
            assert flown[e["step"]] == tuple(e["kept"]), (e, flown)
            assert commanded[e["step"]] == tuple(e["commanded"])
    assert f["arrival_timeouts"] >= 4 and f["rounds_waited"] >= 4
    assert sum(data["violations"].values()) == 0, data["violations"]
    assert processes_mentioning(str(flight["tmp"] / "run")) == []


def test_a_drifting_vehicle_is_followed_by_the_state(flight):
    f, data = flight["flight"], flight["data"]
    drifts = [e for e in f["drift_events"] if e["uav"] == 2 and e["followed"]]
    assert drifts, f["drift_events"]
    e = drifts[0]
    assert e["vehicle_cell"] != e["cell"], e
    flown = {t: (x, y) for t, x, y in data["trajectories"]["2"]}
    assert flown[e["step"]] == tuple(e["vehicle_cell"])
    assert "the vehicle of UAV 2 left its cell" in flight["sim_log"]
    # a fast vehicle sitting on its cell is not taken for drifting (a report from before it
    # arrived says nothing of a drift)
    assert not [d for d in f["drift_events"] if d["uav"] == 0], f["drift_events"]
    assert data["flight"]["max_position_error_m"] >= 4.0       # 6 m off, at a round's close
    assert data["flight"]["flight_time_s"] > 0 and "2" in flight["tracks"]


def test_credited_cells_lie_around_cells_the_vehicles_reached(flight):
    """Every recorded state: covered cells inside footprints (radius 1) of cells some vehicle
    had reported itself in before the state went out (from the vehicles' own reports)."""
    centres = {(x, y): cell_latlon(ORIGIN, CELL_M, HEADING, x, y) for x in range(W) for y in range(H)}
    reports = sorted((t + flight["clock"], nearest_cell(centres, (lat, lon))[0])
                     for p in flight["peers"].values() for t, lat, lon, _ in p.track[::2])
    record = read_mission(flight["mission"].bag_dir)
    reach = np.zeros((H, W), dtype=bool)
    k = 0
    checked = 0
    for step in record.steps:
        st = step.states.header.stamp
        stamp = st.sec + st.nanosec * 1e-9
        while k < len(reports) and reports[k][0] <= stamp:
            reach[footprint_slices(reports[k][1], 1, W, H)] = True
            k += 1
        covered = step.snapshot.covered
        assert not (covered & ~reach).any(), (step.step, np.argwhere(covered & ~reach))
        checked += int(covered.any())
    assert checked >= 5
    assert record.steps[0].snapshot.covered.sum() == 0          # no start credited up front
    assert flight["flight"]["credited_unreached"] == 0
    assert math.isclose(flight["data"]["coverage"][-1], record.steps[-1].snapshot.covered.sum()
                        / (W * H), abs_tol=1e-6)
