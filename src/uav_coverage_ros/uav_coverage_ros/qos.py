"""The QoS profiles of the mission topics, chosen once for every node on both ends.

- ``STATE``: the latest ``/swarm/state`` is all a decider needs; depth 1 drops a stale one if
  a newer is already in. RELIABLE: a lost state costs a whole round. TRANSIENT_LOCAL: a node
  that starts or restarts mid-mission gets the current state at once (and with it all its
  inputs: nothing depends on earlier messages). The simulator's end keeps depth 1 too, so a
  late joiner gets the current state only, never a replay of older rounds (the readers'
  middleware acknowledges a state as it arrives, so the recorder, RELIABLE with its own
  depth, still gets every one; the policy chain also drops a state older than one it has).
- ``INTENTS``: every UAV publishes on one sequencing topic and a round bursts N intents (and
  retries): RELIABLE, depth 100 (readers, the teacher's writer). A policy node's own writer
  keeps 8 (``DRONE_INTENTS``): after a partition its peers resend only that much.
- ``REJECTIONS``: per-UAV, RELIABLE, depth 10.
- ``RELIABLE``: the simulator's other streams (status, markers), RELIABLE, depth 10.
- ``LATCHED``: maps (REP-2003) and flags a late joiner must get at once: RELIABLE +
  TRANSIENT_LOCAL, depth 1.
- ``RECORD``: a recorder must keep every message however long its executor is blocked.

``MISSION_TOPICS`` names each mission topic's type and the profile its publisher offers: the
simulator publishes with it and the recorder derives what to ask for from it (a latched topic
asked for as latched), so the two cannot drift apart.
"""
from __future__ import annotations

from typing import NamedTuple

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from uav_coverage_core.topics import (EVENT_TYPE, EVENTS_TOPIC, INTENT_TOPIC, INTENT_TYPE,
                                     INTENT_VALUES_TOPIC, STATE_TOPIC, STATES_TYPE,
                                     STATUS_TOPIC, STATUS_TYPE, SYNC_TOPIC, SYNC_TYPE)

STATE = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATE_PUB = STATE
INTENTS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
REJECTIONS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
RECORD = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# the ground observer's reader: nobody waits for it, so on a loaded ground computer it may
# fall many rounds behind the drones; its history (memory on the ground, nothing on the radio)
# holds 10,000 intents, so it still applies every round and its bag misses no step. Volatile,
# as the drones' writers are: a transient-local writer of depth 8 keeps its history full, and
# Fast DDS then piggybacks a HEARTBEAT on every sample, which every reader answers with an
# ACKNACK: 2.3 KB a drone and round more than volatile writers under onboard coordination
# (``bench --suite swarm --coordination --frames``: intents' ACKNACKs 1,332 B and HEARTBEATs
# 951 B a round at uav0, 238 B and 168 B under ground). A node that starts late hears the
# next round's intents and takes a peer's state (``consensus.replica``).
OBSERVER_INTENTS = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
# one drone's intent writer: an intent a round (and its retries), so a few rounds of history;
# depth 100 made a healed drone's peers resend up to 100 old intents each over the radio
# (every drone's radio busy for rounds: the healed-partition stall). Readers keep INTENTS.
DRONE_INTENTS = QoSProfile(depth=8, reliability=ReliabilityPolicy.RELIABLE)
SYNC = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
EVENTS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Published(NamedTuple):
    msgtype: str          # pkg/msg/Name
    profile: QoSProfile   # what the publisher offers

    @property
    def latched(self) -> bool:
        return self.profile.durability == DurabilityPolicy.TRANSIENT_LOCAL


# Mission topics recorded from the start, with their publishers' profiles
MISSION_TOPICS: dict[str, Published] = {
    STATE_TOPIC: Published(STATES_TYPE, STATE_PUB),
    INTENT_TOPIC: Published(INTENT_TYPE, INTENTS),
    INTENT_VALUES_TOPIC: Published(INTENT_TYPE, INTENTS),
    STATUS_TOPIC: Published(STATUS_TYPE, LATCHED),
    "/occupancy": Published("nav_msgs/msg/OccupancyGrid", LATCHED),
    "/coverage": Published("nav_msgs/msg/OccupancyGrid", LATCHED),
    "/swarm/markers": Published("visualization_msgs/msg/MarkerArray", RELIABLE),
    SYNC_TOPIC: Published(SYNC_TYPE, SYNC),
    EVENTS_TOPIC: Published(EVENT_TYPE, EVENTS),
}
