"""Build the simulator's messages from the world: agent states, the two grids, the status,
rejections and RViz markers. No node here, only message objects.

Frames: everything is in ``map``; a cell ``(x, y)`` spans ``[x, x+1) x [y, y+1)`` cells, i.e.
``[x * cell_size_m, (x+1) * cell_size_m)`` metres, so its centre is at
``((x + 0.5) * cell_size_m, (y + 0.5) * cell_size_m, 0)`` [m]. Grids are row-major
``y * width + x``, as ``nav_msgs/OccupancyGrid`` wants.
"""
from __future__ import annotations

import colorsys
import dataclasses
from array import array
from typing import Iterable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import ColorRGBA, Header
from uav_coverage_msgs.msg import AgentState, AgentStates, MissionStatus, Rejection
from visualization_msgs.msg import Marker, MarkerArray

from uav_coverage_core.world.grid import cell_index
from uav_coverage_core.planners.waves import flatten
from uav_coverage_core.world.msg_codec import states_fields
from uav_coverage_core.world.reasons import REASON_CODES
from uav_coverage_core.world.world import World

from uav_coverage_core.world.lockstep import Conflict

FRAME = "map"
OCCUPIED, FREE, UNKNOWN = 100, 0, -1   # OccupancyGrid cell values [0..100 probability, -1 unknown]


def header(stamp: Time) -> Header:
    return Header(stamp=stamp, frame_id=FRAME)


def agent_states(world: World, stamp: Time, deciding: bool = True, packed: bool = True,
                 waits=None, plan_epoch: int = 0, snap=None,
                 compressed: bool = False) -> AgentStates:
    """The swarm at ``world.step``. ``deciding=False`` (the mission is over) sends an empty
    ``decision_order``: nobody decides at a final step. ``packed``: bit grids and paths as
    moves (``msg_codec``), ``compressed`` those deflated; ``waits``: the decision waves' wait lists ({uav: earlier uavs}; None:
    strict chaining, no lists); ``plan_epoch`` [step]; ``snap``: the world's snapshot if made."""
    dead = [{"id": u.id, "x": u.cell[0], "y": u.cell[1], "radius": u.radius, "alive": False,
             "path": [cell_index(c, world.width) for c in u.path]}
            for u in world.uavs.values() if not u.alive]
    snap = world.snapshot() if snap is None else snap
    fields = states_fields(dataclasses.replace(snap, plan_epoch=int(plan_epoch)), dead, packed,
                           compressed)
    msg = AgentStates()
    msg.header = header(stamp)
    msg.step = int(fields["step"])
    msg.decision_order = array("I", fields["decision_order"] if deciding else [])
    agents = []
    for a in fields["agents"]:
        s = AgentState()
        s.id, s.x, s.y, s.radius, s.alive = (int(a["id"]), int(a["x"]), int(a["y"]),
                                              int(a["radius"]), bool(a["alive"]))
        s.path = array("i", a["path"])
        s.moves = array("b", np.asarray(a["moves"], np.int8).tobytes())
        agents.append(s)
    msg.agents = agents
    msg.width, msg.height = int(fields["width"]), int(fields["height"])
    msg.threshold = float(fields["threshold"])
    msg.obstacles = array("B", np.ascontiguousarray(fields["obstacles"], np.uint8).tobytes())
    msg.covered = array("B", np.ascontiguousarray(fields["covered"], np.uint8).tobytes())
    msg.coverage_history = array("f", np.asarray(fields["coverage_history"], np.float32).tobytes())
    msg.packed = bool(fields["packed"])
    msg.compressed = bool(fields["compressed"])
    msg.plan_epoch = int(fields["plan_epoch"])
    if waits is not None and deciding:
        counts, flat = flatten(fields["decision_order"], waits)
        msg.wait_count, msg.wait_for = array("I", counts), array("I", flat)
    return msg


def _grid(values: np.ndarray, stamp: Time, cell_size_m: float) -> OccupancyGrid:
    h, w = values.shape
    g = OccupancyGrid()
    g.header = header(stamp)
    g.info.map_load_time = stamp
    g.info.resolution = float(cell_size_m)
    g.info.width, g.info.height = int(w), int(h)
    g.info.origin.orientation.w = 1.0
    g.data = array("b", np.ascontiguousarray(values, np.int8).tobytes())
    return g


def occupancy_grid(world: World, stamp: Time, cell_size_m: float) -> OccupancyGrid:
    """Obstacles now: 100 where an obstacle is, 0 where the cell is free."""
    return _grid(np.where(world.obstacles, OCCUPIED, FREE), stamp, cell_size_m)


def coverage_grid(world: World, stamp: Time, cell_size_m: float) -> OccupancyGrid:
    """Coverage now: 100 covered, 0 free and not covered yet, -1 an obstacle now."""
    values = np.where(world.covered, OCCUPIED, FREE)
    values[world.obstacles & ~world.covered] = UNKNOWN
    return _grid(values, stamp, cell_size_m)


def mission_status(world: World, stamp: Time, missing: Iterable[int], rejected: Iterable[int],
                   round_time_ms: float, plan_disagreements: int = 0) -> MissionStatus:
    """Progress at ``world.step``; ``missing``/``rejected``/``round_time_ms`` and
    ``plan_disagreements`` are of the round that led here (empty and 0 at step 0)."""
    s = MissionStatus()
    s.header = header(stamp)
    s.step = int(world.step)
    s.coverage = float(world.coverage_history[-1])
    s.threshold = float(world.threshold)
    s.reached = bool(world.reached)
    s.done = bool(world.done)
    t = world.steps_to_threshold()
    s.steps_to_threshold = -1 if t is None else int(t)
    s.alive = array("I", world.alive_ids())
    s.missing = array("I", sorted(missing))
    s.rejected = array("I", sorted(rejected))
    s.round_time_ms = float(round_time_ms)
    s.plan_disagreements = int(plan_disagreements)
    return s


def rejection(conflict: Conflict, step: int, width: int, stamp: Time) -> Rejection:
    r = Rejection()
    r.header = header(stamp)
    r.step = int(step)
    r.uav_id = int(conflict.uav_id)
    r.x, r.y = int(conflict.cell[0]), int(conflict.cell[1])
    r.reason = REASON_CODES[conflict.kind]
    r.other_uav_id = -1 if conflict.other is None else int(conflict.other)
    r.attempt = min(int(conflict.attempt), 255)
    r.blocked = array("i", [cell_index(c, width) for c in conflict.blocked])
    r.detail = conflict.detail
    return r


def _centre(cell, cell_size_m: float) -> Point:
    return Point(x=(cell[0] + 0.5) * cell_size_m, y=(cell[1] + 0.5) * cell_size_m, z=0.0)


def _colour(uid: int, alpha: float) -> ColorRGBA:
    hue = (uid * 0.618033988749895) % 1.0   # golden-ratio hues: distinct per UAV id
    r, g, b = colorsys.hsv_to_rgb(hue, 0.8, 0.95)
    return ColorRGBA(r=r, g=g, b=b, a=alpha)


def markers(world: World, stamp: Time, cell_size_m: float) -> MarkerArray:
    """Per UAV: a flat cube over its footprint (ns ``footprint``) and a line strip of its path
    (ns ``path``), marker id = UAV id. A failed UAV's footprint is deleted, its path stays."""
    out = MarkerArray()
    for uid in sorted(world.uavs):
        u = world.uavs[uid]
        fp = Marker(header=header(stamp), ns="footprint", id=int(uid), type=Marker.CUBE)
        if u.alive:
            fp.action = Marker.ADD
            fp.pose.position = _centre(u.cell, cell_size_m)
            fp.pose.orientation.w = 1.0
            side = (2 * u.radius + 1) * cell_size_m
            fp.scale.x, fp.scale.y, fp.scale.z = side, side, 0.05 * cell_size_m
            fp.color = _colour(uid, 0.35)
        else:
            fp.action = Marker.DELETE
        path = Marker(header=header(stamp), ns="path", id=int(uid), type=Marker.LINE_STRIP,
                      action=Marker.ADD)
        path.pose.orientation.w = 1.0
        path.scale.x = 0.15 * cell_size_m
        path.color = _colour(uid, 1.0)
        path.points = [_centre(c, cell_size_m) for c in u.path]
        if len(path.points) == 1:   # a line strip needs two points to show
            path.points.append(path.points[0])
        out.markers.extend([fp, path])
    return out
