"""A read-only view of the world at one step: all a planner, the teacher or the feature
encoder may look at. The headless runner builds it from the ``World``; the policy node builds
the same object from the simulator's messages, so both decide on identical inputs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .grid import Cell, candidate_cells, footprint_slices
from .reach import MoveGraph, StepField, components, cover_field, field_to, move_graph
from .separation import DEFAULT_MIN_SEPARATION


@dataclass(frozen=True)
class AgentView:
    """One alive UAV: id, cell [grid cells], Chebyshev radius [cells], the cells it has
    occupied from its start up to now (``path[-1] == cell``)."""

    id: int
    cell: Cell
    radius: int
    path: tuple[Cell, ...]

    @property
    def last_move(self) -> tuple[int, int]:
        """``p(t) - p(t-1)`` [cells]; zero at the first step."""
        if len(self.path) < 2:
            return (0, 0)
        (x0, y0), (x1, y1) = self.path[-2], self.path[-1]
        return (x1 - x0, y1 - y0)


@dataclass(frozen=True)
class Snapshot:
    """The world at step ``step``.

    obstacles: ``(height, width)`` bool, True where an obstacle is at this step.
    covered:   ``(height, width)`` bool, True where the cell has been covered.
    agents:    the alive UAVs, in decision order for this step.
    coverage_history: C(0..step).
    plan_epoch: the step from which every onboard lane plan must be made anew (0: the start);
        the simulator moves it when the drones' plans disagree (``planners.plan_tracker``).
    """

    step: int
    width: int
    height: int
    threshold: float
    obstacles: np.ndarray
    covered: np.ndarray
    agents: tuple[AgentView, ...]
    coverage_history: tuple[float, ...] = field(default=())
    plan_epoch: int = 0
    min_separation: float = DEFAULT_MIN_SEPARATION   # [cells] the rules' (world.separation)

    @property
    def order(self) -> tuple[int, ...]:
        return tuple(a.id for a in self.agents)

    @cached_property
    def by_id(self) -> dict[int, AgentView]:
        return {a.id: a for a in self.agents}

    def agent(self, uav_id: int) -> AgentView:
        return self.by_id[uav_id]

    @cached_property
    def free(self) -> np.ndarray:
        return ~self.obstacles

    @property
    def coverage(self) -> float:
        free = np.count_nonzero(self.free)
        return np.count_nonzero(self.covered & self.free) / free if free else 1.0

    @cached_property
    def todo(self) -> np.ndarray:
        """``(height, width)`` bool: free and not covered yet."""
        return ~self.obstacles & ~np.asarray(self.covered, dtype=bool)

    @cached_property
    def _reach(self) -> dict:
        return {}

    def move_graph(self, radius: int) -> MoveGraph:
        """The move graph of this step's free cells for a UAV of ``radius`` (one per radius,
        shared by every planner and the encoder that look at this snapshot)."""
        key = ("graph", radius)
        if key not in self._reach:
            self._reach[key] = move_graph(self.free, radius)
        return self._reach[key]

    def components(self, radius: int) -> np.ndarray:
        """``(height, width)`` int32 labels of the free cells a UAV of ``radius`` can move
        between (``MoveGraph.components``; 0 on obstacles)."""
        return components(self.free, radius)

    def steps_to(self, radius: int, cell: Cell) -> StepField:
        """Steps [moves] from each free cell to ``cell`` for a UAV of ``radius``, lazy (shared:
        ``reach.field_to``; read it, do not change it)."""
        key = ("to", radius, tuple(cell))
        if key not in self._reach:
            self._reach[key] = field_to(self.move_graph(radius), cell)
        return self._reach[key]

    def cover_steps(self, radius: int) -> StepField:
        """Steps [moves] until a UAV of ``radius`` on each free cell has a cell still to cover
        in its footprint, over the move graph (``world.reach``): one lazy field per step and
        radius, shared."""
        key = ("cover", radius)
        if key not in self._reach:
            self._reach[key] = cover_field(self.free, self.todo, radius, self.move_graph(radius))
        return self._reach[key]

    def actions(self, uav_id: int) -> list[Cell]:
        """The candidate cells of a UAV: within its radius, inside the grid, obstacle-free."""
        a = self.by_id[uav_id]
        return candidate_cells(a.cell, a.radius, self.obstacles)

    def ego_coverage(self, uav_id: int) -> np.ndarray:
        """Cells within the UAV's footprint at any step so far (the paper's eq. 8). The last
        answer per (UAV, radius, grid) is kept: a path that extends it (the next step of the
        same mission, in a policy node or a simulator) only adds its new cells' footprints."""
        a = self.by_id[uav_id]
        key = (uav_id, a.radius, self.width, self.height)
        last = _EGO_MEMO.get(key)
        if last is not None and len(last[0]) <= len(a.path) and a.path[:len(last[0])] == last[0]:
            mask = last[1].copy()
            cells = set(a.path[len(last[0]):])
        else:
            mask, cells = None, set(a.path)
        if mask is None and len(cells) > PATH_LOOP_MAX:
            mask = dilate(cells, a.radius, self.width, self.height)
        else:
            if mask is None:
                mask = np.zeros((self.height, self.width), dtype=bool)
            for c in cells:
                mask[footprint_slices(c, a.radius, self.width, self.height)] = True
        if len(_EGO_MEMO) >= EGO_MEMO_MAX:
            _EGO_MEMO.clear()
        _EGO_MEMO[key] = (a.path, mask.copy())
        return mask


# (UAV id, radius, width, height) -> (path, its ego coverage): Snapshot.ego_coverage's last
# answers (a mask depends only on the path's cells, the radius and the grid)
_EGO_MEMO: dict = {}
EGO_MEMO_MAX = 256


PATH_LOOP_MAX = 20  # distinct path cells beyond which ``dilate`` is quicker than a slice each


def dilate(cells, radius: int, width: int, height: int) -> np.ndarray:
    """``(height, width)`` bool: the cells within Chebyshev ``radius`` of one of ``cells``
    (x, y), the union of their clipped footprints: the marked cells shifted by up to
    ``radius`` along x, then along y."""
    mask = np.zeros((height, width), dtype=bool)
    xs, ys = zip(*cells)
    mask[list(ys), list(xs)] = True
    rows = mask.copy()
    for d in range(1, radius + 1):
        rows[:, d:] |= mask[:, :-d]
        rows[:, :-d] |= mask[:, d:]
    out = rows.copy()
    for d in range(1, radius + 1):
        out[d:] |= rows[:-d]
        out[:-d] |= rows[d:]
    return out
