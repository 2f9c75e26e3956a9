"""Launch a swarm mission: the simulator and one policy node per UAV of a scenario.

    ros2 launch uav_coverage_bringup swarm.launch.py scenario:=/path/to/scenario.yaml \
        [backend:=greedy|onnx] [model_path:=/path/to/student.onnx] [intent_deadline_s:=1.0] \
        [bag:=/path/to/new_bag_folder]

One policy node runs per UAV the scenario names, its joins included (a node whose UAV has
not joined yet idles), each in its namespace ``/uav<id>``; a UAV added later through
``/swarm/add_uav`` gets none (the simulator's warning names the command that starts it).
Parameters come from this package's ``params/*.yaml`` (found through the ament index), then the
launch arguments. The rules shared with ``uav-coverage run --ros`` come from
``uav_coverage_core.swarm_rules``: the UAV ids, the policy nodes' wait (half the simulator's
deadline) and, for an empty ``model_path``, the policy node's choice of model. With
``bag`` set, the recorder records every mission topic there and the simulator waits for it too.

Nodes keep their own names (no ``name=``: launch_ros would give every node of the simulator's
process, its services node too, the same name). The simulator and every policy node are
required: when one exits (a bad backend, a crash, the simulator's ``linger_s``), the whole
launch shuts down, as ``uav-coverage run --ros`` stops its mission.
Needs a full ROS 2 install (``launch``, ``launch_ros``); ``uav-coverage run --ros`` starts the
same processes without it.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _config(package: str, name: str) -> str:
    """This package's params/<name> (``package``: the node package it is for, unused)."""
    return os.path.join(get_package_share_directory("uav_coverage_bringup"), "params", name)


def _swarm(context):
    from uav_coverage_core.scenario.loader import load_scenario
    from uav_coverage_core.swarm_rules import chain_wait_s, mission_uav_ids

    scenario = LaunchConfiguration("scenario").perform(context)
    backend = LaunchConfiguration("backend").perform(context)
    raw = LaunchConfiguration("intent_deadline_s").perform(context)
    try:
        deadline = float(raw)
    except ValueError:
        raise ValueError(f"launch argument 'intent_deadline_s' = {raw!r} must be a number of "
                         "seconds, e.g. intent_deadline_s:=1.0") from None
    bag = LaunchConfiguration("bag").perform(context)
    model = LaunchConfiguration("model_path").perform(context)
    sc = load_scenario(scenario)
    ids = mission_uav_ids(sc)
    sim_params = {"scenario": scenario, "intent_deadline_s": deadline,
                  "wait_for_subscribers": len(ids) + (1 if bag else 0)}
    actions = [Node(package="uav_coverage_sim", executable="sim_node", output="screen",
                    parameters=[_config("uav_coverage_sim", "sim.yaml"), sim_params],
                    on_exit=Shutdown(reason="the simulator exited"))]
    policy = {"backend": backend, "intent_deadline_s": chain_wait_s(deadline),
              # join once every policy node, the simulator (and recorder) hear it
              "wait_for_subscribers": len(ids) + 1 + (1 if bag else 0),
              # the whole swarm on this host: no node works ahead of the one whose turn it is
              "prepare_while_waiting": False}
    if model:      # else the node's own choice (swarm_rules.choose_model)
        policy["model_path"] = model
    for uid in ids:
        actions.append(Node(
            package="uav_policy_node", executable="policy_node", namespace=f"uav{uid}",
            output="screen", parameters=[_config("uav_policy_node", "policy.yaml"),
                                         {"uav_id": uid, **policy}],
            on_exit=Shutdown(reason=f"the policy node of UAV {uid} exited")))
    if bag:
        actions.append(Node(package="uav_coverage_sim", executable="recorder_node",
                            output="screen",
                            parameters=[_config("uav_coverage_sim", "recorder.yaml"),
                                        {"bag_path": bag}]))
    return actions


def generate_launch_description():
    from uav_coverage_core.swarm_rules import SIM_DEADLINE_S

    return LaunchDescription([
        DeclareLaunchArgument("scenario", description="scenario YAML file to fly"),
        DeclareLaunchArgument("backend", default_value="greedy",
                              description="policy backend of every UAV: greedy, random, onnx, ..."),
        DeclareLaunchArgument("model_path", default_value="",
                              description="student model (.onnx) of backend onnx; empty: "
                                          "$UAV_COVERAGE_STUDENT_MODEL if set, else the one "
                                          "installed in share/uav_policy_node/models"),
        DeclareLaunchArgument("intent_deadline_s", default_value=str(SIM_DEADLINE_S),
                              description="[s] the simulator's intent deadline; the policy "
                                          "nodes wait half of it for the UAVs ahead"),
        DeclareLaunchArgument("bag", default_value="",
                              description="record into this new bag folder; empty: no bag"),
        OpaqueFunction(function=_swarm),
    ])
