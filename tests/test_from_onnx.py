"""An exported student back into torch (``learning.from_onnx``): the shipped model's weights,
loaded, give the network ONNX Runtime runs (eval mode), and ``train --init-onnx`` starts a
run from them (fine-tuning when the model's own run is gone)."""
from __future__ import annotations

import json

import numpy as np
import torch

from uav_coverage_tools.bench.common import repo_root
from uav_coverage_tools.cli.main import main
from uav_coverage_core.features.batch import collate
from uav_coverage_core.features.encoder import encode
from uav_coverage_tools.learning.from_onnx import load_onnx_student, onnx_state
from uav_coverage_tools.learning.model import batch_tensors
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_core.planners.student import StudentPlanner
from uav_coverage_tools.runner.collect import CollectConfig, collect
from uav_coverage_core.scenario.table3 import TABLE3
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.world import World

torch.set_num_threads(1)
MODEL = repo_root() / "models" / "student.onnx"


def _features():
    out = []
    for i, row in enumerate(TABLE3):
        world = World(row.scenario(i))
        snap, plan = snapshot_roundtrip(world.snapshot()), PlanTracker()
        out += [encode(snap, u, {}, plan.costs(snap, u)) for u in snap.order]
    return out


def test_loaded_weights_give_the_exported_network():
    feats = _features()
    by_g: dict[int, list] = {}
    for f in feats:
        by_g.setdefault(f.grid, []).append(f)
    net = load_onnx_student(MODEL, [batch_tensors(collate(v)) for v in by_g.values()])
    assert not net.training
    ort = StudentPlanner(MODEL, watch=False)
    worst = 0.0
    for f in feats:       # grad enabled: torch's attention fast path (eval, no grad) differs
        b = collate([f])
        q = net(**batch_tensors(b)).detach().numpy()
        worst = max(worst, float(np.abs(q - ort.q_values(b.inputs())).max()))
    assert worst < 1e-5
    cfg, tensors, folded = onnx_state(MODEL)
    assert folded == {"cnn.1", "cnn.5", "cnn.9"} and tensors["head.0.weight"].shape == (128, 207)


def _small_bags(path, seed: int, episodes: int):
    collect(path, CollectConfig(teacher="expert", seed=seed, sides=(12,), radii=(1, 2),
                                uavs=(1, 3), max_steps=40, compare_greedy=False), episodes,
            progress=False)
    return path


def _train(data, run, *extra: str) -> int:
    return main(["train", "--data", str(data), "--out", str(run), "--epochs", "1",
                 "--threads", "1", "--no-progress", "--no-tensorboard", *extra])


def test_train_init_onnx_starts_from_the_exported_weights(tmp_path):
    data = _small_bags(tmp_path / "bags", 5, 4)
    run = tmp_path / "run"
    assert _train(data, run, "--no-export", "--init-onnx", str(MODEL)) == 0
    assert json.loads((run / "args.json").read_text())["init_onnx"] == str(MODEL)
    assert _train(data, tmp_path / "r2", "--no-export",
                  "--init-onnx", str(tmp_path / "missing.onnx")) == 2


def test_init_onnx_with_other_conv_widths_keeps_the_rest_of_the_network(tmp_path):
    """``--cnn-channels`` other than the file's: the spatial encoder starts fresh at the new
    widths, every other weight is the file's, and the export says the new widths."""
    feats = _features()
    cal = [batch_tensors(collate(feats[:4]))]
    cfg, tensors, _ = onnx_state(MODEL)
    net = load_onnx_student(MODEL, cal, cnn_channels=(8, 8, 16))
    assert net.spatial_encoder_fresh and net.config.cnn_channels == (8, 8, 16)
    assert net.config.d == cfg.d and net.cnn[8].weight.shape == (16, 8, 3, 3)
    sd = net.state_dict()
    for name in ("head.0.weight", "gat1.lin_l.weight", "gat2.att", "action_mlp.0.bias",
                 "cross.in_proj_weight"):
        assert np.array_equal(sd[name].numpy(), tensors[name]), name
    same = load_onnx_student(MODEL, cal, cnn_channels=cfg.cnn_channels)
    assert not same.spatial_encoder_fresh

    data = _small_bags(tmp_path / "bags", 6, 3)
    run = tmp_path / "run"
    assert _train(data, run, "--init-onnx", str(MODEL), "--cnn-channels", "8", "8", "16") == 0
    student = StudentPlanner(run / "student.onnx", watch=False)
    assert json.loads(student.metadata["model_config"])["cnn_channels"] == [8, 8, 16]
    assert _train(data, tmp_path / "bad", "--cnn-channels", "8", "16") == 2
