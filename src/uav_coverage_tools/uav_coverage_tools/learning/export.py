"""ONNX export of the student network: one self-contained file with its metadata inside.

``torch.onnx.export(dynamo=True, external_data=False)``: the legacy exporter froze the agent
count (see the notes). Names and dynamic axes come from ``features.onnx_io`` (the table the
runtime reads); the example input has size >= 2 on every dynamic axis (size 1 would fix it).
``metadata_props`` carry the feature version, the model config and a training data summary.
"""
from __future__ import annotations

import json
import os
import tempfile
import warnings
from pathlib import Path
from typing import Optional

import numpy as np
import onnx
import torch

from uav_coverage_core.features.encoder import FEATURE_VERSION
from uav_coverage_core.features.onnx_io import (DYNAMIC_AXIS_MIN, INPUT_NAMES, META_FEATURE_VERSION,
                                META_MODEL_CONFIG, META_Q_SCALE, META_TRAINING_DATA,
                                ONNX_INPUTS, OUTPUT_NAMES, Q_SCALE)
from .model import StudentNet

MAX_MODEL_BYTES = 3_000_000   # the size target: <= 3 MB
OPSET = 18


def example_inputs(batch: int = 2, agents: int = 3, actions: int = 5, grid: int = 9,
                   seed: int = 0) -> tuple[torch.Tensor, ...]:
    """Random inputs in ``ONNX_INPUTS`` order (ego and the first candidate always valid)."""
    gen = torch.Generator().manual_seed(seed)
    sizes = {"batch": batch, "agents": agents, "actions": actions, "grid": grid}
    out = []
    for spec in ONNX_INPUTS:
        shape = [sizes[s] if isinstance(s, str) else s for s in spec.shape]
        if spec.dtype == "bool":
            t = torch.rand(shape, generator=gen) < 0.7
            t[:, 0] = True
        else:
            t = torch.rand(shape, generator=gen)
        out.append(t)
    return tuple(out)


def dynamic_shapes() -> dict:
    """``{input name: {axis: torch.export.Dim}}`` from the table (one Dim per axis name)."""
    dims = {name: torch.export.Dim(name, min=lo) for name, lo in DYNAMIC_AXIS_MIN.items()}
    return {spec.name: {i: dims[s] for i, s in enumerate(spec.shape) if isinstance(s, str)}
            for spec in ONNX_INPUTS}


def export_onnx(model: StudentNet, path: str | os.PathLike,
                training_data: Optional[dict] = None,
                max_bytes: Optional[int] = MAX_MODEL_BYTES) -> Path:
    """Export ``model`` (switched to eval mode) to the single file ``path``.

    training_data: a JSON-able summary of what the model learned from (episodes, samples,
    teacher, ...); stored under ``onnx_io.META_TRAINING_DATA``.
    max_bytes: refuse (ValueError) a file larger than this; None: no limit.
    The file is written next to ``path`` first and moved into place, so a runtime that
    watches ``path`` never sees half a file."""
    path = Path(path)
    model = model.eval()
    args = example_inputs()
    with torch.no_grad(), warnings.catch_warnings():
        # the exporter warns that both "grid" axes share one name: that is the intent
        warnings.filterwarnings("ignore", message=".*axis name.*")
        program = torch.onnx.export(model, args, dynamo=True, external_data=False,
                                    input_names=list(INPUT_NAMES),
                                    output_names=list(OUTPUT_NAMES),
                                    dynamic_shapes=dynamic_shapes(), opset_version=OPSET,
                                    verbose=False)
    proto = program.model_proto
    meta = {
        META_FEATURE_VERSION: str(FEATURE_VERSION),
        META_MODEL_CONFIG: json.dumps(model.config.to_dict(), sort_keys=True),
        META_TRAINING_DATA: json.dumps(portable_summary(training_data), sort_keys=True),
        META_Q_SCALE: repr(Q_SCALE),
    }
    set_metadata(proto, meta)
    onnx.checker.check_model(proto)
    data = proto.SerializeToString()
    if max_bytes is not None and len(data) > max_bytes:
        raise ValueError(f"exported model is {len(data)} bytes, over the {max_bytes}-byte "
                         "limit: choose a smaller ModelConfig")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)
    return path


def portable_summary(training_data: Optional[dict]) -> dict:
    """``training_data`` with its folders (``data``, ``run``) named as the reports name them
    (``workspace.shown_path``: relative to the repository, else the folder's name):
    a shipped model never names a folder of the machine that trained it."""
    from uav_coverage_core.workspace import shown_path

    out = dict(training_data or {})
    for key in ("data", "run"):
        if isinstance(out.get(key), str) and out[key]:
            out[key] = shown_path(out[key])
    return out


def set_metadata(proto: onnx.ModelProto, meta: dict[str, str]) -> None:
    """Set (replace) ``metadata_props`` entries of an ONNX model in place."""
    keep = [p for p in proto.metadata_props if p.key not in meta]
    del proto.metadata_props[:]
    proto.metadata_props.extend(keep)
    for k, v in meta.items():
        proto.metadata_props.add(key=k, value=str(v))


def read_metadata(path: str | os.PathLike) -> dict[str, str]:
    """The ``metadata_props`` of an ONNX file as a dict."""
    proto = onnx.load(str(path), load_external_data=False)
    return {p.key: p.value for p in proto.metadata_props}


def torch_reference(model: StudentNet, inputs: dict[str, np.ndarray]) -> np.ndarray:
    """``q`` of ``model`` in eval mode on numpy inputs keyed by ONNX input name."""
    model = model.eval()
    with torch.no_grad():
        return model(*(torch.from_numpy(inputs[n]) for n in INPUT_NAMES)).numpy()
