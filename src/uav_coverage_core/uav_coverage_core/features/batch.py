"""Batching of encoded decisions (numpy only): pad N, K and G to the batch maximum.

Padding: agent and action rows are zero with mask False; the spatial maps are padded at the
bottom/right with each channel's outside-the-grid value (``encoder.SPATIAL_PAD``: obstacles 1,
the rest 0), the same value ``encode`` pads the smaller side with. Grids of one size need no
spatial padding: ``group_by_grid`` builds batches of one ``G`` each, so training sees each grid
as the policy node does (batch 1, its own ``G``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Optional, Sequence

import numpy as np

from ..world.grid import Cell
from .encoder import SPATIAL_PAD, Features
from .onnx_io import INPUT_NAMES


@dataclass(frozen=True)
class Batch:
    """``B`` decisions, padded; ``inputs()`` gives the network's inputs by ONNX name.

    stay_index: (B,) int64, the stay candidate's index per row (-1: none).
    coverage:   (B,) float32, C(t) of each row's state.
    targets:    (B, K) float32 teacher Q in [0, 100] (0 where padded), or None.
    cells:      per row, the candidate cells (unpadded).
    """

    spatial: np.ndarray
    agents: np.ndarray
    agent_mask: np.ndarray
    actions: np.ndarray
    action_mask: np.ndarray
    global_ctx: np.ndarray
    stay_index: np.ndarray
    coverage: np.ndarray
    targets: Optional[np.ndarray]
    cells: tuple[tuple[Cell, ...], ...]

    def inputs(self) -> dict[str, np.ndarray]:
        """``{name: array}`` for every name of ``onnx_io.ONNX_INPUTS``, in that order."""
        return {name: getattr(self, name) for name in INPUT_NAMES}

    def __len__(self) -> int:
        return int(self.spatial.shape[0])


def collate(items: Sequence[Features], targets: Optional[Sequence[Sequence[float]]] = None,
            min_grid: int = 0) -> Batch:
    """Stack ``items`` into one padded ``Batch``. ``targets[b]`` (optional) holds the teacher's
    Q [0, 100] for ``items[b].cells``, one per candidate. ``min_grid`` pads G up to at least
    that many cells."""
    if not items:
        raise ValueError("collate needs at least one encoded decision")
    b = len(items)
    n = max(len(f.agents) for f in items)
    k = max(len(f.actions) for f in items)
    g = max(max(f.grid for f in items), int(min_grid))
    spatial = np.broadcast_to(SPATIAL_PAD[None, :, None, None],
                              (b, len(SPATIAL_PAD), g, g)).copy()
    agents = np.zeros((b, n, items[0].agents.shape[1]), dtype=np.float32)
    agent_mask = np.zeros((b, n), dtype=bool)
    actions = np.zeros((b, k, items[0].actions.shape[1]), dtype=np.float32)
    action_mask = np.zeros((b, k), dtype=bool)
    for i, f in enumerate(items):
        gi, ni, ki = f.grid, len(f.agents), len(f.actions)
        spatial[i, :, :gi, :gi] = f.spatial
        agents[i, :ni] = f.agents
        agent_mask[i, :ni] = f.agent_mask
        actions[i, :ki] = f.actions
        action_mask[i, :ki] = f.action_mask
    tq = None
    if targets is not None:
        if len(targets) != b:
            raise ValueError(f"targets has {len(targets)} rows for {b} decisions")
        tq = np.zeros((b, k), dtype=np.float32)
        for i, (f, t) in enumerate(zip(items, targets)):
            t = np.asarray(t, dtype=np.float32)
            if t.shape != (len(f.cells),):
                raise ValueError(f"targets[{i}] has shape {t.shape}; expected one Q per "
                                 f"candidate ({len(f.cells)},)")
            if not np.all(np.isfinite(t)) or t.min() < 0 or t.max() > 100:
                raise ValueError(f"targets[{i}] must be finite Q values in [0, 100]")
            tq[i, :len(t)] = t
    return Batch(spatial=spatial, agents=agents, agent_mask=agent_mask, actions=actions,
                 action_mask=action_mask,
                 global_ctx=np.stack([f.global_ctx for f in items]).astype(np.float32),
                 stay_index=np.asarray([f.stay_index for f in items], dtype=np.int64),
                 coverage=np.asarray([f.coverage for f in items], dtype=np.float32),
                 targets=tq, cells=tuple(f.cells for f in items))


def group_by_grid(grids: Sequence[int], batch_size: int,
                  rng: Optional[np.random.Generator] = None) -> Iterator[list[int]]:
    """Batches of sample indices, each batch holding samples of one grid size ``G`` only.
    With ``rng`` the samples and the batches are shuffled; without, they keep their order."""
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    by_g: dict[int, list[int]] = {}
    for i, g in enumerate(grids):
        by_g.setdefault(int(g), []).append(i)
    batches = []
    for g in sorted(by_g):
        idx = np.asarray(by_g[g])
        if rng is not None:
            idx = rng.permutation(idx)
        batches += [idx[s:s + batch_size].tolist() for s in range(0, len(idx), batch_size)]
    if rng is not None:
        batches = [batches[i] for i in rng.permutation(len(batches))]
    yield from batches
