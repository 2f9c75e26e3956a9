"""Names every node agrees on: the swarm-wide topics and each UAV's namespace (defined once in
the core, ``uav_coverage_core.topics``), and the installed interface definitions."""
from __future__ import annotations

from pathlib import Path

from uav_coverage_core.topics import (INTENT_TOPIC, INTENT_VALUES_TOPIC,  # noqa: F401
                                      REJECTION, STATE_TOPIC, STATUS_TOPIC, rejection_topic,
                                      uav_namespace)

from .params import ParamError

RECORDER_NODE = "recorder_node"   # the recorder's node name: it listens on every topic too


def policy_node_command(uav_id: int) -> str:
    """How to start UAV ``uav_id``'s policy node by hand (a UAV added by /swarm/add_uav has
    none: a launch starts nodes only for the UAVs its scenario names)."""
    return (f"ros2 launch uav_coverage_bringup drone.launch.py uav_id:={uav_id} (or: ros2 run "
            f"uav_policy_node policy_node --ros-args -r __ns:={uav_namespace(uav_id)} "
            f"-p uav_id:={uav_id})")


def interface_msg_dir() -> Path:
    """``share/uav_coverage_msgs/msg`` of the installed interface package (ament index): the
    definitions stored in a bag are those the nodes were built with."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return Path(get_package_share_directory("uav_coverage_msgs")) / "msg"
    except PackageNotFoundError:
        raise ParamError("uav_coverage_msgs is not in the ament index (AMENT_PREFIX_PATH): "
                         "build and source the workspace") from None
