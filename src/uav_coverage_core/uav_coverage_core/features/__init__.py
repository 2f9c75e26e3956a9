"""The student's inputs (numpy only, no torch): the encoder, batching and the ONNX I/O table."""
from .batch import Batch, collate, group_by_grid
from .encoder import FEATURE_VERSION, Features, encode, grid_size
from .onnx_io import INPUT_NAMES, ONNX_INPUTS, ONNX_OUTPUTS, OUTPUT_NAMES

__all__ = ["Batch", "collate", "group_by_grid", "FEATURE_VERSION", "Features", "encode",
           "grid_size", "INPUT_NAMES", "ONNX_INPUTS", "ONNX_OUTPUTS", "OUTPUT_NAMES"]
