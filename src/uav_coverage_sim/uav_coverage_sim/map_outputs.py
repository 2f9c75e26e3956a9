"""What the ground shows of the map each step, for the simulator and the onboard observer:
``/occupancy`` when the obstacles changed, ``/coverage`` every step, ``/swarm/markers`` at most
every ``marker_period_s`` (and at the end). ``messages`` builds them; this keeps the writers
and what was last sent."""
from __future__ import annotations

import time

from nav_msgs.msg import OccupancyGrid
from visualization_msgs.msg import MarkerArray

from . import messages


class MapOutputs:
    def __init__(self, publisher, params: dict):
        """``publisher(msg_type, topic)`` makes a writer with the topic's QoS; ``params``
        the node's (cell_size_m, publish_markers, marker_period_s: read each step)."""
        self.p = params
        self.occ_pub = publisher(OccupancyGrid, "/occupancy")
        self.cov_pub = publisher(OccupancyGrid, "/coverage")
        self.marker_pub = (publisher(MarkerArray, "/swarm/markers")
                           if params["publish_markers"] else None)
        self.last_obstacles = None
        self.last_markers_t = float("-inf")   # perf_counter [s] of the last marker array

    def messages(self, world, stamp, done: bool) -> list[tuple]:
        """``(writer, message)`` pairs of this step's maps (built now: the world moves on)."""
        size = self.p["cell_size_m"]
        out = []
        if self.last_obstacles is None or (self.last_obstacles != world.obstacles).any():
            out.append((self.occ_pub, messages.occupancy_grid(world, stamp, size)))
            self.last_obstacles = world.obstacles.copy()
        out.append((self.cov_pub, messages.coverage_grid(world, stamp, size)))
        now = time.perf_counter()
        if self.marker_pub is not None and (
                done or now - self.last_markers_t >= self.p["marker_period_s"]):
            out.append((self.marker_pub, messages.markers(world, stamp, size)))
            self.last_markers_t = now
        return out

    def publish(self, world, stamp, done: bool) -> None:
        for pub, msg in self.messages(world, stamp, done):
            pub.publish(msg)
