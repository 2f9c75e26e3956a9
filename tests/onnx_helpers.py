"""Tiny ONNX graphs with the student's six inputs (``features.onnx_io``), built with
``onnx.helper`` for tests that need a model of a known behaviour."""
from __future__ import annotations

from pathlib import Path

import onnx
from onnx import TensorProto, helper

from uav_coverage_core.features import FEATURE_VERSION
from uav_coverage_core.features.onnx_io import META_FEATURE_VERSION, ONNX_INPUTS

DTYPES = {"float32": TensorProto.FLOAT, "bool": TensorProto.BOOL}


def save_tiny_model(path: Path, node, initializer, out_name: str = "q",
                    out_shape=("batch", "actions"), version=FEATURE_VERSION) -> Path:
    """One ``node`` (with its ``initializer`` tensors) from the six inputs to ``out_name`` of
    ``out_shape``, opset 18, the feature version in the metadata; saved to ``path``."""
    inputs = [helper.make_tensor_value_info(s.name, DTYPES[s.dtype], list(s.shape))
              for s in ONNX_INPUTS]
    out = helper.make_tensor_value_info(out_name, TensorProto.FLOAT, list(out_shape))
    graph = helper.make_graph([node], "tiny", inputs, [out], initializer=list(initializer))
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    model.ir_version = 8
    helper.set_model_props(model, {META_FEATURE_VERSION: str(version)})
    onnx.save(model, str(path))
    return path
