"""``uav-coverage run --ros --mavlink CONNECTION``: the command lines of one MAVLink bridge per
UAV (package ``uav_mavlink_bridge``, executable ``bridge_node``). ROS-free.

UAV ``i`` gets the base connection with its port plus ``i`` (the UAV id, not its index):
``udpout:127.0.0.1:14550`` -> UAV 0 on 14550, UAV 3 on 14553. A comma-separated list gives
each UAV its own string instead, in the order of ``uav_ids`` (serial devices must be given
so, a baud rate after a device's comma: ``/dev/ttyUSB0,57600,/dev/ttyUSB1,57600``).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Iterable, Optional

PACKAGE, EXECUTABLE = "uav_mavlink_bridge", "bridge_node"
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
    <share>/uav_mavlink_bridge/config/bridge.yaml -p uav_id:=<i> -p connection:=<its string>
    -p k:=v ...`` (``params``: more parameters for every bridge, e.g. origin_lat, autopilot).

    ``executable``: the bridge_node path; None looks it up in the workspace's install tree
    (``workspace.ros_executable``, with ``env``); ``params_file``: None takes the package's
    config/bridge.yaml next to the executable when it is there."""
    params = dict(params or {})
    for reserved in ("uav_id", "connection"):
        if reserved in params:
            raise MavlinkArgsError(f"params must not set '{reserved}': it is per UAV")
    per_uav = connections(base_connection, uav_ids)
    if executable is None:
        from ..workspace import ros_executable

        executable = str(ros_executable(PACKAGE, EXECUTABLE, env=env))
    if params_file is None:
        default = Path(executable).parents[2] / "share" / PACKAGE / "config" / "bridge.yaml"
        params_file = str(default) if default.is_file() else None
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
