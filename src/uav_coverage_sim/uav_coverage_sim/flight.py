"""The simulator's ``follow_vehicles`` wiring: each UAV's ``/uavN/vehicle_state`` (its MAVLink
bridge's position reports, geometry_msgs/PointStamped, x and y in grid cells) fed to the core's
``world.flown.Follower``, which owns the rules (credit only where a vehicle arrived, a lagging
UAV kept at the last cell it reached, a drifting one followed). This file only subscribes,
logs what the follower found and writes its figures (``flight_file``, JSON).
"""
from __future__ import annotations

import json
import os
import time

from uav_coverage_core.world.flown import Follower, StepFlown
from uav_coverage_core.world.world import World


def write_json(path: str, data: dict) -> None:
    """Write ``data`` to ``path`` whole or not at all (a reader never sees half a file)."""
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(data, f)
    os.replace(tmp, path)


class FlightWiring:
    """The follower of ``world`` and its subscriptions on ``node`` (``cell_size_m`` [m]:
    the bridges' cell edge, for the position errors in metres)."""

    WRITE_PERIOD_S = 1.0   # [s] the flight file is rewritten at most this often (and at the end)

    def __init__(self, node, world: World, cell_size_m: float, flight_file: str = ""):
        self.node, self.world = node, world
        self.follower = Follower(world, cell_size_m)
        self.flight_file = flight_file
        self.subs: dict[int, object] = {}
        self.last_write = float("-inf")
        self.drifted: list[int] = []          # UAVs found off their cell at the latest close

    def watch(self, uid: int, namespace: str, latched, event_callbacks=None) -> None:
        """Subscribe ``<namespace>/vehicle_state`` of UAV ``uid`` (sensor-data QoS, as sent)
        and, for the time of each arrival, ``<namespace>/arrived_step`` (``latched``), and
        its ``<namespace>/armed`` flag (``latched``)."""
        if uid in self.subs:
            return
        from geometry_msgs.msg import PointStamped
        from rclpy.qos import qos_profile_sensor_data
        from std_msgs.msg import Bool, Int32

        def on_position(m, uid=uid):
            self.follower.on_position(uid, m.point.x, m.point.y, time.monotonic())

        def on_arrived(m, uid=uid):
            self.follower.on_arrived(uid, m.data, time.monotonic())

        def on_armed(m, uid=uid):
            self.follower.on_armed(uid, m.data, time.monotonic())

        kw = {"event_callbacks": event_callbacks} if event_callbacks is not None else {}
        sub = self.node.create_subscription
        self.subs[uid] = (
            sub(PointStamped, f"{namespace}/vehicle_state", on_position, qos_profile_sensor_data,
                **kw),
            sub(Int32, f"{namespace}/arrived_step", on_arrived, latched, **kw),
            sub(Bool, f"{namespace}/armed", on_armed, latched, **kw))

    def close_step(self, arrivals) -> StepFlown:
        """The round closed: credit and correct (``Follower.close_step``), log the drifts."""
        out = self.follower.close_step(self.world, arrivals.steps, arrivals.lost, time.monotonic())
        log = self.node.get_logger()
        for uid, (cell, v, followed) in out.drifted.items():
            log.warning(f"step {out.step}: the vehicle of UAV {uid} left its cell {cell} for "
                        f"{v}; " + ("the state follows it" if followed else
                                    "that cell is not free, the state keeps its cell"))
        for uid, kept in out.lagging.items():
            log.info(f"step {out.step}: UAV {uid} not credited; it stays at {kept}, the last "
                     "cell its vehicle reached")
        self.drifted = sorted(out.drifted)
        self.write()
        return out

    def write(self, force: bool = False) -> None:
        now = time.monotonic()
        if self.flight_file and (force or now - self.last_write >= self.WRITE_PERIOD_S):
            write_json(self.flight_file, self.follower.figures(self.world))
            self.last_write = now
