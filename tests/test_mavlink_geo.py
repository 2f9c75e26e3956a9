"""ROS-free checks of the MAVLink bridge's geodesy, geofence, setpoints, mission items,
settings and the runner's per-UAV bridge command lines.

The grid -> lat/lon mapping is checked against numbers worked out by hand (WGS-84 metres per
degree at the equator) and against an independent computation (tests/geodesy_ref.py:
Vincenty's direct geodesic, the grid rotation as a complex product) to 0.1 m.
"""
import math
import random

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from geodesy_ref import cell_latlon, cell_offset, distance_m
from mavlink_peer import sphere_destination
from uav_coverage_tools.runner.mavlink_args import MavlinkArgsError, bridge_commands, connections
from uav_mavlink_bridge.config import BridgeConfig, ConfigError
from uav_mavlink_bridge.geo import Geofence, GridFrame, metres_per_degree
from uav_mavlink_bridge.link import ConnectionStringError, parse_connection
from uav_mavlink_bridge.mission import path_items
from uav_mavlink_bridge.setpoints import POSITION_ONLY, SetpointBuilder

# By hand: a degree of longitude on the equator is 2 pi a / 360; of latitude, pi a (1 - e^2) / 180.
A, E2 = 6378137.0, (1 / 298.257223563) * (2 - 1 / 298.257223563)
LON_DEG_EQUATOR = 2 * math.pi * A / 360          # 111319.4908 m
LAT_DEG_EQUATOR = math.pi * A * (1 - E2) / 180   # 110574.2758 m


def test_metres_per_degree_hand_values():
    lat_m, lon_m = metres_per_degree(0.0)
    assert lat_m == pytest.approx(110574.276, abs=1e-3)
    assert lat_m == pytest.approx(LAT_DEG_EQUATOR, abs=1e-6)
    assert lon_m == pytest.approx(111319.4908, abs=1e-3)
    lat45, lon45 = metres_per_degree(45.0)
    # the classic series 111132.954 - 559.822 cos 2phi + 1.175 cos 4phi at 45 deg
    assert lat45 == pytest.approx(111132.954 - 1.175, abs=0.01)
    # N(45) = a / sqrt(1 - e^2 / 2) = 6388838.29 m; times cos 45 deg times pi / 180
    assert lon45 == pytest.approx(78846.835, abs=0.01)


def test_cell_centre_hand_computed_on_the_equator():
    g = GridFrame(0.0, 0.0, 10.0, heading_deg=90.0)   # x east, y north
    lat, lon = g.cell_to_geodetic(100, 0)               # 1000 m east
    assert lat == pytest.approx(0.0, abs=1e-9)
    assert lon * LON_DEG_EQUATOR == pytest.approx(1000.0, abs=0.01)
    lat, lon = g.cell_to_geodetic(0, 100)               # 1000 m north
    assert lon == pytest.approx(0.0, abs=1e-12)
    assert lat * LAT_DEG_EQUATOR == pytest.approx(1000.0, abs=0.01)


@pytest.mark.parametrize("heading,cell,east_north", [
    (90.0, (1, 0), (10.0, 0.0)), (90.0, (0, 1), (0.0, 10.0)),     # ENU grid
    (0.0, (1, 0), (0.0, 10.0)), (0.0, (0, 1), (-10.0, 0.0)),      # x north, y west
    (30.0, (1, 0), (5.0, 10 * math.sqrt(3) / 2)),                  # x 30 deg east of north
    (180.0, (2, 1), (10.0, -20.0)),
])
def test_grid_rotation_by_hand(heading, cell, east_north):
    g = GridFrame(10.0, 20.0, 10.0, heading)
    assert g.grid_to_local(*cell) == pytest.approx(east_north, abs=1e-9)
    assert g.local_to_grid(*east_north) == pytest.approx(cell, abs=1e-12)


def test_cell_centres_match_vincenty_within_0_1_m_and_round_trip():
    rng = random.Random(7)
    worst = 0.0
    for _ in range(300):
        origin = (rng.uniform(-70, 70), rng.uniform(-180, 180))
        size, heading = rng.uniform(1, 20), rng.uniform(-180, 360)
        g = GridFrame(*origin, size, heading)
        x, y = rng.randrange(-10, 100), rng.randrange(-10, 100)       # up to ~2.8 km away
        ours = g.cell_to_geodetic(x, y)
        worst = max(worst, distance_m(ours, cell_latlon(origin, size, heading, x, y)))
        assert g.geodetic_to_grid(*ours) == pytest.approx((x, y), abs=1e-7)   # < 2 um
        e, n = cell_offset(size, heading, x, y)
        assert g.geodetic_to_local(*g.local_to_geodetic(e, n)) == pytest.approx((e, n), abs=1e-6)
    assert worst < 0.1
    assert worst < 0.005   # measured: about 1e-4 m at 2.8 km (the plane vs the geodesic)


def test_px4_ned_targets_land_on_the_cell_centre():
    """The NED a PX4 gets, turned back to lat/lon the way PX4 does (the test peer's own great-
    circle formulas on PX4's sphere), from an EKF origin away from the grid's origin."""
    g = GridFrame(47.397742, 8.545594, 5.0, 30.0)
    ekf = (47.3981, 8.5449)
    for cell in [(0, 0), (7, 3), (29, 29), (-2, 15)]:
        n, e, d = g.cell_to_ned(*cell, 12.5, ekf)
        assert d == -12.5
        px4_latlon = sphere_destination(ekf, n, e)
        assert distance_m(px4_latlon, cell_latlon((47.397742, 8.545594), 5.0, 30.0, *cell)) < 0.01
        assert g.ned_to_grid(n, e, ekf) == pytest.approx(cell, abs=1e-7)


def test_geofence_box_margin_and_clamp():
    f = Geofence(10, 4, cell_size_m=5.0, margin_m=2.5)
    assert f.bounds == (-1.0, 10.0, -1.0, 4.0)
    assert f.contains(0, 0) and f.contains(9, 3) and f.contains(-1.0, 4.0)
    assert not f.contains(10.01, 2) and not f.contains(3, -1.2)
    assert not f.contains(math.nan, 1) and not f.contains(1, math.inf)
    assert f.clamp(12, -7) == (10.0, -1.0) and f.clamp(3, 2) == (3, 2)
    with pytest.raises(ValueError, match="geofence_margin_m"):
        Geofence(3, 3, 1.0, -1.0)


def test_setpoints_inside_fence_only_and_position_type_mask():
    g = GridFrame(-33.8688, 151.2093, 4.0, 75.0)
    sp = SetpointBuilder(g, "ardupilot", 15.0, margin_m=4.0)
    sp.set_grid(6, 6)
    enc = M.MAVLink(None, 255, 190)
    msg = sp.build(enc, (5, 2), 1234, (1, 1))
    assert msg.get_type() == "SET_POSITION_TARGET_GLOBAL_INT"
    assert msg.coordinate_frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert msg.type_mask == POSITION_ONLY == 3576 and msg.alt == 15.0
    ref = cell_latlon((-33.8688, 151.2093), 4.0, 75.0, 5, 2)
    assert distance_m((msg.lat_int * 1e-7, msg.lon_int * 1e-7), ref) < 0.02   # 1e-7 deg rounding
    assert sp.build(enc, (6, 2), 0, (1, 1)) is not None      # the margin is one cell
    assert sp.build(enc, (7, 2), 0, (1, 1)) is None and sp.refused == 1
    assert sp.build(enc, (2, -2), 0, (1, 1)) is None and sp.refused == 2
    px4 = SetpointBuilder(g, "px4", 15.0, 0.0)
    px4.set_grid(6, 6)
    assert px4.build(enc, (1, 1), 0, (1, 1)) is None and px4.refused == 0   # origin unknown
    px4.ned_origin = (-33.8688, 151.2093)
    m = px4.build(enc, (1, 1), 0, (1, 1))
    assert (m.get_type(), m.coordinate_frame, m.z) == ("SET_POSITION_TARGET_LOCAL_NED",
                                                       M.MAV_FRAME_LOCAL_NED, -15.0)


def test_mission_items_home_takeoff_and_waypoints():
    g = GridFrame(47.0, 8.0, 5.0)
    path = [(0, 0), (0, 0), (1, 0), (1, 1), (1, 1), (0, 1)]
    ap = path_items(g, path, 20.0, "ardupilot", takeoff=True)
    assert [it.command for it in ap] == [M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF] + [
        M.MAV_CMD_NAV_WAYPOINT] * 4
    assert ap[0].frame == M.MAV_FRAME_GLOBAL and [it.seq for it in ap] == list(range(6))
    assert all(it.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and it.z == 20.0 for it in ap[1:])
    for it, cell in zip(ap[2:], [(0, 0), (1, 0), (1, 1), (0, 1)]):
        assert distance_m((it.x * 1e-7, it.y * 1e-7), cell_latlon((47.0, 8.0), 5.0, 90.0, *cell)) < 0.02
    px4 = path_items(g, path, 20.0, "px4", takeoff=False)
    assert len(px4) == 4 and px4[0].command == M.MAV_CMD_NAV_WAYPOINT and px4[0].seq == 0


@pytest.mark.parametrize("change,name", [
    (dict(autopilot="inav"), "autopilot"), (dict(mode="auto"), "mode"),
    (dict(connection="udp:localhost"), "connection"),
    (dict(autopilot="px4", setpoint_rate_hz=1.0), "setpoint_rate_hz"),
    (dict(arrival_tolerance_m=6.0), "arrival_tolerance_m"),
    (dict(system_id=1, target_system=1), "system_id"),
    (dict(origin_lat=math.nan), "origin_lat"),
    (dict(heartbeat_timeout_s=1.0), "heartbeat_timeout_s"),
])
def test_config_errors_name_the_parameter(change, name):
    with pytest.raises(ConfigError, match=f"parameter '{name}'"):
        BridgeConfig(**change).validate()


def test_connection_strings():
    assert parse_connection("udpout:127.0.0.1:14550") == ("udpout", "127.0.0.1", 14550)
    assert parse_connection("tcp:sitl.local:5760") == ("tcp", "sitl.local", 5760)
    assert parse_connection("/dev/ttyUSB0,57600")[0] == "serial"
    for bad in ("udpout:127.0.0.1", "udpout:127.0.0.1:70000", "http://x", ""):
        with pytest.raises(ConnectionStringError):
            parse_connection(bad)


def test_runner_bridge_commands_port_per_uav():
    cmds = bridge_commands("udpout:127.0.0.1:14550", [0, 1, 4], {"autopilot": "px4", "arm": False,
                                                                 "origin_lat": 47.5},
                           executable="/ws/install/uav_mavlink_bridge/lib/uav_mavlink_bridge/bridge_node")
    assert [u for u, _ in cmds] == [0, 1, 4]
    for uid, argv in cmds:
        assert argv[:4] == [argv[0], "--ros-args", "-r", f"__ns:=/uav{uid}"]
        assert f"connection:=udpout:127.0.0.1:{14550 + uid}" in argv and f"uav_id:={uid}" in argv
        assert {"autopilot:=px4", "arm:=false", "origin_lat:=47.5"} <= set(argv)
    assert connections("/dev/ttyUSB0,57600,/dev/ttyACM1", [2, 3]) == {
        2: "/dev/ttyUSB0,57600", 3: "/dev/ttyACM1"}
    with pytest.raises(MavlinkArgsError, match="65535"):
        connections("udpout:127.0.0.1:65535", [0, 1])
    with pytest.raises(MavlinkArgsError, match="one per UAV"):
        connections("/dev/ttyUSB0,/dev/ttyUSB1", [0, 1, 2])
    with pytest.raises(MavlinkArgsError, match="KIND:HOST:PORT"):
        connections("/dev/ttyUSB0", [0, 1])
    with pytest.raises(MavlinkArgsError, match="per UAV"):
        bridge_commands("udpout:h:1", [0], {"connection": "x"}, executable="/x/lib/p/e")
