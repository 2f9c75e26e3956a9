"""The launch file's structure, read without ROS's ``launch`` (not installable here): the file
is run against small stand-ins of ``launch`` / ``launch_ros`` that record what it asks for.
They check what it declares (node names, required nodes, the model argument, a bad argument
named), not how launch runs it; the runner's own behaviour is held by the process tests."""
import importlib.util
import sys
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "src" / "uav_coverage_bringup" / "launch" / "swarm.launch.py"


class Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class Config(Recorded):
    values: dict = {}

    def perform(self, context):
        return self.values[self.args[0]]


@pytest.fixture
def launch_file(monkeypatch, tmp_path):
    mods = {name: types.ModuleType(name) for name in
            ("launch", "launch.actions", "launch.substitutions", "launch_ros",
             "launch_ros.actions")}
    mods["launch"].LaunchDescription = Recorded
    for attr in ("DeclareLaunchArgument", "OpaqueFunction", "Shutdown"):
        setattr(mods["launch.actions"], attr, type(attr, (Recorded,), {}))
    mods["launch.substitutions"].LaunchConfiguration = Config
    mods["launch_ros.actions"].Node = type("Node", (Recorded,), {})
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location("swarm_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    monkeypatch.setattr(module, "_config", lambda pkg, name: f"/share/{pkg}/config/{name}")
    sc = tmp_path / "s.yaml"
    sc.write_text("name: l\nseed: 1\ngrid: {width: 6, height: 6}\nuavs:\n"
                  "  - {id: 0, radius: 1}\n  - {id: 2, radius: 1}\n")
    Config.values = {"scenario": str(sc), "backend": "onnx", "intent_deadline_s": "1.0",
                     "bag": "", "model_path": "/m/student.onnx"}
    return module


def test_nodes_keep_their_names_and_the_swarm_is_required(launch_file):
    decl = launch_file.generate_launch_description()
    args = {a.args[0] for a in decl.args[0] if type(a).__name__ == "DeclareLaunchArgument"}
    assert {"scenario", "backend", "model_path", "intent_deadline_s", "bag"} <= args
    nodes = launch_file._swarm(context=None)
    assert all("name" not in n.kwargs for n in nodes)       # no renaming of every node
    sim, *policies = nodes
    assert sim.kwargs["executable"] == "sim_node"
    assert [p.kwargs["namespace"] for p in policies] == ["uav0", "uav2"]
    for n in nodes:
        assert type(n.kwargs["on_exit"]).__name__ == "Shutdown"
    for p in policies:
        params = p.kwargs["parameters"][1]
        assert params["model_path"] == "/m/student.onnx" and params["backend"] == "onnx"


def test_the_shared_rules_come_from_the_core(launch_file, tmp_path):
    """The deadline's default, the policy nodes' wait and the UAV ids (joins included) are
    those ``uav_coverage_core.swarm_rules`` gives the runner too."""
    from uav_coverage_core.scenario.loader import load_scenario
    from uav_coverage_core.swarm_rules import SIM_DEADLINE_S, chain_wait_s, mission_uav_ids

    decl = launch_file.generate_launch_description()
    default = {a.args[0]: a.kwargs.get("default_value") for a in decl.args[0]
               if type(a).__name__ == "DeclareLaunchArgument"}["intent_deadline_s"]
    assert float(default) == SIM_DEADLINE_S
    sc = tmp_path / "j.yaml"
    sc.write_text("name: j\nseed: 1\ngrid: {width: 6, height: 6}\nuavs:\n"
                  "  - {id: 3, radius: 1}\nevents:\n  - {step: 2, join: {id: 1, radius: 1}}\n")
    Config.values.update(scenario=str(sc), intent_deadline_s="3.0")
    sim, *policies = launch_file._swarm(context=None)
    assert sim.kwargs["parameters"][1]["intent_deadline_s"] == 3.0
    assert [p.kwargs["parameters"][1]["uav_id"] for p in policies] == \
        mission_uav_ids(load_scenario(sc)) == [1, 3]
    assert {p.kwargs["parameters"][1]["intent_deadline_s"] for p in policies} == \
        {chain_wait_s(3.0)}


def test_an_empty_model_path_leaves_the_installed_student(launch_file):
    Config.values["model_path"] = ""
    policies = launch_file._swarm(context=None)[1:]
    assert all("model_path" not in p.kwargs["parameters"][1] for p in policies)


def test_a_bad_deadline_argument_is_named(launch_file):
    Config.values["intent_deadline_s"] = "abc"
    with pytest.raises(ValueError, match="launch argument 'intent_deadline_s' = 'abc'"):
        launch_file._swarm(context=None)
