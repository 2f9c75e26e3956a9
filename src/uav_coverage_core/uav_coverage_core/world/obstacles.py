"""Seeded dynamic obstacles: movers that step to a random free 8-neighbour, and transient cells
that appear and vanish after a lifetime. Never placed onto a UAV."""
from __future__ import annotations

import numpy as np

from ..scenario.model import DynamicObstacles
from .grid import Cell

_NEIGHBOURS = [(dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dx, dy) != (0, 0)]


class DynamicObstacleField:
    """The moving and transient obstacles of one mission, driven by its own generator."""

    def __init__(self, spec: DynamicObstacles, static: np.ndarray, rng: np.random.Generator):
        self.spec = spec
        self.static = static
        self.rng = rng
        self.height, self.width = static.shape
        self.movers: list[Cell] = []
        self.transient: dict[Cell, int] = {}  # cell -> step at which it vanishes
        self._transient_mask = np.zeros_like(static, dtype=bool)  # the cells of ``transient``

    def place(self, uav_cells: set[Cell]) -> None:
        """Put the movers on distinct random free cells that hold no UAV."""
        blocked = self.static.copy()
        for x, y in uav_cells:
            blocked[y, x] = True
        ys, xs = np.nonzero(~blocked)
        n = min(self.spec.count, len(xs))
        picks = self.rng.choice(len(xs), size=n, replace=False) if n else []
        self.movers = [(int(xs[i]), int(ys[i])) for i in picks]

    def mask(self) -> np.ndarray:
        """``(height, width)`` bool: the dynamic obstacle cells now."""
        m = self._transient_mask.copy()
        for x, y in self.movers:  # a loop beats fancy indexing for a few cells
            m[y, x] = True
        return m

    def advance(self, new_step: int, uav_cells: set[Cell]) -> None:
        """Move to step ``new_step``: expire, move and spawn, avoiding UAV cells.

        Draws from the generator in a fixed order: per mover one ``random()`` and, when it
        moves and has a free neighbour, one ``integers(options)``; then one ``random((H, W))``
        when ``appear_rate > 0``."""
        if not self.spec.active:
            return
        for c in [c for c, end in self.transient.items() if end <= new_step]:
            del self.transient[c]
            self._transient_mask[c[1], c[0]] = False
        occupied = self.static | self.mask()
        for x, y in uav_cells:
            occupied[y, x] = True
        w, h = self.width, self.height
        for i, (x, y) in enumerate(self.movers):
            if self.rng.random() >= self.spec.move_prob:
                continue
            # one 3x3 patch as Python lists: scalar numpy indexing costs far more per cell
            x0, y0 = max(0, x - 1), max(0, y - 1)
            patch = occupied[y0:y + 2, x0:x + 2].tolist()
            options = [(x + dx, y + dy) for dx, dy in _NEIGHBOURS
                       if 0 <= x + dx < w and 0 <= y + dy < h
                       and not patch[y + dy - y0][x + dx - x0]]
            if not options:
                continue
            nx, ny = options[int(self.rng.integers(len(options)))]
            occupied[y, x] = (x, y) in self.transient
            occupied[ny, nx] = True
            self.movers[i] = (nx, ny)
        if self.spec.appear_rate > 0.0:
            spawn = self.rng.random((h, w)) < self.spec.appear_rate
            spawn &= ~occupied
            ys, xs = np.nonzero(spawn)
            end = new_step + self.spec.lifetime
            for x, y in zip(xs.tolist(), ys.tolist()):
                self.transient[(x, y)] = end
            self._transient_mask |= spawn
