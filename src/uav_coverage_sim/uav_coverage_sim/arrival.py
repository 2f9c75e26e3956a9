"""Which vehicles have reached their cells, ROS-free: the simulator's ``wait_for_arrival``.

Each MAVLink bridge publishes, latched, ``/uavN/arrived_step`` (the latest /swarm/state step
whose cell its vehicle has reached, -1: none yet) and ``/uavN/link_lost``. With
``wait_for_arrival`` the round of step t closes only once every alive UAV's vehicle has
reached its cell of step t (``arrived_step >= t``), a UAV whose link is lost is not waited
for (its bridge asks the simulator to fail it), or ``arrival_timeout_s`` [s] after state t
went out. Steps are world steps; UAVs are ids.

A UAV whose vehicle missed the timeout is *lagging* (reported in the status) until a round in
which it arrives; after ``max_timeouts`` timeouts in a row (the simulator's
``arrival_max_timeouts``) it is failed through the same path as ``/swarm/fail_uav``.
"""
from __future__ import annotations

from typing import Iterable


class Arrivals:
    """The latest ``arrived_step`` and ``link_lost`` heard from each UAV's bridge."""

    def __init__(self) -> None:
        self.steps: dict[int, int] = {}    # uav id -> latest arrived_step (a restarted bridge
        self.lost: set[int] = set()        # may go back to -1: the latest value counts)
        self.timeouts: dict[int, int] = {}  # uav id -> arrival timeouts in a row

    def on_step(self, uav_id: int, step: int) -> None:
        self.steps[int(uav_id)] = int(step)

    def on_link_lost(self, uav_id: int, lost: bool) -> None:
        if lost:
            self.lost.add(int(uav_id))
        else:
            self.lost.discard(int(uav_id))

    def round_closed(self, uav_ids: Iterable[int], late: Iterable[int],
                     max_timeouts: int) -> list[int]:
        """A round of ``uav_ids`` closed with ``late`` still on their way: count the timeouts
        in a row (an arrival resets it). Returns the UAVs that reached ``max_timeouts`` (0:
        never), to be failed."""
        late = set(late)
        for u in uav_ids:
            self.timeouts[u] = self.timeouts.get(u, 0) + 1 if u in late else 0
        return sorted(u for u in late if max_timeouts > 0 and self.timeouts[u] >= max_timeouts)

    def lagging(self) -> list[int]:
        """The UAVs whose vehicle missed the latest arrival timeout(s)."""
        return sorted(u for u, n in self.timeouts.items() if n > 0)

    def waiting(self, step: int, uav_ids: Iterable[int]) -> list[int]:
        """The UAVs of ``uav_ids`` (the alive ones of the round) whose vehicle has not reached
        its cell of ``step`` yet, in order; UAVs with a lost link are not waited for."""
        return [u for u in uav_ids if u not in self.lost and self.steps.get(u, -1) < step]


def subscribe_flags(node, uav_id: int, namespace: str, arrivals: Arrivals, on_change, qos,
                    event_callbacks=None) -> tuple:
    """Subscribe ``node`` to ``<namespace>/arrived_step`` (std_msgs/Int32) and
    ``<namespace>/link_lost`` (std_msgs/Bool), absolute names, with ``qos`` (latched, as the
    bridge publishes them); each message updates ``arrivals``, then ``on_change()`` runs."""
    from std_msgs.msg import Bool, Int32

    def on_step(m):
        arrivals.on_step(uav_id, m.data)
        on_change()

    def on_lost(m):
        arrivals.on_link_lost(uav_id, m.data)
        on_change()

    kw = {"event_callbacks": event_callbacks} if event_callbacks is not None else {}
    return (node.create_subscription(Int32, f"{namespace}/arrived_step", on_step, qos, **kw),
            node.create_subscription(Bool, f"{namespace}/link_lost", on_lost, qos, **kw))
