"""The launch files' structure, read without ROS's ``launch`` (not installable here): each file
of ``uav_coverage_bringup`` is run against small stand-ins of ``launch`` / ``launch_ros`` /
``ament_index_python`` that record what it asks for. They check what it declares (node names,
required nodes, arguments reaching the nodes' parameters, bad arguments named), not how launch
runs it; the runner's own behaviour is held by the process tests."""
import importlib.util
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "src" / "uav_coverage_bringup" / "launch"
SWARM_ARGS = {"scenario": "", "backend": "onnx", "intent_deadline_s": "1.0", "bag": "",
              "model_path": "/m/student.onnx", "step_period_s": "0.0", "seed": "-1",
              "chaining": "waves", "decision_order": "", "params_file": "",
              "coordination": "ground"}


class Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class Config(Recorded):
    values: dict = {}

    def perform(self, context):
        return self.values[self.args[0]]


@pytest.fixture
def share(tmp_path):
    """An installed share/uav_coverage_bringup with one scenario, demo.yaml."""
    root = tmp_path / "share" / "uav_coverage_bringup"
    (root / "scenarios").mkdir(parents=True)
    (root / "scenarios" / "demo.yaml").write_text(
        "name: d\nseed: 1\ngrid: {width: 6, height: 6}\nuavs:\n  - {id: 5, radius: 1}\n")
    return root


@pytest.fixture
def load(monkeypatch, share):
    mods = {name: types.ModuleType(name) for name in
            ("launch", "launch.actions", "launch.substitutions", "launch_ros",
             "launch_ros.actions", "ament_index_python", "ament_index_python.packages")}
    mods["launch"].LaunchDescription = Recorded
    for attr in ("DeclareLaunchArgument", "OpaqueFunction", "Shutdown"):
        setattr(mods["launch.actions"], attr, type(attr, (Recorded,), {}))
    mods["launch.substitutions"].LaunchConfiguration = Config
    mods["launch_ros.actions"].Node = type("Node", (Recorded,), {})
    mods["ament_index_python.packages"].get_package_share_directory = \
        lambda pkg: str(share.parent / pkg)
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)

    def load_file(name):
        spec = importlib.util.spec_from_file_location(name.replace(".", "_"), LAUNCH / name)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    return load_file


@pytest.fixture
def launch_file(load, tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text("name: l\nseed: 1\ngrid: {width: 6, height: 6}\nuavs:\n"
                  "  - {id: 0, radius: 1}\n  - {id: 2, radius: 1}\n")
    Config.values = {**SWARM_ARGS, "scenario": str(sc)}
    return load("swarm.launch.py")


def declared(module) -> dict:
    decl = module.generate_launch_description()
    return {a.args[0]: a.kwargs.get("default_value") for a in decl.args[0]
            if type(a).__name__ == "DeclareLaunchArgument"}


def test_nodes_keep_their_names_and_the_swarm_is_required(launch_file):
    assert set(SWARM_ARGS) == set(declared(launch_file))
    nodes = launch_file._swarm(context=None)
    assert all("name" not in n.kwargs for n in nodes)       # no renaming of every node
    sim, *policies = nodes
    assert sim.kwargs["executable"] == "sim_node"
    assert [p.kwargs["namespace"] for p in policies] == ["uav0", "uav2"]
    for n in nodes:
        assert type(n.kwargs["on_exit"]).__name__ == "Shutdown"
    for p in policies:
        params = p.kwargs["parameters"][-1]
        assert params["model_path"] == "/m/student.onnx" and params["backend"] == "onnx"
        assert p.kwargs["parameters"][0].endswith("uav_coverage_bringup/params/policy.yaml")


def test_the_arguments_reach_the_simulator(launch_file, tmp_path):
    more = tmp_path / "more.yaml"
    more.write_text("/**:\n  ros__parameters: {}\n")
    Config.values.update(step_period_s="0.25", seed="9", chaining="strict",
                         decision_order="waves", params_file=str(more))
    sim, *policies = launch_file._swarm(context=None)
    files, params = sim.kwargs["parameters"][:-1], sim.kwargs["parameters"][-1]
    assert files[0].endswith("params/sim.yaml") and files[1] == str(more.resolve())
    assert (params["step_period_s"], params["seed"], params["chaining"],
            params["decision_order"]) == (0.25, 9, "strict", "waves")
    assert all(p.kwargs["parameters"][1] == str(more.resolve()) for p in policies)


def test_onboard_coordination_gives_every_drone_the_world_it_replicates(launch_file):
    Config.values.update(coordination="onboard", seed="9", intent_deadline_s="2.0")
    sim, *policies = launch_file._swarm(context=None)
    assert sim.kwargs["parameters"][-1]["coordination"] == "onboard"
    for p in policies:
        params = p.kwargs["parameters"][-1]
        assert params["coordination"] == "onboard" and params["world_seed"] == 9
        assert params["scenario"] == sim.kwargs["parameters"][-1]["scenario"]
        assert params["round_deadline_s"] == 2.0 and params["wait_for_publishers"] == 2
    Config.values["decision_order"] = "waves"
    with pytest.raises(ValueError, match="set it in the scenario file"):
        launch_file._swarm(context=None)


def test_an_installed_scenario_is_found_by_name_from_any_folder(launch_file, share,
                                                                 monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    Config.values["scenario"] = "demo.yaml"
    sim, *policies = launch_file._swarm(context=None)
    assert sim.kwargs["parameters"][-1]["scenario"] == str(share / "scenarios" / "demo.yaml")
    assert [p.kwargs["namespace"] for p in policies] == ["uav5"]


def test_the_shared_rules_come_from_the_core(launch_file, tmp_path):
    """The deadline's default, the policy nodes' wait and the UAV ids (joins included) are
    those ``uav_coverage_core.swarm_rules`` gives the runner too."""
    from uav_coverage_core.scenario.loader import load_scenario
    from uav_coverage_core.swarm_rules import SIM_DEADLINE_S, chain_wait_s, mission_uav_ids

    assert float(declared(launch_file)["intent_deadline_s"]) == SIM_DEADLINE_S
    sc = tmp_path / "j.yaml"
    sc.write_text("name: j\nseed: 1\ngrid: {width: 6, height: 6}\nuavs:\n"
                  "  - {id: 3, radius: 1}\nevents:\n  - {step: 2, join: {id: 1, radius: 1}}\n")
    Config.values.update(scenario=str(sc), intent_deadline_s="3.0")
    sim, *policies = launch_file._swarm(context=None)
    assert sim.kwargs["parameters"][-1]["intent_deadline_s"] == 3.0
    assert [p.kwargs["parameters"][-1]["uav_id"] for p in policies] == \
        mission_uav_ids(load_scenario(sc)) == [1, 3]
    assert {p.kwargs["parameters"][-1]["intent_deadline_s"] for p in policies} == \
        {chain_wait_s(3.0)}


def test_an_empty_model_path_leaves_the_installed_student(launch_file):
    Config.values["model_path"] = ""
    policies = launch_file._swarm(context=None)[1:]
    assert all("model_path" not in p.kwargs["parameters"][-1] for p in policies)


@pytest.mark.parametrize("arg,value,match", [
    ("intent_deadline_s", "abc", "launch argument 'intent_deadline_s' = 'abc' must be a number"),
    ("seed", "1.5", "launch argument 'seed' = '1.5' must be a whole number, e.g. seed:=7"),
    ("chaining", "loose", "launch argument 'chaining' = 'loose' must be one of 'waves'"),
    ("scenario", "nowhere.yaml", "launch argument 'scenario' = 'nowhere.yaml': no such file"),
    ("params_file", "/no/such.yaml", "launch argument 'params_file' = '/no/such.yaml'")])
def test_a_bad_argument_is_named(launch_file, arg, value, match):
    Config.values[arg] = value
    with pytest.raises(ValueError, match=match):
        launch_file._swarm(context=None)


def test_one_drone_its_policy_node_and_its_bridge(load):
    drone = load("drone.launch.py")
    assert {"uav_id", "namespace", "backend", "model_path", "connection",
            "params_file", "intent_deadline_s"} == set(declared(drone))
    from uav_coverage_core.swarm_rules import CHAIN_WAIT_S

    Config.values = {**{k: v or "" for k, v in declared(drone).items()}, "uav_id": "4"}
    (policy,) = drone._drone(context=None)
    params = policy.kwargs["parameters"][-1]
    assert policy.kwargs["namespace"] == "uav4" and params["uav_id"] == 4
    assert params["backend"] == "onnx" and params["intent_deadline_s"] == CHAIN_WAIT_S
    assert "model_path" not in params
    Config.values.update(connection="udpout:127.0.0.1:14560", namespace="north/d4",
                         model_path="/m/s.onnx")
    policy, bridge = drone._drone(context=None)
    assert bridge.kwargs["executable"] == "bridge_node"
    assert bridge.kwargs["namespace"] == policy.kwargs["namespace"] == "north/d4"
    assert bridge.kwargs["parameters"][-1] == {"uav_id": 4,
                                               "connection": "udpout:127.0.0.1:14560"}
    assert policy.kwargs["parameters"][-1]["model_path"] == "/m/s.onnx"
    Config.values["uav_id"] = "-1"
    with pytest.raises(ValueError, match="'uav_id' = -1 must be 0 or more"):
        drone._drone(context=None)


def test_the_ground_side_waits_for_every_uav_and_its_recorder(load, share):
    ground = load("ground.launch.py")
    Config.values = {**{k: v or "" for k, v in declared(ground).items()},
                     "scenario": "demo.yaml", "bag": "/tmp/b"}
    sim, recorder = ground._ground(context=None)
    params = sim.kwargs["parameters"][-1]
    assert params["scenario"] == str(share / "scenarios" / "demo.yaml")
    assert params["wait_for_subscribers"] == 1 + 1        # its one UAV and the recorder
    assert recorder.kwargs["executable"] == "recorder_node"
    assert recorder.kwargs["parameters"][-1] == {"bag_path": "/tmp/b"}
    Config.values.update(bag="", wait_for_uavs="3")
    (sim,) = ground._ground(context=None)
    assert sim.kwargs["parameters"][-1]["wait_for_subscribers"] == 3
