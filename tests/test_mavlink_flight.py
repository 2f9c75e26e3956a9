"""The bridge core (ROS-free) flying grid moves on the test autopilot peer over UDP 127.0.0.1:
ArduPilot GUIDED and PX4 OFFBOARD, commands acked and retried, the geofence, a UAV failed in
the simulator. Every setpoint is checked against an independently computed cell centre."""
import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from mavlink_harness import ALT, PathFeed, dedup, flown, make_core, run, setpoint_cells
from mavlink_peer import AutopilotPeer

PATH = [(0, 0), (1, 0), (1, 0), (2, 1), (3, 1), (3, 2), (2, 3)]


@pytest.fixture
def peer(request):
    p = AutopilotPeer(0, **getattr(request, "param", {})).start()
    yield p
    p.stop()


@pytest.mark.parametrize("peer", [dict(autopilot="ardupilot")], indirect=True)
def test_ardupilot_guided_flies_every_cell_in_order(peer):
    core = make_core(peer, takeoff_check_alt_m=0.0)   # straight up (test_takeoff_check.py)
    assert run(core, lambda: flown(core, PATH[-1]), 15, PathFeed(PATH)), core.stats()
    got = [(c["command"], c["result"]) for c in peer.commands]
    assert got == [(M.MAV_CMD_SET_MESSAGE_INTERVAL, 0), (M.MAV_CMD_DO_SET_MODE, 0),
                   (M.MAV_CMD_COMPONENT_ARM_DISARM, 0), (M.MAV_CMD_NAV_TAKEOFF, 0)]
    assert peer.commands[1]["params"][:2] == (1.0, 4.0)           # custom mode GUIDED
    assert peer.commands[3]["params"][3] == ALT                    # take-off altitude (param7)
    takeoff_t = peer.commands[3]["t"]
    sps = peer.setpoints
    assert sps and all(s["kind"] == "SET_POSITION_TARGET_GLOBAL_INT" for s in sps)
    assert all(s["frame"] == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and s["type_mask"] == 3576
               and s["alt"] == ALT and s["mode"] == "GUIDED" and s["t"] > takeoff_t for s in sps)
    cells, worst = setpoint_cells(sps)
    assert dedup(cells) == dedup(PATH)                             # every cell, in order
    assert worst < 0.02
    p = core.position
    assert abs(p.fx - PATH[-1][0]) < 0.05 and abs(p.fy - PATH[-1][1]) < 0.05 and abs(p.alt_m - ALT) < 0.05
    assert core.link.stats.malformed == 0 and core.sp.refused == 0
    assert core.arrived_step == len(PATH) - 1            # the last state's step, reached


@pytest.mark.parametrize("peer", [dict(autopilot="px4", local_origin=(47.3981, 8.5449))],
                         indirect=True)
def test_px4_streams_local_ned_before_and_while_offboard(peer):
    core = make_core(peer, setpoint_rate_hz=4.0, takeoff_check_alt_m=0.0)
    assert run(core, lambda: flown(core, PATH[-1]), 15, PathFeed(PATH)), core.stats()
    modes = [c for c in peer.commands if c["command"] == M.MAV_CMD_DO_SET_MODE]
    assert [(c["params"][1], c["result"]) for c in modes] == [(6.0, 0)]   # OFFBOARD, accepted
    t_offboard = modes[0]["t"]
    sps = peer.setpoints
    assert all(s["kind"] == "SET_POSITION_TARGET_LOCAL_NED" and s["frame"] == M.MAV_FRAME_LOCAL_NED
               and s["type_mask"] == 3576 and s["ned"][2] == -ALT for s in sps)
    before = [s["t"] for s in sps if s["t"] < t_offboard]
    assert len(before) >= 3 and t_offboard - before[0] >= 0.9      # streaming first, >= 1 s
    gaps = [b["t"] - a["t"] for a, b in zip(sps, sps[1:])]
    assert max(gaps) < 0.4, f"stream gap {max(gaps):.3f} s: below 2.5 Hz"
    assert "HOLD" not in [m for _, m in peer.modes]               # never fell out of OFFBOARD
    arm = [c for c in peer.commands if c["command"] == M.MAV_CMD_COMPONENT_ARM_DISARM]
    assert arm and arm[0]["t"] > t_offboard and arm[0]["result"] == 0
    cells, worst = setpoint_cells(sps)      # lat/lon as PX4 maps NED from its own EKF origin
    assert dedup(cells) == dedup(PATH) and worst < 0.02


@pytest.mark.parametrize("peer", [dict(autopilot="ardupilot")], indirect=True)
def test_commands_wait_for_their_ack_and_are_resent(peer):
    peer.ack_drops = {M.MAV_CMD_DO_SET_MODE: 2, M.MAV_CMD_COMPONENT_ARM_DISARM: 1}
    core = make_core(peer)
    path = PATH[:3]
    assert run(core, lambda: flown(core, path[-1]), 15, PathFeed(path)), core.stats()
    conf = {}
    for c in peer.commands:
        conf.setdefault(c["command"], []).append(c["confirmation"])
    assert conf[M.MAV_CMD_DO_SET_MODE] == [0, 1, 2]     # confirmation counts the resends
    assert conf[M.MAV_CMD_COMPONENT_ARM_DISARM] == [0, 1]
    assert conf[M.MAV_CMD_NAV_TAKEOFF] == [0]
    assert core.commands.resends == 3
    first_sp = peer.setpoints[0]["t"]
    assert first_sp > max(c["t"] for c in peer.commands if c["command"] == M.MAV_CMD_NAV_TAKEOFF)


@pytest.mark.parametrize("peer", [dict(autopilot="ardupilot")], indirect=True)
def test_unacked_command_fails_after_bounded_retries(peer):
    peer.ack_drops = {M.MAV_CMD_COMPONENT_ARM_DISARM: 99}
    core = make_core(peer, command_retries=2)
    assert run(core, lambda: core.phase == "error", 10, PathFeed(PATH)), core.phase
    arms = [c for c in peer.commands if c["command"] == M.MAV_CMD_COMPONENT_ARM_DISARM]
    assert len(arms) == 3                                # 1 + 2 retries, then given up
    assert run(core, lambda: False, 0.8, PathFeed(PATH)) is False
    assert len([c for c in peer.commands if c["command"] == M.MAV_CMD_COMPONENT_ARM_DISARM]) == 3
    assert peer.setpoints == [] and ("error", ) == core.events[-1][:1]
    assert "no COMMAND_ACK after 3 attempts" in core.events[-1][1]


@pytest.mark.parametrize("peer", [dict(autopilot="ardupilot")], indirect=True)
def test_geofence_refuses_targets_outside_the_grid(peer):
    bad = [(0, 0), (1, 0), (9, 2), (2, 0), (2, -3), (2, 1)]   # 5x5 grid, margin 5 m = 1 cell
    core = make_core(peer, geofence_margin_m=5.0)
    assert run(core, lambda: flown(core, bad[-1]), 15, PathFeed(bad, 5, 5)), core.stats()
    assert core.sp.refused == 2
    cells, _ = setpoint_cells(peer.setpoints, 5, 5, margin=6)
    assert dedup(cells) == [(0, 0), (1, 0), (2, 0), (2, 1)]
    assert all(0 <= x < 5 and 0 <= y < 5 for x, y in cells)


@pytest.mark.parametrize("peer", [dict(autopilot="ardupilot")], indirect=True)
def test_uav_failed_in_the_simulator_holds(peer):
    core = make_core(peer)
    assert run(core, lambda: flown(core, PATH[2]), 15, PathFeed(PATH[:3]))
    n = len(peer.setpoints)
    dead = PathFeed(PATH, alive=False)
    assert run(core, lambda: any(c["params"][1] == 17.0 for c in peer.commands), 3, dead)
    assert core.phase == "holding" and peer.mode == "BRAKE"
    run(core, lambda: False, 0.6, dead)
    assert len(peer.setpoints) == n                      # no move after the hold
    assert ("hold", "UAV 0 failed in the simulator") in core.events
