"""The random planner: uniform random scores, a baseline and a smoke-test policy."""
from __future__ import annotations

import numpy as np

from ..world.grid import Cell
from ..world.snapshot import Snapshot
from .base import ActionValues, Planner


class RandomPlanner(Planner):
    """Scores every candidate uniformly in [0, 100). Seeded: ``reset(seed)`` (the runner
    calls it with the scenario's seed) restarts the generator, so a mission repeats."""

    name = "random"

    def __init__(self, seed: int = 0):
        self.reset(seed)

    def reset(self, seed: int = 0) -> None:
        self._rng = np.random.default_rng(seed)

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        cells = tuple(snap.actions(uav_id))
        scores = tuple((100.0 * self._rng.random(len(cells))).tolist())
        return ActionValues(uav_id, cells, scores, ("random",) * len(cells), self.name)
