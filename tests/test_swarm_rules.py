"""The rules the simulator, the deciding nodes, the launch file and the runner share, each in
``uav_coverage_core.swarm_rules``: the nodes declare their deadlines from it, the runner
starts the nodes with them, the model file is chosen in one order, the UAV ids include joins."""
import importlib
from pathlib import Path

import pytest

from uav_coverage_core import swarm_rules
from uav_coverage_tools.runner.ros_mission import RosMission
from uav_coverage_core.scenario.loader import scenario_from_dict
from uav_coverage_core.swarm_rules import (CHAIN_WAIT_S, DEADLINE_RANGE_S, MODEL_ENV, SIM_DEADLINE_S,
                                           chain_wait_s, choose_model, mission_uav_ids)


def declared(module: str) -> dict:
    return {p.name: p for p in importlib.import_module(module).PARAMS}


def test_the_nodes_declare_the_deadlines_of_the_core():
    sim = declared("uav_coverage_sim.sim_params")["intent_deadline_s"]
    assert (sim.default, sim.lo, sim.hi) == (SIM_DEADLINE_S, *DEADLINE_RANGE_S)
    for module in ("uav_policy_node.policy_node", "llm_teacher_node.params"):
        assert declared(module)["intent_deadline_s"].default == CHAIN_WAIT_S == SIM_DEADLINE_S / 2


def test_the_runner_starts_the_deciding_nodes_with_half_the_simulators_deadline(tmp_path,
                                                                                 monkeypatch):
    started = {}
    mission = RosMission(tmp_path / "s.yaml", tmp_path / "run", uav_ids=(0,), deadline_s=3.0)
    monkeypatch.setattr(mission, "min_separation", lambda: 1.0)
    monkeypatch.setattr(mission, "_start", lambda name, pkg, exe, namespace="", params=None:
                        started.setdefault(name, params))
    mission.start_policy(0)
    mission.start_teacher()
    assert started["uav0"]["intent_deadline_s"] == started["teacher"]["intent_deadline_s"] \
        == chain_wait_s(3.0) == 1.5


def test_the_model_file_is_the_given_then_the_environments_then_the_installed(tmp_path,
                                                                             monkeypatch):
    monkeypatch.delenv(MODEL_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    assert choose_model("a.onnx", "inst.onnx") == Path("a.onnx")
    assert choose_model("", "inst.onnx") == Path("inst.onnx")
    assert choose_model(None, "") == swarm_rules.checkout_model()
    monkeypatch.setenv(MODEL_ENV, "env.onnx")
    assert choose_model("", "inst.onnx") == Path("env.onnx")
    assert choose_model("a.onnx", "inst.onnx") == Path("a.onnx")


def test_the_checkout_model_is_the_working_folders_when_it_has_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert swarm_rules.checkout_model() != tmp_path / "models" / "student.onnx"
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "student.onnx").write_bytes(b"x")
    assert swarm_rules.checkout_model() == tmp_path / "models" / "student.onnx"


@pytest.mark.parametrize("events, ids", [([], [2, 5]),
                                         ([{"step": 3, "join": {"id": 0, "radius": 1}}],
                                          [0, 2, 5])])
def test_mission_uav_ids_are_the_team_and_its_joins_ascending(events, ids):
    sc = scenario_from_dict({"grid": {"width": 8, "height": 8}, "events": events,
                             "uavs": [{"id": 5, "radius": 1}, {"id": 2, "radius": 1}]})
    assert mission_uav_ids(sc) == ids
