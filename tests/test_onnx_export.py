"""ONNX export of the student network and the onboard runtime (``StudentPlanner``).

One export per session (module fixture, into a tmp dir): the file is one self-contained file
of at most 3 MB with its metadata; ONNX Runtime matches torch to 1e-4 on shapes the export
example never had; the planner (numpy + onnxruntime only) scores what the network says,
refuses a wrong feature version, a missing and a corrupt file naming the file, and reloads a
replaced file while running.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from onnx import numpy_helper

from uav_coverage_core.features import FEATURE_VERSION, collate, encode
from uav_coverage_core.features.onnx_io import (INPUT_NAMES, META_FEATURE_VERSION,
                                                META_MODEL_CONFIG, META_TRAINING_DATA,
                                                ONNX_INPUTS, ONNX_OUTPUTS)
from uav_coverage_tools.learning.export import (example_inputs, export_onnx, read_metadata,
                                               set_metadata, torch_reference)
from uav_coverage_tools.learning.model import ModelConfig, StudentNet
from uav_coverage_core.planners.base import decide_team
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_core.planners.student import (MODEL_ENV, StudentModelError, StudentPlanner,
                                                default_model_path)
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.world import World

torch.set_num_threads(1)
SUMMARY = {"episodes": 3, "samples": 120, "teacher": "unit-test"}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """(model, path): a network whose BatchNorm statistics are not the defaults, exported."""
    torch.manual_seed(0)
    model = StudentNet(ModelConfig())
    model.train()
    with torch.no_grad():
        for s in range(3):                       # move the BatchNorm running statistics
            model(*example_inputs(4, 3, 6, 16, seed=s))
        model.head[-1].bias.fill_(0.4871)        # outputs inside [0, 1]: clipping is visible
    out = tmp_path_factory.mktemp("onnx") / "student.onnx"
    export_onnx(model, out, SUMMARY)
    return model.eval(), out


def _world_snapshot(seed=0):
    world = World(Scenario("e", seed, 18, 14, tuple(UavSpec(i, 1 + i % 3) for i in range(4)),
                           static_obstacles=((3, 3), (9, 7), (10, 7))))
    world.apply({i: world.actions(i)[-1] for i in world.decision_order()})
    return world.snapshot()


def test_one_file_under_3mb_with_metadata(exported):
    model, path = exported
    assert sorted(os.listdir(path.parent)) == ["student.onnx"]       # no .data, no temp file
    assert path.stat().st_size <= 3_000_000
    proto = onnx.load(str(path), load_external_data=False)
    assert all(init.data_location != onnx.TensorProto.EXTERNAL for init in proto.graph.initializer)
    meta = read_metadata(path)
    assert meta[META_FEATURE_VERSION] == str(FEATURE_VERSION)
    assert json.loads(meta[META_TRAINING_DATA]) == SUMMARY
    assert ModelConfig.from_dict(json.loads(meta[META_MODEL_CONFIG])) == model.config


def test_names_types_and_dynamic_axes_follow_the_table(exported):
    sess = ort.InferenceSession(str(exported[1]))
    ins = sess.get_inputs()
    assert [i.name for i in ins] == [s.name for s in ONNX_INPUTS]
    assert [o.name for o in sess.get_outputs()] == [s.name for s in ONNX_OUTPUTS]
    for got, spec in zip(ins, ONNX_INPUTS):
        assert got.type == ("tensor(bool)" if spec.dtype == "bool" else "tensor(float)")
        for dim, want in zip(got.shape, spec.shape):
            assert isinstance(dim, str) if isinstance(want, str) else dim == want, got


SHAPES = [(1, 1, 1, 8), (1, 8, 49, 35), (3, 2, 9, 20), (5, 7, 25, 33), (2, 4, 30, 11),
          (4, 3, 12, 27), (2, 6, 49, 8)]


@pytest.mark.parametrize("b,n,k,g", SHAPES)
def test_onnx_runtime_matches_torch(exported, b, n, k, g):
    model, path = exported
    sess = ort.InferenceSession(str(path))
    feeds = {name: t.numpy() for name, t in zip(INPUT_NAMES, example_inputs(b, n, k, g, seed=g))}
    got = sess.run(None, feeds)[0]
    ref = torch_reference(model, feeds)
    assert got.shape == (b, k)
    np.testing.assert_allclose(got, ref, atol=1e-4, rtol=0)


def test_planner_scores_are_the_networks_values(exported):
    model, path = exported
    planner = StudentPlanner(path)
    snap = _world_snapshot()
    claimed = {snap.order[0]: snap.actions(snap.order[0])[0]}
    uav = snap.order[1]
    values = planner.score(snap, uav, claimed)
    assert values.source == "student" and list(values.cells) == snap.actions(uav)
    # the training path on the same state (a fresh lane plan of the same snapshot), through
    # torch: same Q, clipped and x100
    batch = collate([encode(snap, uav, claimed, PlanTracker().costs(snap, uav))])
    ref = np.clip(torch_reference(model, batch.inputs())[0], 0, 1) * 100
    np.testing.assert_allclose(values.scores, ref, atol=1e-2)
    assert all(0.0 < s < 100.0 for s in values.scores) and np.ptp(values.scores) > 0
    decisions = decide_team(planner, snap)                # flies the chain without errors
    assert len({d.cell for d in decisions.values()}) == len(decisions)


def test_planner_session_is_single_threaded_without_spinning(exported):
    planner = StudentPlanner(exported[1])
    so = planner._options()
    assert so.intra_op_num_threads == 1
    assert so.get_session_config_entry("session.intra_op.allow_spinning") == "0"


def test_planner_refuses_missing_corrupt_and_wrong_version(exported, tmp_path):
    _, path = exported
    missing = tmp_path / "nope.onnx"
    with pytest.raises(StudentModelError, match="nope.onnx.*not found"):
        StudentPlanner(missing)
    corrupt = tmp_path / "corrupt.onnx"
    corrupt.write_bytes(path.read_bytes()[: path.stat().st_size // 3])
    with pytest.raises(StudentModelError, match="corrupt.onnx.*corrupt"):
        StudentPlanner(corrupt)
    garbage = tmp_path / "garbage.onnx"
    garbage.write_bytes(b"not a model at all" * 50)
    with pytest.raises(StudentModelError, match="garbage.onnx"):
        StudentPlanner(garbage)
    proto = onnx.load(str(path))
    set_metadata(proto, {META_FEATURE_VERSION: str(FEATURE_VERSION + 1)})
    old = tmp_path / "old.onnx"
    onnx.save(proto, str(old))
    with pytest.raises(StudentModelError,
                       match=rf"old.onnx.*feature version '{FEATURE_VERSION + 1}'"):
        StudentPlanner(old)


def _shifted_copy(path, dst, shift):
    """The same model with the last head bias raised by ``shift`` (scaled Q)."""
    proto = onnx.load(str(path))
    inits = {i.name: i for i in proto.graph.initializer}
    # (the exporter shares an initializer between equal constants: the fixture's bias value
    # is chosen to equal no other constant)
    name = next(n for n in inits if n.endswith("bias") and "head" in n
                and numpy_helper.to_array(inits[n]).shape == (1,))
    arr = numpy_helper.to_array(inits[name]) + np.float32(shift)
    inits[name].CopyFrom(numpy_helper.from_array(arr, name))
    onnx.save(proto, str(dst))


def test_planner_reloads_a_replaced_file(exported, tmp_path):
    _, path = exported
    live = tmp_path / "student.onnx"
    live.write_bytes(path.read_bytes())
    planner = StudentPlanner(live)
    snap = _world_snapshot(1)
    uav = snap.order[0]
    before = planner.q_values(StudentPlanner.encode_inputs(snap, uav, {})[0])
    _shifted_copy(path, tmp_path / "new.onnx", 0.25)
    os.replace(tmp_path / "new.onnx", live)                  # replaced while running
    planner.score(snap, uav, {})
    assert planner.reloads == 1 and planner.last_reload_error is None
    after = planner.q_values(StudentPlanner.encode_inputs(snap, uav, {})[0])
    np.testing.assert_allclose(after, before + 0.25, atol=1e-5)
    # a broken replacement is reported and the model in use is kept
    (tmp_path / "bad.onnx").write_bytes(b"\x00" * 100)
    os.replace(tmp_path / "bad.onnx", live)
    planner.score(snap, uav, {})
    assert planner.reloads == 1 and "student.onnx" in planner.last_reload_error
    np.testing.assert_allclose(planner.q_values(StudentPlanner.encode_inputs(snap, uav, {})[0]),
                               after, atol=1e-6)
    live.unlink()                                            # gone: keep flying on the old one
    assert len(planner.score(snap, uav, {}).scores) == after.shape[1]
    assert "student.onnx" in planner.last_reload_error
    _shifted_copy(path, live, 0.0)                           # back: the original values
    planner.score(snap, uav, {})
    assert planner.reloads == 2 and planner.last_reload_error is None
    np.testing.assert_allclose(planner.q_values(StudentPlanner.encode_inputs(snap, uav, {})[0]),
                               before, atol=1e-6)


def test_default_model_path(exported, tmp_path, monkeypatch):
    monkeypatch.setenv(MODEL_ENV, str(exported[1]))
    assert StudentPlanner().model_path == exported[1]
    monkeypatch.delenv(MODEL_ENV)
    monkeypatch.chdir(tmp_path)
    assert default_model_path().parts[-2:] == ("models", "student.onnx")
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "student.onnx").write_bytes(exported[1].read_bytes())
    assert default_model_path() == tmp_path / "models" / "student.onnx"
    assert StudentPlanner().model_path == tmp_path / "models" / "student.onnx"


def test_runtime_imports_neither_torch_nor_onnx():
    code = ("import sys, uav_coverage_core.planners.student, uav_coverage_core.features; "
            "print(sorted(m for m in ('torch', 'onnx', 'onnxscript') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ}, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
