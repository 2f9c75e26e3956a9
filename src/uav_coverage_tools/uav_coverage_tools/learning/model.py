"""The student Q-network: the paper's multi-modal architecture (Section III-E, Fig. 3).

Inputs are the tensors of ``features.onnx_io.ONNX_INPUTS`` (``forward``'s argument names are
those names); the output is ``q (B, K)``, Q scaled to [0, 1] (teacher Q / 100) for each
candidate, ``MASKED_Q`` where ``action_mask`` is False. N, K and G are free (G >= 8).

- spatial encoder: three blocks ``conv3x3 -> BatchNorm -> ReLU -> MaxPool2`` of
  ``cnn_channels`` (the paper: 64, 128, 256; the shipped student: 16, 32, 64) channels,
  global average pooling, a linear projection -> ``h_spatial`` (d), eq. 17;
- graph encoder: two dense masked GATv2 layers over the fully connected UAV graph (ELU
  between) -> the ego node's (index 0) embedding ``h_ego`` (d), eq. 18;
- action encoder: a shared two-layer MLP -> ``h_act(k)`` (d), eq. 19;
- global encoder: a two-layer MLP -> ``h_global`` (d), eq. 20;
- cross-attention: ``nn.MultiheadAttention``, the actions as queries over
  ``C = {h_spatial, h_ego, h_global}`` -> ``h~_act(k)``, eqs. 21-22;
- head: a four-layer MLP on ``[h~_act(k) || h_spatial || h_ego || a_k]`` (3d + 15) -> Q_k,
  eqs. 23-24.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from uav_coverage_core.features.batch import Batch
from uav_coverage_core.features.encoder import ACTION_NAMES
from uav_coverage_core.features.onnx_io import (ACTION_FEATURES, AGENT_FEATURES, GLOBAL_FEATURES, INPUT_NAMES,
                                MASKED_Q, SPATIAL_CHANNELS)
from uav_coverage_core.planners.plan_tracker import DEFAULT_TRACKER_KIND, TRACKER_KINDS

from .gatv2 import DenseGATv2


@dataclass(frozen=True)
class ModelConfig:
    """Sizes of the student network.

    d: embedding width of h_spatial, h_ego, h_act, h_global.
    cnn_channels: output channels of the three convolution blocks (the paper: 64, 128, 256;
        the shipped student and `train`'s default: 16, 32, 64, `TrainArgs.cnn_channels`).
    gat_heads: attention heads per GATv2 layer (d must divide by it; heads concatenated).
    attn_heads: heads of the cross-attention (d must divide by it).
    head_hidden: widths of the head's three hidden layers (four linear layers in all).
    dropout: dropout in the head while training.
    dropped_actions: action features (``encoder.ACTION_NAMES``) the network never sees: they
        are zeroed at its input, inside the exported graph too (``train --features paper``:
        ``encoder.FEATURE_SETS``); a runtime need not compute them.
    plan_kind: the onboard lane plan its ``plan_steps`` were computed against
        (``plan_tracker.TRACKER_KINDS``); exported with the model, so the drone keeps the
        same one (``planners.student.plan_kind``).
    """

    d: int = 64
    cnn_channels: tuple[int, int, int] = (64, 128, 256)
    gat_heads: int = 4
    attn_heads: int = 4
    head_hidden: tuple[int, int, int] = (128, 64, 32)
    dropout: float = 0.1
    dropped_actions: tuple[str, ...] = ()
    plan_kind: str = DEFAULT_TRACKER_KIND

    def __post_init__(self):
        if self.plan_kind not in TRACKER_KINDS:
            raise ValueError(f"plan_kind must be one of {', '.join(TRACKER_KINDS)}, got "
                             f"{self.plan_kind!r}")
        unknown = sorted(set(self.dropped_actions) - set(ACTION_NAMES))
        if unknown:
            raise ValueError(f"dropped_actions {unknown} are not action features; choose from "
                             f"{', '.join(ACTION_NAMES)}")
        if self.d % self.gat_heads or self.d % self.attn_heads:
            raise ValueError(f"d={self.d} must divide by gat_heads={self.gat_heads} and "
                             f"attn_heads={self.attn_heads}")
        if len(self.cnn_channels) != 3 or len(self.head_hidden) != 3:
            raise ValueError("cnn_channels and head_hidden need three entries each")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        d = dict(d)
        for k in ("cnn_channels", "head_hidden", "dropped_actions"):
            if k in d:
                d[k] = tuple(d[k])
        return cls(**d)


def _mlp(sizes: list[int], dropout: float = 0.0) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
            if dropout > 0:
                layers.append(nn.Dropout(dropout))
    return nn.Sequential(*layers)


class StudentNet(nn.Module):
    """The student Q-network; see the module docstring."""

    def __init__(self, config: ModelConfig = ModelConfig()):
        super().__init__()
        self.config = config
        d = config.d
        blocks: list[nn.Module] = []
        cin = SPATIAL_CHANNELS
        for cout in config.cnn_channels:
            blocks += [nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout),
                       nn.ReLU(), nn.MaxPool2d(2)]
            cin = cout
        self.cnn = nn.Sequential(*blocks)
        self.spatial_proj = nn.Linear(cin, d)
        self.gat1 = DenseGATv2(AGENT_FEATURES, d // config.gat_heads, heads=config.gat_heads)
        self.gat2 = DenseGATv2(d, d // config.gat_heads, heads=config.gat_heads)
        self.action_mlp = _mlp([ACTION_FEATURES, d, d])
        self.global_mlp = _mlp([GLOBAL_FEATURES, d, d])
        self.cross = nn.MultiheadAttention(d, config.attn_heads, batch_first=True)
        self.head = _mlp([3 * d + ACTION_FEATURES, *config.head_hidden, 1], config.dropout)
        # (15,) 1 for a feature the network sees, 0 for a dropped one; None: it sees them all
        keep = torch.tensor([0.0 if n in config.dropped_actions else 1.0 for n in ACTION_NAMES])
        self.register_buffer("action_keep", keep if config.dropped_actions else None,
                             persistent=False)

    def forward(self, spatial: torch.Tensor, agents: torch.Tensor, agent_mask: torch.Tensor,
                actions: torch.Tensor, action_mask: torch.Tensor,
                global_ctx: torch.Tensor) -> torch.Tensor:
        if self.action_keep is not None:
            actions = actions * self.action_keep
        h_spatial = self.spatial_proj(self.cnn(spatial).mean(dim=(2, 3)))      # (B, d)
        h = torch.nn.functional.elu(self.gat1(agents, agent_mask))
        h_ego = self.gat2(h, agent_mask)[:, 0]                                 # (B, d)
        h_act = self.action_mlp(actions)                                      # (B, K, d)
        h_global = self.global_mlp(global_ctx)                                # (B, d)
        context = torch.stack([h_spatial, h_ego, h_global], dim=1)            # (B, 3, d)
        h_att, _ = self.cross(h_act, context, context, need_weights=False)    # (B, K, d)
        k = actions.shape[1]
        z = torch.cat([h_att, h_spatial.unsqueeze(1).expand(-1, k, -1),
                       h_ego.unsqueeze(1).expand(-1, k, -1), actions], dim=-1)
        q = self.head(z).squeeze(-1)                                          # (B, K)
        return q.masked_fill(~action_mask, MASKED_Q)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def batch_tensors(batch: Batch, device: str | torch.device = "cpu") -> dict[str, torch.Tensor]:
    """The network's inputs of a numpy ``Batch`` as tensors, keyed by ``forward``'s names."""
    return {name: torch.from_numpy(arr).to(device) for name, arr in batch.inputs().items()}


assert tuple(StudentNet.forward.__code__.co_varnames[1:1 + len(INPUT_NAMES)]) == INPUT_NAMES, \
    "StudentNet.forward's arguments must be onnx_io.INPUT_NAMES, in order"
