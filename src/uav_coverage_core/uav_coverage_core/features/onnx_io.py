"""The one table of the student network's inputs, outputs and metadata (torch-free).

The exporter (``learning.export``), the training code (``learning.model``) and the onboard
runtime (``planners.student``) all read these names, so they cannot drift apart.
A string in a shape is a dynamic axis (its name); an int is fixed.

Inputs (one row per sample; a batch pads N, K and G, see ``features.batch``):

============  =======  ===========================  ==========================================
name          dtype    shape                        meaning
============  =======  ===========================  ==========================================
spatial       float32  (batch, 6, grid, grid)       the six maps, eqs. 6-12
agents        float32  (batch, agents, 8)           per-UAV descriptors, ego at index 0
agent_mask    bool     (batch, agents)              True for a real UAV, False for padding
actions       float32  (batch, actions, 15)         per-candidate descriptors
action_mask   bool     (batch, actions)             True for a real candidate
global_ctx    float32  (batch, 6)                   mission-wide context, eq. 16
============  =======  ===========================  ==========================================

Output ``q`` (batch, actions) float32: Q scaled to [0, 1] (the teacher's [0, 100] / ``Q_SCALE``;
the network is not clipped, the runtime clips); padded candidates hold ``MASKED_Q``.
"""
from __future__ import annotations

from dataclasses import dataclass

SPATIAL_CHANNELS = 6
AGENT_FEATURES = 8
ACTION_FEATURES = 15
GLOBAL_FEATURES = 6
MIN_GRID = 8            # three 2x max-pools need at least 8 cells a side
Q_SCALE = 100.0         # teacher Q [0, 100] = network output [0, 1] * Q_SCALE
MASKED_Q = -1.0e4       # the network's value for a padded / invalid candidate


@dataclass(frozen=True)
class IOSpec:
    """One ONNX input or output: name, numpy dtype name, shape (str = dynamic axis name)."""

    name: str
    dtype: str
    shape: tuple


ONNX_INPUTS: tuple[IOSpec, ...] = (
    IOSpec("spatial", "float32", ("batch", SPATIAL_CHANNELS, "grid", "grid")),
    IOSpec("agents", "float32", ("batch", "agents", AGENT_FEATURES)),
    IOSpec("agent_mask", "bool", ("batch", "agents")),
    IOSpec("actions", "float32", ("batch", "actions", ACTION_FEATURES)),
    IOSpec("action_mask", "bool", ("batch", "actions")),
    IOSpec("global_ctx", "float32", ("batch", GLOBAL_FEATURES)),
)
ONNX_OUTPUTS: tuple[IOSpec, ...] = (
    IOSpec("q", "float32", ("batch", "actions")),
)
INPUT_NAMES: tuple[str, ...] = tuple(s.name for s in ONNX_INPUTS)
OUTPUT_NAMES: tuple[str, ...] = tuple(s.name for s in ONNX_OUTPUTS)

# Smallest size each dynamic axis may take at run time (an export example uses >= 2).
DYNAMIC_AXIS_MIN = {"batch": 1, "agents": 1, "actions": 1, "grid": MIN_GRID}

# metadata_props keys written into the .onnx file by the exporter
META_FEATURE_VERSION = "feature_version"   # str(features.encoder.FEATURE_VERSION)
META_TRAINING_DATA = "training_data"       # JSON: what the model learned from
META_MODEL_CONFIG = "model_config"         # JSON: learning.model.ModelConfig fields
META_Q_SCALE = "q_scale"                   # str(Q_SCALE)
METADATA_KEYS = (META_FEATURE_VERSION, META_TRAINING_DATA, META_MODEL_CONFIG, META_Q_SCALE)
