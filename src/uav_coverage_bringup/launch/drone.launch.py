"""Launch one drone: its policy node and, with a ``connection``, its MAVLink bridge.

    ros2 launch uav_coverage_bringup drone.launch.py uav_id:=3 \
        [namespace:=uav3] [backend:=onnx] [model_path:=/path/to/student.onnx] \
        [intent_deadline_s:=0.5] [connection:=/dev/ttyUSB0,57600] [params_file:=more.yaml]

What an onboard computer runs (the drone installs the onboard library and these two node
packages: numpy, onnxruntime, PyYAML and the ROS wheels, no torch). It joins a mission that a
ground side (``ground.launch.py``) or ``swarm.launch.py`` runs; also how to give a UAV added
through ``/swarm/add_uav`` its node. ``backend`` defaults to ``onnx``, the student;
``intent_deadline_s`` is the policy node's wait for the UAVs ahead: half the simulator's
(``swarm_rules.chain_wait_s``). ``connection`` is a pymavlink connection string
(``udpout:HOST:PORT``, ``tcp:HOST:PORT``, ``/dev/ttyUSB0,57600``); empty: no bridge.
Both nodes are required: when one exits, the drone's launch ends.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "uav_coverage_bringup"


def _config(name: str) -> str:
    return os.path.join(get_package_share_directory(PACKAGE), "params", name)


def _drone(context):
    from uav_coverage_core import launch_args as la

    def arg(name):
        return LaunchConfiguration(name).perform(context)

    uid = la.number("uav_id", arg("uav_id"), "3", kind=int)
    if uid < 0:
        raise ValueError(f"launch argument 'uav_id' = {uid} must be 0 or more, e.g. uav_id:=3")
    namespace = arg("namespace") or f"uav{uid}"
    extra = arg("params_file")
    policy = {"uav_id": uid, "backend": arg("backend"),
              "intent_deadline_s": la.number("intent_deadline_s", arg("intent_deadline_s"),
                                             "0.5")}
    if arg("model_path"):
        policy["model_path"] = arg("model_path")
    actions = [Node(package="uav_policy_node", executable="policy_node", namespace=namespace,
                    output="screen",
                    parameters=[*la.params_files(_config("policy.yaml"), extra), policy],
                    on_exit=Shutdown(reason=f"the policy node of UAV {uid} exited"))]
    if arg("connection"):
        actions.append(Node(
            package="uav_mavlink_bridge", executable="bridge_node", namespace=namespace,
            output="screen",
            parameters=[*la.params_files(_config("bridge.yaml"), extra),
                        {"uav_id": uid, "connection": arg("connection")}],
            on_exit=Shutdown(reason=f"the MAVLink bridge of UAV {uid} exited")))
    return actions


def generate_launch_description():
    from uav_coverage_core.swarm_rules import CHAIN_WAIT_S

    return LaunchDescription([
        DeclareLaunchArgument("uav_id", description="the UAV this drone flies"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="the drone's namespace; empty: uav<uav_id>"),
        DeclareLaunchArgument("backend", default_value="onnx",
                              description="who decides: onnx (the student), greedy, random, ..."),
        DeclareLaunchArgument("model_path", default_value="",
                              description="student model (.onnx); empty: "
                                          "$UAV_COVERAGE_STUDENT_MODEL if set, else the one "
                                          "installed in share/uav_policy_node/models"),
        DeclareLaunchArgument("intent_deadline_s", default_value=str(CHAIN_WAIT_S),
                              description="[s] longest wait for the UAVs ahead: half the "
                                          "simulator's intent_deadline_s"),
        DeclareLaunchArgument("connection", default_value="",
                              description="MAVLink connection of the autopilot; empty: no bridge"),
        DeclareLaunchArgument("params_file", default_value="",
                              description="a parameter YAML on top of params/<node>.yaml"),
        OpaqueFunction(function=_drone),
    ])
