"""The student network cut at its pooled spatial features (``features.onnx_split``, issue 14):
the two parts give the whole network's q bit for bit on flown decisions, the policy runs
them, its decisions ahead of the claims (``prepare``) change nothing, and a graph without a
clean cut is left whole."""
from __future__ import annotations

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import TensorProto, helper

from uav_coverage_tools.bench.common import repo_root
from uav_coverage_core.features.encoder import encode
from uav_coverage_core.features.onnx_io import INPUT_NAMES
from uav_coverage_core.features.onnx_split import _fields, split_spatial
from uav_coverage_core.planners.student import StudentModelError, StudentPlanner
from uav_coverage_core.scenario.model import Scenario, UavSpec
from uav_coverage_core.world.world import World

MODEL = repo_root() / "models" / "student.onnx"


@pytest.fixture(scope="module")
def student():
    try:
        return StudentPlanner(MODEL, watch=False)
    except StudentModelError as e:     # a shipped model that does not fit: a failure
        pytest.fail(f"the shipped student does not load: {e}")


def _decisions(steps: int = 6):
    """(snapshot, uav, claims) of a short mission with obstacles, claims growing per UAV."""
    uavs = tuple(UavSpec(i, 1 + i % 3, (3 + 5 * i, 2 + 3 * i)) for i in range(4))
    world = World(Scenario("split", 2, 26, 19, uavs, max_steps=40,
                           static_obstacles=((6, 6), (7, 6), (14, 12))))
    rng = np.random.default_rng(4)
    for _ in range(steps):
        snap = world.snapshot()
        claimed = {}
        for uid in snap.order:
            yield snap, uid, dict(claimed)
            cells = snap.actions(uid)
            claimed[uid] = cells[int(rng.integers(len(cells)))]
        world.apply(claimed)


def test_the_parts_give_the_whole_networks_q_bit_for_bit(student):
    data = MODEL.read_bytes()
    cut = split_spatial(data)
    assert cut is not None and cut.pooled
    whole = ort.InferenceSession(data, providers=["CPUExecutionProvider"])
    spatial, head = (ort.InferenceSession(b, providers=["CPUExecutionProvider"])
                     for b in (cut.spatial, cut.head))
    assert [i.name for i in spatial.get_inputs()] == ["spatial"]
    assert "spatial" not in [i.name for i in head.get_inputs()]
    assert student._parts is not None
    n = 0
    for snap, uid, claimed in _decisions():
        f = encode(snap, uid, claimed, np.arange(len(snap.actions(uid)), dtype=float))
        feeds = {name: getattr(f, name)[None] for name in INPUT_NAMES}
        want = whole.run(["q"], feeds)[0]
        pooled = spatial.run(None, {"spatial": feeds["spatial"]})[0]
        got = head.run(["q"], {i.name: pooled if i.name == cut.pooled else feeds[i.name]
                               for i in head.get_inputs()})[0]
        assert got.tobytes() == want.tobytes()
        assert student._split_q(student._parts, feeds, None).tobytes() == want.tobytes()
        n += 1
    assert n == 24


def test_prepared_decisions_equal_unprepared_ones_and_reuse_the_pooled_features(student):
    calls = []
    run = student._parts[0].run
    for snap, uid, claimed in _decisions(3):
        student.reset()
        plain = student.score(snap, uid, claimed)
        student.reset()
        student.prepare(snap, uid)
        calls.clear()
        student._parts = (_Counting(student._parts[0], calls),) + student._parts[1:]
        try:
            ahead = student.score(snap, uid, claimed)
            again = student.score(snap, uid, claimed)     # a decision again: still kept
        finally:
            student._parts = (student._parts[0].inner,) + student._parts[1:]
        assert calls == []                                # the spatial part ran in prepare
        assert ahead == plain and again == plain
    assert student._parts[0].run == run


class _Counting:
    def __init__(self, inner, calls):
        self.inner, self.calls = inner, calls

    def run(self, *args):
        self.calls.append(args)
        return self.inner.run(*args)


def _tiny(pool_reads_agents: bool) -> bytes:
    """A graph ``q = sum(actions) + mean(spatial (+ agents))``, or without a ReduceMean."""
    f = TensorProto.FLOAT
    ins = [helper.make_tensor_value_info("spatial", f, ["b", 6, "g", "g"]),
           helper.make_tensor_value_info("agents", f, ["b", 6, "g", "g"]),
           helper.make_tensor_value_info("actions", f, ["b", "k"])]
    pooled_in = "mixed" if pool_reads_agents else "spatial"
    nodes = [helper.make_node("Add", ["spatial", "agents"], ["mixed"])] * pool_reads_agents
    nodes += [helper.make_node("ReduceMean", [pooled_in], ["pooled"], axes=[1, 2, 3],
                               keepdims=0),
              helper.make_node("Unsqueeze", ["pooled", "one"], ["col"]),
              helper.make_node("Add", ["actions", "col"], ["q"])]
    graph = helper.make_graph(
        nodes, "tiny", ins, [helper.make_tensor_value_info("q", f, ["b", "k"])],
        initializer=[helper.make_tensor("one", TensorProto.INT64, [1], [1])],
        value_info=[helper.make_tensor_value_info("pooled", f, ["b"])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    return model.SerializeToString()


def test_a_graph_is_cut_only_where_the_pooling_reads_spatial_alone():
    data = _tiny(False)
    assert b"".join(raw for _, _, raw in _fields(data)) == data    # fields kept byte for byte
    cut = split_spatial(data)
    assert cut is not None and cut.pooled == "pooled"
    onnx.checker.check_model(onnx.load_from_string(cut.head))
    rng = np.random.default_rng(1)
    feeds = {"spatial": rng.random((2, 6, 4, 4), dtype=np.float32),
             "agents": rng.random((2, 6, 4, 4), dtype=np.float32),
             "actions": rng.random((2, 3), dtype=np.float32)}
    whole = ort.InferenceSession(data, providers=["CPUExecutionProvider"])
    first = ort.InferenceSession(cut.spatial, providers=["CPUExecutionProvider"])
    head = ort.InferenceSession(cut.head, providers=["CPUExecutionProvider"])
    pooled = first.run(None, {"spatial": feeds["spatial"]})[0]
    got = head.run(["q"], {"actions": feeds["actions"], "pooled": pooled})[0]
    assert np.array_equal(got, whole.run(["q"], feeds)[0])
    assert split_spatial(_tiny(True)) is None        # the pooling reads agents too
    assert split_spatial(b"") is None                # no graph at all
