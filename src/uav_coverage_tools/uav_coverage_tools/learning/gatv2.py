"""A dense, masked GATv2 layer (Brody et al., 2022) over a fully connected graph.

It computes what ``torch_geometric.nn.GATv2Conv`` computes (``add_self_loops=True``,
``share_weights=False``, no edge features, no residual) on the graph whose edges join every
pair of valid nodes, but on padded ``(B, N, F)`` tensors with a validity mask, so it exports to
ONNX with a dynamic N and needs no ``edge_index``. The parameter names match ``GATv2Conv``
(``lin_l``, ``lin_r``, ``att``, ``bias``), so weights copy across one to one.

For target node i and source node j (a valid node, or i itself):
``e_ij = att . LeakyReLU(W_l h_j + W_r h_i)``, ``alpha_ij = softmax_j(e_ij)``,
``h'_i = sum_j alpha_ij W_l h_j (+ bias)``: the paper's eq. 18. The self loop keeps a lone
UAV's embedding defined. A padded node's output is set to zero; it never feeds a valid node.
"""
from __future__ import annotations

import torch
from torch import nn
import torch.nn.functional as F

_NEG = -1.0e9  # logit of a masked edge (finite: avoids NaN when a row has only the self loop)


class DenseGATv2(nn.Module):
    """GATv2 on ``x (B, N, in_channels)`` with ``mask (B, N)`` (True: a real node).

    Output ``(B, N, heads * out_channels)`` if ``concat`` else ``(B, N, out_channels)``."""

    def __init__(self, in_channels: int, out_channels: int, heads: int = 1,
                 concat: bool = True, negative_slope: float = 0.2, bias: bool = True):
        super().__init__()
        self.in_channels, self.out_channels, self.heads = in_channels, out_channels, heads
        self.concat, self.negative_slope = concat, negative_slope
        self.lin_l = nn.Linear(in_channels, heads * out_channels, bias=bias)
        self.lin_r = nn.Linear(in_channels, heads * out_channels, bias=bias)
        self.att = nn.Parameter(torch.empty(1, heads, out_channels))
        total = heads * out_channels if concat else out_channels
        self.bias = nn.Parameter(torch.zeros(total)) if bias else None
        self.reset_parameters()

    def reset_parameters(self) -> None:
        for lin in (self.lin_l, self.lin_r):
            nn.init.xavier_uniform_(lin.weight)
            if lin.bias is not None:
                nn.init.zeros_(lin.bias)
        nn.init.xavier_uniform_(self.att)
        if self.bias is not None:
            nn.init.zeros_(self.bias)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        b, n, _ = x.shape
        hh, c = self.heads, self.out_channels
        x_l = self.lin_l(x).view(b, n, hh, c)           # sources j
        x_r = self.lin_r(x).view(b, n, hh, c)           # targets i
        pair = x_r.unsqueeze(2) + x_l.unsqueeze(1)      # (B, i, j, H, C)
        logits = (F.leaky_relu(pair, self.negative_slope) * self.att).sum(-1)  # (B, i, j, H)
        # a valid target i sees the valid sources j, itself among them (the self loop); a
        # padded target sees every source (its output is zeroed below), so no identity matrix
        # is needed: fewer nodes in the exported graph
        allowed = (mask.unsqueeze(1) | ~mask.unsqueeze(2)).unsqueeze(-1)   # (B, i, j, 1)
        logits = logits.masked_fill(~allowed, _NEG)
        alpha = torch.softmax(logits, dim=2)
        out = torch.einsum("bijh,bjhc->bihc", alpha, x_l)
        out = out.reshape(b, n, hh * c) if self.concat else out.mean(dim=2)
        if self.bias is not None:
            out = out + self.bias
        return out * mask.unsqueeze(-1).to(out.dtype)
