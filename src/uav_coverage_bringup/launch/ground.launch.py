"""Launch the ground side of a mission whose drones run their own nodes (``drone.launch.py``):
the simulator and, with ``bag``, the recorder.

    ros2 launch uav_coverage_bringup ground.launch.py scenario:=demo.yaml \
        [intent_deadline_s:=1.0] [step_period_s:=0.0] [seed:=-1] [chaining:=waves|strict] \
        [decision_order:=id|waves] [wait_for_uavs:=-1] [params_file:=more.yaml] [bag:=DIR]

The simulator starts once ``wait_for_uavs`` policy nodes are heard (-1: one per UAV of the
scenario, joins included; it starts anyway after its ``start_timeout_s``). The arguments mean
what they mean in ``swarm.launch.py``. The simulator is required: when it exits, the launch
ends; the recorder closes its bag on the way out.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "uav_coverage_bringup"


def _share() -> str:
    return get_package_share_directory(PACKAGE)


def _ground(context):
    from uav_coverage_core import launch_args as la
    from uav_coverage_core.scenario.loader import load_scenario
    from uav_coverage_core.swarm_rules import mission_uav_ids

    def arg(name):
        return LaunchConfiguration(name).perform(context)

    def config(name):
        return la.params_files(os.path.join(_share(), "params", name), arg("params_file"))

    scenario = la.scenario_path(arg("scenario"), _share())
    wait = la.number("wait_for_uavs", arg("wait_for_uavs"), "4", kind=int)
    if wait < 0:
        wait = len(mission_uav_ids(load_scenario(scenario)))
    bag = arg("bag")
    sim = {"scenario": scenario,
           "intent_deadline_s": la.number("intent_deadline_s", arg("intent_deadline_s"), "1.0"),
           "step_period_s": la.number("step_period_s", arg("step_period_s"), "0.5"),
           "seed": la.number("seed", arg("seed"), "7", kind=int),
           "chaining": la.choice("chaining", arg("chaining"), ("waves", "strict")),
           "decision_order": la.choice("decision_order", arg("decision_order"),
                                       ("", "id", "waves")),
           "wait_for_subscribers": wait + (1 if bag else 0)}
    actions = [Node(package="uav_coverage_sim", executable="sim_node", output="screen",
                    parameters=[*config("sim.yaml"), sim],
                    on_exit=Shutdown(reason="the simulator exited"))]
    if bag:
        actions.append(Node(package="uav_coverage_sim", executable="recorder_node",
                            output="screen",
                            parameters=[*config("recorder.yaml"), {"bag_path": bag}]))
    return actions


def generate_launch_description():
    from uav_coverage_core.swarm_rules import SIM_DEADLINE_S

    return LaunchDescription([
        DeclareLaunchArgument("scenario", description="scenario YAML file, or the name of one "
                              "installed in share/uav_coverage_bringup/scenarios"),
        DeclareLaunchArgument("intent_deadline_s", default_value=str(SIM_DEADLINE_S),
                              description="[s] how long a round waits for the next intent"),
        DeclareLaunchArgument("step_period_s", default_value="0.0",
                              description="[s] least time between two steps"),
        DeclareLaunchArgument("seed", default_value="-1", description="-1: the scenario's"),
        DeclareLaunchArgument("chaining", default_value="waves", description="waves or strict"),
        DeclareLaunchArgument("decision_order", default_value="",
                              description="id or waves; empty: the scenario's"),
        DeclareLaunchArgument("wait_for_uavs", default_value="-1",
                              description="policy nodes to hear before step 0; -1: every UAV "
                                          "of the scenario"),
        DeclareLaunchArgument("params_file", default_value="",
                              description="a parameter YAML on top of params/<node>.yaml"),
        DeclareLaunchArgument("bag", default_value="",
                              description="record into this new bag folder; empty: no bag"),
        OpaqueFunction(function=_ground),
    ])
