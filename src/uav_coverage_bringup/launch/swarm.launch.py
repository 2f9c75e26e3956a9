"""Launch a swarm mission on one host: the simulator and one policy node per UAV of a scenario.

    ros2 launch uav_coverage_bringup swarm.launch.py scenario:=demo.yaml \
        [backend:=greedy|onnx|...] [model_path:=/path/to/student.onnx] [intent_deadline_s:=1.0] \
        [step_period_s:=0.0] [seed:=-1] [chaining:=waves|strict] [decision_order:=id|waves] \
        [coordination:=ground|onboard] [params_file:=/path/to/more.yaml] [bag:=/path/to/new_bag_folder]

``scenario`` is a file, or the name of one this package installs (share/.../scenarios), so the
line above works from any folder. One policy node runs per UAV the scenario names, its joins
included (a node whose UAV has not joined yet idles), each in its namespace ``/uav<id>``; a
UAV added later through ``/swarm/add_uav`` gets none: start it with ``drone.launch.py
uav_id:=N``, as the simulator's warning says. Parameters come from this package's
``params/<node>.yaml``, then ``params_file`` (one YAML for every node, ``/**`` or per node
name), then the arguments. The rules shared with ``uav-coverage run --ros`` come from
``uav_coverage_core.swarm_rules``: the UAV ids, the policy nodes' wait (half the simulator's
deadline) and, for an empty ``model_path``, the policy node's choice of model. With ``bag`` set,
the recorder records every mission topic there and the simulator waits for it too.

Nodes keep their own names (no ``name=``: launch_ros would give every node of the simulator's
process, its services node too, the same name). The simulator and every policy node are
required: when one exits (a bad backend, a crash, the simulator's ``linger_s``), the whole
launch shuts down, as ``uav-coverage run --ros`` stops its mission.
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


def _config(name: str) -> str:
    return os.path.join(_share(), "params", name)


def _arg(context, name: str) -> str:
    return LaunchConfiguration(name).perform(context)


def _swarm(context):
    from uav_coverage_core import launch_args as la
    from uav_coverage_core.scenario.loader import load_scenario
    from uav_coverage_core.swarm_rules import chain_wait_s, mission_uav_ids

    scenario = la.scenario_path(_arg(context, "scenario"), _share())
    deadline = la.number("intent_deadline_s", _arg(context, "intent_deadline_s"), "1.0")
    period = la.number("step_period_s", _arg(context, "step_period_s"), "0.5")
    seed = la.number("seed", _arg(context, "seed"), "7", kind=int)
    chaining = la.choice("chaining", _arg(context, "chaining"), ("waves", "strict"))
    order = la.choice("decision_order", _arg(context, "decision_order"), ("", "id", "waves"))
    coordination = la.choice("coordination", _arg(context, "coordination"), ("ground", "onboard"))
    extra = _arg(context, "params_file")
    bag = _arg(context, "bag")
    model = _arg(context, "model_path")
    ids = mission_uav_ids(load_scenario(scenario))
    sim_params = {"scenario": scenario, "intent_deadline_s": deadline, "step_period_s": period,
                  "seed": seed, "chaining": chaining, "decision_order": order,
                  "coordination": coordination,
                  "wait_for_subscribers": len(ids) + (1 if bag else 0)}
    actions = [Node(package="uav_coverage_sim", executable="sim_node", output="screen",
                    parameters=[*la.params_files(_config("sim.yaml"), extra), sim_params],
                    on_exit=Shutdown(reason="the simulator exited"))]
    policy = {"backend": _arg(context, "backend"), "intent_deadline_s": chain_wait_s(deadline),
              # join once every policy node, the simulator (and recorder) hear it
              "wait_for_subscribers": len(ids) + 1 + (1 if bag else 0),
              # the whole swarm on this host: no node works ahead of the one whose turn it is
              "prepare_while_waiting": False}
    if model:      # else the node's own choice (swarm_rules.choose_model)
        policy["model_path"] = model
    if coordination == "onboard":   # every drone applies the rounds to its own replica
        policy.update(coordination="onboard", scenario=scenario, world_seed=seed,
                      round_deadline_s=deadline, chaining=chaining,
                      wait_for_publishers=len(ids))
        if order:
            raise ValueError("launch argument 'decision_order' with coordination:=onboard: "
                             "set it in the scenario file (every drone reads that file)")
    for uid in ids:
        actions.append(Node(
            package="uav_policy_node", executable="policy_node", namespace=f"uav{uid}",
            output="screen",
            parameters=[*la.params_files(_config("policy.yaml"), extra), {"uav_id": uid, **policy}],
            on_exit=Shutdown(reason=f"the policy node of UAV {uid} exited")))
    if bag:
        actions.append(Node(package="uav_coverage_sim", executable="recorder_node",
                            output="screen",
                            parameters=[*la.params_files(_config("recorder.yaml"), extra),
                                        {"bag_path": bag}]))
    return actions


def generate_launch_description():
    from uav_coverage_core.swarm_rules import SIM_DEADLINE_S

    return LaunchDescription([
        DeclareLaunchArgument("scenario", description="scenario YAML file to fly, or the name "
                              "of one installed in share/uav_coverage_bringup/scenarios"),
        DeclareLaunchArgument("backend", default_value="greedy",
                              description="policy backend of every UAV: greedy, random, onnx, ..."),
        DeclareLaunchArgument("model_path", default_value="",
                              description="student model (.onnx) of backend onnx; empty: "
                                          "$UAV_COVERAGE_STUDENT_MODEL if set, else the one "
                                          "installed in share/uav_policy_node/models"),
        DeclareLaunchArgument("intent_deadline_s", default_value=str(SIM_DEADLINE_S),
                              description="[s] the simulator's intent deadline; the policy "
                                          "nodes wait half of it for the UAVs ahead"),
        DeclareLaunchArgument("step_period_s", default_value="0.0",
                              description="[s] least time between two steps; 0: as fast as "
                                          "the rounds close"),
        DeclareLaunchArgument("seed", default_value="-1",
                              description="seed of the starts and dynamic obstacles; -1: the "
                                          "scenario's"),
        DeclareLaunchArgument("chaining", default_value="waves",
                              description="waves: a UAV waits only for those whose claims can "
                                          "change its decision; strict: for all before it"),
        DeclareLaunchArgument("decision_order", default_value="",
                              description="who decides first each step: id or waves; empty: "
                                          "the scenario's"),
        DeclareLaunchArgument("coordination", default_value="ground",
                              description="ground: the simulator runs every round; onboard: "
                                          "every drone applies the rounds to its own replica, "
                                          "the simulator only observes (docs/onboard.md)"),
        DeclareLaunchArgument("params_file", default_value="",
                              description="a parameter YAML applied to every node on top of "
                                          "params/<node>.yaml; empty: none"),
        DeclareLaunchArgument("bag", default_value="",
                              description="record into this new bag folder; empty: no bag"),
        OpaqueFunction(function=_swarm),
    ])
