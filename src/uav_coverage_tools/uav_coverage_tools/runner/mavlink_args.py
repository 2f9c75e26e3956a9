"""``uav-coverage run --ros --mavlink CONNECTION``: the command lines of one MAVLink bridge per
UAV (package ``uav_mavlink_bridge``, executable ``bridge_node``). ROS-free.

UAV ``i`` gets the base connection with its port plus ``i`` (the UAV id, not its index):
``udpout:127.0.0.1:14550`` -> UAV 0 on 14550, UAV 3 on 14553. A comma-separated list gives
each UAV its own string instead, in the order of ``uav_ids`` (serial devices must be given
so, a baud rate after a device's comma: ``/dev/ttyUSB0,57600,/dev/ttyUSB1,57600``).

``--mavlink sim`` flies the project's own vehicle model (``uav_mavlink_bridge vehicle_sim``),
one process per UAV on free consecutive UDP ports of 127.0.0.1, home on the UAV's start cell
(``sim_vehicles``). Its bridges write a safe failsafe at connect (``failsafe_set``: the model
starts with the firmware defaults, which do nothing on link loss). ``--mavlink-param
sim_speed=5`` (and sim_accel, sim_wind=N,E, sim_gust, sim_gps_noise, sim_air_max, sim_drop,
sim_position_hz) go to the vehicles.
"""
from __future__ import annotations

import re
from typing import Iterable, Optional

PACKAGE, EXECUTABLE = "uav_mavlink_bridge", "bridge_node"
SIM, SIM_EXECUTABLE = "sim", "vehicle_sim"
SIM_FLAGS = {"sim_speed": "--speed", "sim_accel": "--accel", "sim_wind": "--wind",
             "sim_drop": "--drop", "sim_position_hz": "--position-hz", "sim_gust": "--gust",
             "sim_gps_noise": "--gps-noise", "sim_air_max": "--air-max",
             "sim_model": "--model"}
# the grid's place for the vehicle model (bridge.yaml's defaults), given to both sides
SIM_GRID = {"origin_lat": 47.397742, "origin_lon": 8.545594, "cell_size_m": 5.0,
            "heading_deg": 90.0, "autopilot": "ardupilot"}
_NET = re.compile(r"(udpout|udpin|udp|tcp|tcpin):([A-Za-z0-9_.\-]+):(\d{1,5})")


class MavlinkArgsError(ValueError):
    """A --mavlink value that cannot give every UAV a connection; says what to write."""


def connection_for(base_connection: str, uav_id: int) -> str:
    """``base_connection`` (``KIND:HOST:PORT``) with its port moved up by ``uav_id``."""
    m = _NET.fullmatch(base_connection.strip())
    if m is None:
        raise MavlinkArgsError(
            f"--mavlink {base_connection!r}: write KIND:HOST:PORT (udpout:127.0.0.1:14550; KIND "
            "one of udpout, udpin, udp, tcp, tcpin) or one connection per UAV, comma-separated "
            "(serial devices, e.g. /dev/ttyUSB0,/dev/ttyUSB1)")
    port = int(m.group(3)) + int(uav_id)
    if not 1 <= port <= 65535:
        raise MavlinkArgsError(f"--mavlink {base_connection!r}: UAV {uav_id} would get port "
                               f"{port}, outside 1..65535")
    return f"{m.group(1)}:{m.group(2)}:{port}"


def connections(base_connection: str, uav_ids: Iterable[int]) -> dict[int, str]:
    """{uav_id: connection string} (see the module)."""
    ids = [int(u) for u in uav_ids]
    if len(set(ids)) != len(ids):
        raise MavlinkArgsError(f"UAV ids {ids} repeat: one bridge per UAV")
    if base_connection.strip() == SIM:      # the ports are picked when the vehicles start
        return {u: connection_for("udpout:127.0.0.1:14550", u) for u in ids}
    parts: list[str] = []
    for p in (p.strip() for p in base_connection.split(",")):
        if re.fullmatch(r"\d+", p) and parts:
            parts[-1] += "," + p            # a baud rate: "/dev/ttyUSB0,57600" is one device
        elif p:
            parts.append(p)
    if len(parts) > 1:
        if len(parts) != len(ids):
            raise MavlinkArgsError(f"--mavlink lists {len(parts)} connections for {len(ids)} "
                                   f"UAVs {ids}: give one per UAV, or one KIND:HOST:PORT")
        return dict(zip(ids, parts))
    if parts and _NET.fullmatch(parts[0]) is None and len(ids) == 1:
        return {ids[0]: parts[0]}           # one serial device for one UAV
    return {u: connection_for(base_connection, u) for u in ids}


def _ros_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def bridge_commands(base_connection: str, uav_ids: Iterable[int], params: Optional[dict] = None,
                    *, executable: Optional[str] = None, params_file: Optional[str] = None,
                    env: Optional[dict] = None) -> list[tuple[int, list[str]]]:
    """``[(uav_id, argv)]``: the command line of each UAV's bridge, as ``ros2 run`` runs it:
    ``<install>/lib/uav_mavlink_bridge/bridge_node --ros-args -r __ns:=/uav<i> --params-file
    <share>/uav_coverage_bringup/params/bridge.yaml -p uav_id:=<i> -p connection:=<its string>
    -p k:=v ...`` (``params``: more parameters for every bridge, e.g. origin_lat, autopilot).

    ``executable``: the bridge_node path; None looks it up in the workspace's install tree
    (``workspace.ros_executable``, with ``env``); ``params_file``: None takes
    uav_coverage_bringup's params/bridge.yaml when it is installed."""
    params = dict(params or {})
    for reserved in ("uav_id", "connection"):
        if reserved in params:
            raise MavlinkArgsError(f"params must not set '{reserved}': it is per UAV")
    per_uav = connections(base_connection, uav_ids)
    if executable is None:
        from uav_coverage_core.workspace import ros_executable

        executable = str(ros_executable(PACKAGE, EXECUTABLE, env=env))
    if params_file is None:
        from uav_coverage_core.workspace import params_file as bringup_params

        default = bringup_params("bridge", env)
        params_file = str(default) if default else None
    out = []
    for uid, conn in per_uav.items():
        argv = [str(executable), "--ros-args", "-r", f"__ns:=/uav{uid}"]
        if params_file:
            argv += ["--params-file", str(params_file)]
        argv += ["-p", f"uav_id:={uid}", "-p", f"connection:={conn}"]
        for k, v in params.items():
            argv += ["-p", f"{k}:={_ros_value(v)}"]
        out.append((uid, argv))
    return out


def free_udp_base(n: int, host: str = "127.0.0.1", tries: int = 50) -> int:
    """A port p such that p .. p + n - 1 are free for UDP on ``host`` now."""
    import random
    import socket

    for _ in range(tries):
        base = random.randrange(20000, 60000 - n)
        socks = []
        try:
            for i in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind((host, base + i))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise MavlinkArgsError(f"no {n} free consecutive UDP ports on {host} for the vehicle models")


def sim_vehicles(uav_ids: Iterable[int], starts: dict, params: Optional[dict] = None, *,
                 width: int = 1, height: int = 1, executable: Optional[str] = None,
                 env: Optional[dict] = None, base_port: Optional[int] = None
                 ) -> tuple[str, dict, list[tuple[int, list[str]]]]:
    """``--mavlink sim``: ``(connection, bridge params, [(uav_id, argv)])``: the base
    connection for the bridges (UAV i on port base + i), their parameters (the grid's place,
    ``failsafe_set``, the user's; ``sim_*`` removed) and one vehicle model command per UAV,
    home on ``starts[uav_id]`` (a cell; None: the grid's centre, ``width`` x ``height``)."""
    ids = sorted(int(u) for u in uav_ids)
    params = dict(params or {})
    vehicle = {k: params.pop(k) for k in list(params) if k.startswith("sim_")}
    unknown = sorted(set(vehicle) - set(SIM_FLAGS))
    if unknown:
        raise MavlinkArgsError(f"--mavlink-param {unknown[0]}: the vehicle model takes "
                               f"{', '.join(SIM_FLAGS)}")
    bridge = {**SIM_GRID, "failsafe_set": True, **params}
    try:
        grid = ",".join(str(float(bridge[k])) for k in ("origin_lat", "origin_lon",
                                                         "cell_size_m", "heading_deg"))
    except ValueError as e:
        raise MavlinkArgsError(f"--mavlink-param: the grid's place must be numbers ({e})") from None
    if executable is None:
        from uav_coverage_core.workspace import ros_executable

        executable = str(ros_executable(PACKAGE, SIM_EXECUTABLE, env=env))
    base = free_udp_base(max(ids) + 1) if base_port is None else int(base_port)
    out = []
    for uid in ids:
        cell = starts.get(uid) or (width // 2, height // 2)
        argv = [executable, "--port", str(base + uid), "--autopilot", str(bridge["autopilot"]),
                "--sysid", "1", "--grid", grid, "--cell", f"{int(cell[0])},{int(cell[1])}",
                "--seed", str(uid)]
        for key, value in vehicle.items():
            argv += [SIM_FLAGS[key], str(value)]
        out.append((uid, argv))
    return f"udpout:127.0.0.1:{base}", bridge, out


def start_sim_vehicles(mission) -> None:
    """``--mavlink sim`` for a ``RosMission``: start one vehicle model per UAV (home on its
    start cell, process ``vehicle<id>``) and point the mission's bridges at them."""
    from uav_coverage_core.scenario.loader import load_scenario
    from .ros_processes import RosMissionError

    sc = load_scenario(mission.scenario_path)
    starts = {u.id: u.start for u in sc.uavs}
    starts.update({e.join.id: e.join.start for e in sc.events if e.join})
    try:
        mission.mavlink, mission.mavlink_params, cmds = sim_vehicles(
            mission.uav_ids, starts, mission.mavlink_params, width=sc.width, height=sc.height,
            env=mission.env)
    except MavlinkArgsError as e:
        raise RosMissionError(str(e)) from None
    for uid, argv in cmds:
        mission._start_cmd(f"vehicle{uid}", argv)
