"""Mission bags without ROS: rosbag2 bags (MCAP) of the swarm's states, intents with the
values of every candidate, and status; written, read back as training rows, and recovered
after a kill. Pure Python (``rosbags``, ``mcap``); no rclpy."""
from .reader import (DecisionRow, IntentRecord, MissionRecord, MissionStep, find_bags,
                     iter_decisions, read_mission, read_missions)
from .recover import RecoveryReport, needs_recovery, recover_all, recover_bag, scan_mcap
from .typestore import MISSION_TOPICS, mission_typestore
from .writer import MissionBagWriter, qos_profile

__all__ = [
    "DecisionRow", "IntentRecord", "MissionBagWriter", "MissionRecord", "MissionStep",
    "MISSION_TOPICS", "RecoveryReport", "find_bags", "iter_decisions", "mission_typestore",
    "needs_recovery", "qos_profile", "read_mission", "read_missions", "recover_all",
    "recover_bag", "scan_mcap",
]
