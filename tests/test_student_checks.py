"""Issue 15, item 7: a bad student model is refused at load (the core's ``StudentModelError``,
the policy node gets it too) and by ``uav-coverage run --policy student`` (headless and
``--ros``) with one line and exit 2, before any folder or process exists.

The models are tiny ONNX graphs built here with ``onnx.helper`` (the six inputs of
``features.onnx_io``): ``q`` = the mean of each candidate's features, shape (batch, actions),
or a wrong one, (batch, 15), that used to load and crash at the first decision. Issue 25, item
8: the shipped student with every weight NaN (or every ``q`` scaled far past 0..1) has the right
shapes and loads, and is refused by its first decision's values.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from uav_coverage_core.features import FEATURE_VERSION
from uav_coverage_core.planners.student import StudentModelError, StudentPlanner
from cli_helpers import run_cli as cli
from onnx_helpers import save_tiny_model

SCENARIO = """\
name: student-checks
grid: {width: 10, height: 8}
max_steps: 20
uavs:
  - {id: 0, radius: 1, start: [0, 0]}
  - {id: 1, radius: 2}
"""
DTYPES = {"float32": TensorProto.FLOAT, "bool": TensorProto.BOOL}


def tiny_model(path: Path, axis: int = 2, version=FEATURE_VERSION, out_name: str = "q") -> Path:
    """A model with the right inputs; ``q`` averages ``actions`` over ``axis`` (2: the right
    (batch, actions) shape; 1: (batch, 15))."""
    axes = helper.make_tensor("axes", TensorProto.INT64, [1], [axis])
    node = helper.make_node("ReduceMean", ["actions", "axes"], [out_name], keepdims=0)
    shape = ("batch", "actions") if axis == 2 else ("batch", 15)
    return save_tiny_model(path, node, [axes], out_name, shape, version)


SHIPPED = Path(__file__).resolve().parents[1] / "models" / "student.onnx"


def broken_student(path: Path, value: float) -> Path:
    """The shipped student with every float weight set to ``value`` (NaN: what the hostile
    probe flew for 300 steps)."""
    from onnx import numpy_helper

    model = onnx.load(str(SHIPPED))
    for init in model.graph.initializer:
        if init.data_type == TensorProto.FLOAT:
            arr = numpy_helper.to_array(init)
            init.CopyFrom(numpy_helper.from_array(np.full_like(arr, value), init.name))
    onnx.save(model, str(path))
    return path


def scaled_student(path: Path, factor: float) -> Path:
    """The shipped student with its ``q`` multiplied by ``factor`` (finite, far out of 0..1)."""
    model = onnx.load(str(SHIPPED))
    for node in model.graph.node:
        node.output[:] = ["q_unscaled" if o == "q" else o for o in node.output]
    model.graph.initializer.append(helper.make_tensor("q_factor", TensorProto.FLOAT, [],
                                                      [factor]))
    model.graph.node.append(helper.make_node("Mul", ["q_unscaled", "q_factor"], ["q"]))
    onnx.save(model, str(path))
    return path


def undeclared_wrong_shape(path: Path) -> Path:
    """Right names and a declared (batch, actions) output that really is (batch, 15):
    only the probe run at load sees it."""
    model = onnx.load(str(tiny_model(path, axis=1)))
    out = model.graph.output[0]
    out.type.tensor_type.shape.ClearField("dim")
    for d in ("batch", "actions"):
        out.type.tensor_type.shape.dim.add().dim_param = d
    onnx.save(model, str(path))
    return path


@pytest.fixture
def models(tmp_path):
    good = tiny_model(tmp_path / "good.onnx")
    data = good.read_bytes()
    (tmp_path / "empty.onnx").write_bytes(b"")
    (tmp_path / "truncated.onnx").write_bytes(data[: len(data) // 2])
    (tmp_path / "random.onnx").write_bytes(np.random.default_rng(0).bytes(4096))
    (tmp_path / "folder.onnx").mkdir()
    tiny_model(tmp_path / "version.onnx", version=FEATURE_VERSION + 7)
    tiny_model(tmp_path / "shape.onnx", axis=1)
    undeclared_wrong_shape(tmp_path / "probe.onnx")
    broken_student(tmp_path / "nan.onnx", float("nan"))
    scaled_student(tmp_path / "huge.onnx", 100.0)
    return tmp_path


BAD = {  # file -> what the one line must say
    "missing.onnx": "not found",
    "empty.onnx": "is empty",
    "truncated.onnx": "corrupt",
    "random.onnx": "corrupt",
    "folder.onnx": "is a directory",
    "version.onnx": "feature version",
    "shape.onnx": "output 'q'",
    "probe.onnx": "on a probe",
    "nan.onnx": "not finite",
    "huge.onnx": "far outside the scaled Q range",
}
AT_FIRST_DECISION = ("nan.onnx", "huge.onnx")   # they load: the first decision refuses them


def test_a_good_tiny_model_loads_and_scores(models):
    from uav_coverage_core.planners.base import decide_team
    from uav_coverage_core.scenario.model import Scenario, UavSpec
    from uav_coverage_core.world.world import World

    planner = StudentPlanner(models / "good.onnx", watch=False)
    world = World(Scenario("s", 0, 10, 8, (UavSpec(0, 1), UavSpec(1, 2))))
    assert set(decide_team(planner, world.snapshot())) == {0, 1}


@pytest.mark.parametrize("name", sorted(set(BAD) - set(AT_FIRST_DECISION)))
def test_the_core_refuses_each_bad_model_at_load(models, name):
    with pytest.raises(StudentModelError) as e:
        StudentPlanner(models / name, watch=False)
    msg = str(e.value)
    assert name in msg and BAD[name] in msg and "\n" not in msg




@pytest.mark.parametrize("name", AT_FIRST_DECISION)
def test_a_model_that_loads_is_refused_by_its_first_decision(models, name):
    from uav_coverage_core.planners.student_probe import first_decision_problem

    problem = first_decision_problem(StudentPlanner(models / name, watch=False))
    assert BAD[name] in problem and "\n" not in problem
    assert first_decision_problem(StudentPlanner(SHIPPED, watch=False)) == ""
    assert first_decision_problem(StudentPlanner(models / "good.onnx", watch=False)) == ""


@pytest.mark.parametrize("ros", [False, True], ids=["headless", "ros"])
@pytest.mark.parametrize("name", ["missing.onnx", "folder.onnx", "truncated.onnx", "shape.onnx",
                                  "probe.onnx", "nan.onnx", "huge.onnx"])
def test_run_refuses_a_bad_model_before_anything_starts(models, tmp_path, name, ros):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "out"
    proc = cli("run", "--scenario", scenario, "--policy", "student", "--out", out, "--quiet",
               *(["--ros"] if ros else []),
               env={"UAV_COVERAGE_STUDENT_MODEL": str(models / name)})
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and BAD[name] in lines[0] and "Traceback" not in proc.stderr
    assert not out.exists()          # nothing half-written, no node started


def test_run_flies_a_good_model(models, tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(SCENARIO)
    proc = cli("run", "--scenario", scenario, "--policy", "student", "--out", tmp_path / "o",
               "--quiet", env={"UAV_COVERAGE_STUDENT_MODEL": str(models / "good.onnx")})
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "o" / "summary.json").is_file()
