"""The swarm-wide topic names and their message types, in one place for the nodes, the bag
writer, reader and recorder (no ROS or rosbags import: every node loads it).

Absolute on purpose: every UAV must hear one state and share one sequencing topic, whatever
its namespace. Per-UAV topics are relative (``rejection`` resolves to ``/uavN/rejection``)."""
STATE_TOPIC = "/swarm/state"
INTENT_TOPIC = "/swarm/intents"
# the same Intents with every candidate's value, for the recorder and the teacher: off the radio
# of drones that do not need them (the policy node's ``publish_values``)
INTENT_VALUES_TOPIC = "/swarm/intent_values"
STATUS_TOPIC = "/swarm/status"
REJECTION = "rejection"

MSG_PACKAGE = "uav_coverage_msgs"
STATES_TYPE = f"{MSG_PACKAGE}/msg/AgentStates"
INTENT_TYPE = f"{MSG_PACKAGE}/msg/Intent"
STATUS_TYPE = f"{MSG_PACKAGE}/msg/MissionStatus"
ACTION_VALUE_TYPE = f"{MSG_PACKAGE}/msg/ActionValue"
AGENT_STATE_TYPE = f"{MSG_PACKAGE}/msg/AgentState"


def uav_namespace(uav_id: int) -> str:
    """The namespace of UAV ``uav_id``'s nodes (its relative topics live under it)."""
    return f"/uav{uav_id}"


def rejection_topic(uav_id: int) -> str:
    """UAV ``uav_id``'s rejection topic, as a node outside its namespace names it."""
    return f"{uav_namespace(uav_id)}/{REJECTION}"

# onboard coordination (consensus): state sync between drones, and the swarm's events
# (failures, joins, returns) with the step each applies from
SYNC_TOPIC = "/swarm/sync"
EVENTS_TOPIC = "/swarm/events"
SYNC_TYPE = f"{MSG_PACKAGE}/msg/SwarmSync"
EVENT_TYPE = f"{MSG_PACKAGE}/msg/SwarmEvent"
GROUND_ID = 0xFFFFFFFF     # the ground observer's id on the sync topics


def sync_state_topic(uav_id: int) -> str:
    """Where a peer's state for UAV ``uav_id`` (or the observer, ``GROUND_ID``) goes: only the
    one who asked gets the state (requests go to everyone on ``SYNC_TOPIC``)."""
    return "/swarm/sync_state/ground" if int(uav_id) == GROUND_ID else \
        f"/swarm/sync_state/uav{int(uav_id)}"
