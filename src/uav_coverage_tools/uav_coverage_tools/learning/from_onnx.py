"""An exported student back into a ``StudentNet``: training can start from a shipped model
(``train --init-onnx FILE``) when its training run is gone.

The exporter stores every parameter under its ``state_dict`` name, except (i) linear layers run
as ``MatMul`` + ``Add``: the weight is an anonymous initializer (transposed) feeding the
``MatMul`` whose ``Add`` takes the named bias; (ii) each ``Conv2d -> BatchNorm2d`` pair is
folded into one convolution with a bias (``cnn.<i>.weight``, ``cnn.<i>.weight_bias``).
The folded convolution goes into the conv; its BatchNorm is given statistics that make it the
identity on the given calibration batches (running mean and variance of the folded conv's
output over them, and affine weight / bias equal to their square root / the mean), so in eval
mode the network is the exported one exactly, and in training mode close to it.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable, Optional

import numpy as np
import torch
from torch import nn

from uav_coverage_core.features.onnx_io import META_MODEL_CONFIG
from .model import ModelConfig, StudentNet


def _initializers(model) -> dict[str, np.ndarray]:
    from onnx import numpy_helper

    return {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}


def onnx_state(path: str | Path) -> tuple[ModelConfig, dict[str, np.ndarray], set[str]]:
    """The model config, the tensors by ``state_dict`` name, and the names of the folded
    convolutions' BatchNorm layers (``cnn.<i+1>``), read from an exported student."""
    import onnx

    proto = onnx.load(str(path))
    meta = {p.key: p.value for p in proto.metadata_props}
    if META_MODEL_CONFIG not in meta:
        raise ValueError(f"{path} has no {META_MODEL_CONFIG!r} metadata: not an exported student")
    cfg = ModelConfig.from_dict(json.loads(meta[META_MODEL_CONFIG]))
    inits = _initializers(proto)
    produced_by = {o: n for n in proto.graph.node for o in n.output}
    out: dict[str, np.ndarray] = {}
    folded: set[str] = set()
    for name, arr in inits.items():
        if name.endswith(".weight_bias"):
            conv = name[:-len(".weight_bias")]
            idx = int(conv.split(".")[-1])
            folded.add(f"cnn.{idx + 1}")
            out[f"cnn.{idx + 1}.bias"] = arr
        elif not name.startswith("val_"):
            out[name] = arr
    for node in proto.graph.node:           # Add(MatMul(x, W^T), bias) -> <layer>.weight = W
        if node.op_type != "Add":
            continue
        bias = next((i for i in node.input if i.endswith(".bias") and i in inits), None)
        mm = next((produced_by.get(i) for i in node.input if i in produced_by), None)
        if bias is None or mm is None or mm.op_type != "MatMul":
            continue
        w = next((i for i in mm.input if i in inits), None)
        if w is not None:
            out[bias[:-len(".bias")] + ".weight"] = inits[w].T.copy()
    return cfg, out, folded


SPATIAL_ENCODER = ("cnn.", "spatial_proj.")   # what other conv widths leave fresh


@torch.no_grad()
def load_onnx_student(path: str | Path, calibration: Iterable[dict[str, torch.Tensor]],
                      cnn_channels: Optional[tuple[int, ...]] = None,
                      dropped_actions: Optional[tuple[str, ...]] = None,
                      plan_kind: Optional[str] = None) -> StudentNet:
    """A ``StudentNet`` with the weights of the exported ``path``; ``calibration`` yields input
    dicts (``batch_tensors``) over which the folded BatchNorms are made the identity.
    ``cnn_channels`` other than the file's: that network, its spatial encoder (the conv
    blocks and their projection) freshly initialised, every other weight from the file.
    ``dropped_actions``, ``plan_kind`` (not None): the network's (``ModelConfig``) instead of
    the file's."""
    cfg, tensors, folded = onnx_state(path)
    if dropped_actions is not None:
        cfg = ModelConfig.from_dict({**cfg.to_dict(), "dropped_actions": tuple(dropped_actions)})
    if plan_kind is not None:
        cfg = ModelConfig.from_dict({**cfg.to_dict(), "plan_kind": plan_kind})
    fresh = cnn_channels is not None and tuple(cnn_channels) != cfg.cnn_channels
    if fresh:
        cfg = ModelConfig.from_dict({**cfg.to_dict(), "cnn_channels": tuple(cnn_channels)})
        tensors = {k: v for k, v in tensors.items() if not k.startswith(SPATIAL_ENCODER)}
        folded = set()
    net = StudentNet(cfg)
    sd = net.state_dict()
    for name in sd:
        if name in tensors:
            t = torch.from_numpy(np.array(tensors[name], copy=True))
            if t.shape != sd[name].shape:
                raise ValueError(f"{path}: {name} has shape {tuple(t.shape)}, the network "
                                 f"{tuple(sd[name].shape)}")
            sd[name] = t.to(sd[name].dtype)
    missing = [n for n in sd if n not in tensors and n.rsplit(".", 1)[0] not in folded
               and not (fresh and n.startswith(SPATIAL_ENCODER))]
    if missing:
        raise ValueError(f"{path}: no weights for {', '.join(missing[:5])}")
    for bn in folded:                       # identity to start with (calibrated below)
        sd[f"{bn}.weight"] = torch.ones_like(sd[f"{bn}.weight"])
        sd[f"{bn}.running_mean"] = torch.zeros_like(sd[f"{bn}.running_mean"])
        sd[f"{bn}.running_var"] = torch.ones_like(sd[f"{bn}.running_var"])
        sd[f"{bn}.bias"] = sd[f"{bn}.bias"]          # the folded conv's bias
    net.load_state_dict(sd)
    net.eval()
    net.spatial_encoder_fresh = fresh
    if fresh:
        return net
    batches = list(calibration)
    if not batches:
        raise ValueError("load_onnx_student needs at least one calibration batch")
    layers = list(net.cnn)
    for i, layer in enumerate(layers):
        if not isinstance(layer, nn.BatchNorm2d):
            continue
        eps = layer.eps
        # exported: y = h + b0 (h: the conv's output, b0: the folded bias, now layer.bias).
        # eval BN: y = (h - rm) / sqrt(rv + eps) * w + c; with rv + eps = var h, w = sqrt(var
        # h), rm = mean h and c = mean h + b0 it is exactly h + b0, and in training mode
        # (batch statistics) close to it
        hs = []
        for inputs in batches:
            h = inputs["spatial"]
            for prev in layers[:i]:
                h = prev(h)
            hs.append(h.transpose(0, 1).reshape(h.shape[1], -1))
        h = torch.cat(hs, dim=1)
        mean, var = h.mean(dim=1), h.var(dim=1).clamp_min(eps * 2)
        b0 = layer.bias.clone()
        layer.running_mean.copy_(mean)
        layer.running_var.copy_(var - eps)
        layer.weight.copy_(var.sqrt())
        layer.bias.copy_(mean + b0)
    return net


def initial_model(path: str | Path, samples, batch_size: int = 32, batches: int = 8,
                  cnn_channels: Optional[tuple[int, ...]] = None,
                  dropped_actions: Optional[tuple[str, ...]] = None,
                  plan_kind: Optional[str] = None) -> tuple[StudentNet, bool]:
    """``load_onnx_student`` calibrated on the first ``batches`` batches of ``samples`` (a
    ``dataset.SampleSet``), in training mode, and whether its spatial encoder came from the
    file too (False: ``cnn_channels`` differ, it starts fresh); ValueError naming the file if
    it cannot load."""
    from uav_coverage_core.features.batch import group_by_grid
    from .model import batch_tensors

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"--init-onnx {path} not found: give an exported student (.onnx)")
    rng = np.random.default_rng(0)
    cal = []
    for idx in group_by_grid(samples.grids, batch_size, rng):
        cal.append(batch_tensors(samples.batch(idx)))
        if len(cal) >= batches:
            break
    try:
        net = load_onnx_student(path, cal, cnn_channels, dropped_actions, plan_kind)
    except Exception as e:  # onnx raises several types for a bad file
        raise ValueError(f"--init-onnx {path}: cannot take its weights ({e})") from e
    return net.train(), not net.spatial_encoder_fresh
