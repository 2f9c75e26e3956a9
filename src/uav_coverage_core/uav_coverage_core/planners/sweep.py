"""The partition-and-sweep baseline: DARP-style regions, each swept in lanes by its UAV.

When it (re)plans, the planner shares the grid among the alive UAVs (``sweep_regions.partition``:
regions grown from the UAVs' cells, balanced so that each holds uncovered free cells in
proportion to its UAV's sweep rate ``3r^2 + 2r``) and gives every UAV a boustrophedon lane
route over the uncovered free cells of its region (``sweep_lanes.lane_route``: rows or columns
``2r + 1`` cells apart, or diagonals ``2r + 3`` apart, waypoints ``r`` cells apart, whichever
route is shortest); ``sweep_regions.balanced_routes`` then re-shares the cells a few rounds so
the routes' lengths [steps] match.

Each step a UAV heads to its next waypoint. Waypoints are skipped once the UAV stands on them,
once their footprint holds nothing of the region left to cover, or when the UAV has not come
closer for ``STUCK_STEPS`` steps (blocked by another UAV or an obstacle). Candidate cells are
scored by, in this order of weight: the Chebyshev distance ``d`` [cells] to the waypoint, how
straight the move heads there (the Euclidean excess over ``d``) and the new cells ``g`` the
footprint would cover outside the claims of UAVs earlier in the decision order::

    v = (D + 1 - d) + 0.5 * (1 - excess / (0.4143 d + eps)) + 0.45 * g / (g_max + 1)
    Q = 100 * v / max(v)                          D = max(width, height)

so the cell that advances the sweep scores 100 and the others are graded by their distance
to it, all in (0, 100]. A UAV whose route is done scores like the frontier greedy planner
(most new cells, then the nearest uncovered cell), which also mops up cells that were missed.

Re-planning: when the set of alive UAVs (ids and radii) changes (a failure or a join), when
the obstacle map differs from the planned one in more than ``MAP_CHANGE`` of the cells, when
more than ``LOST_COVER`` of the free cells became uncovered in one step, when the step goes backwards (a new mission without ``reset``), or
on the first decision. The plan is a pure function of the snapshot it was made on, so it can
be rebuilt from a Snapshot alone (a policy node restarted mid-mission plans again).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..world.grid import Cell, footprint_slices
from ..world.snapshot import Snapshot
from .base import ActionValues, Planner
from .greedy import GreedyPlanner, box_counts, summed_area
from .sweep_regions import balanced_routes

STUCK_STEPS = 3      # steps without coming closer before a waypoint is skipped
MAP_CHANGE = 0.05    # share of the grid's cells whose obstacle state changed: re-plan
LOST_COVER = 0.01    # share of the free cells uncovered since the last step: re-plan


@dataclass
class _Track:
    """One UAV's part of the plan: its region mask, its route and the next waypoint."""

    region: np.ndarray
    route: list[Cell]
    ptr: int = 0
    best_d: int = 1 << 30
    since_better: int = 0
    updated: int = -1           # the step at which ``ptr`` was last brought up to date

    @property
    def target(self) -> Optional[Cell]:
        return self.route[self.ptr] if self.ptr < len(self.route) else None


@dataclass
class _Plan:
    key: tuple                  # (width, height, ((id, radius), ...))
    obstacles: np.ndarray       # the obstacle map the plan was made on
    step: int                   # the step last decided on
    covered_count: int          # covered free cells at ``step``
    made: int                   # the step the plan was made at
    tracks: dict[int, _Track] = field(default_factory=dict)
    labels: Optional[np.ndarray] = None


class SweepPlanner(Planner):
    """Partition and sweep (see the module docstring). Deterministic; ``reset`` drops the plan.

    ``plans`` counts the plans made in the current mission (the first one included)."""

    name = "sweep"

    def __init__(self, balance_rounds: int = 6):
        if balance_rounds < 1:
            raise ValueError(f"balance_rounds must be >= 1, got {balance_rounds}")
        self.balance_rounds = int(balance_rounds)
        self._plan: Optional[_Plan] = None
        self._greedy = GreedyPlanner()
        self.plans = 0

    def reset(self, seed: int = 0) -> None:
        self._plan = None
        self.plans = 0

    # ---------------------------------------------------------------- planning
    @staticmethod
    def _key(snap: Snapshot) -> tuple:
        return (snap.width, snap.height, tuple(sorted((a.id, a.radius) for a in snap.agents)))

    def _needs_plan(self, snap: Snapshot) -> Optional[str]:
        p = self._plan
        if p is None:
            return "first decision"
        if p.key != self._key(snap):
            return "the team changed"
        if snap.step < p.step:
            return "a new mission"
        if np.count_nonzero(p.obstacles != snap.obstacles) > MAP_CHANGE * snap.obstacles.size:
            return "the map changed"
        covered = int(np.count_nonzero(snap.covered & snap.free))
        if p.covered_count - covered > LOST_COVER * max(1, int(snap.free.sum())):
            return "coverage was lost"
        return None

    def _make_plan(self, snap: Snapshot) -> _Plan:
        work = snap.free & ~snap.covered
        agents = sorted(snap.agents, key=lambda a: a.id)
        tracks: dict[int, _Track] = {}
        labels = None
        if agents:
            labels, routes = balanced_routes(work, [a.cell for a in agents],
                                             [a.radius for a in agents], self.balance_rounds)
            for k, a in enumerate(agents):
                tracks[a.id] = _Track(labels == k, routes[k])
        self.plans += 1
        return _Plan(self._key(snap), snap.obstacles.copy(), snap.step,
                     int(np.count_nonzero(snap.covered & snap.free)), snap.step, tracks, labels)

    def plan_for(self, snap: Snapshot) -> _Plan:
        """The plan for ``snap``, made again when ``_needs_plan`` says so."""
        if self._needs_plan(snap) is not None:
            self._plan = self._make_plan(snap)
        p = self._plan
        if snap.step != p.step:
            p.step = snap.step
            p.covered_count = int(np.count_nonzero(snap.covered & snap.free))
        return p

    def regions(self, snap: Snapshot) -> dict[int, np.ndarray]:
        """{uav id: ``(H, W)`` bool region} of the plan for ``snap``."""
        return {uid: t.region.copy() for uid, t in self.plan_for(snap).tracks.items()}

    def routes(self, snap: Snapshot) -> dict[int, list[Cell]]:
        """{uav id: remaining waypoints} of the plan for ``snap``."""
        return {uid: list(t.route[t.ptr:]) for uid, t in self.plan_for(snap).tracks.items()}

    # ---------------------------------------------------------------- following
    @staticmethod
    def _left(snap: Snapshot, track: _Track, cell: Cell, radius: int) -> bool:
        """Whether the footprint at ``cell`` still holds uncovered free cells of the region."""
        sl = footprint_slices(cell, radius, snap.width, snap.height)
        return bool((track.region[sl] & snap.free[sl] & ~snap.covered[sl]).any())

    def _advance(self, snap: Snapshot, uav_id: int, track: _Track) -> None:
        """Bring the waypoint pointer up to date for this step (once per step)."""
        if track.updated == snap.step:
            return
        first = track.updated < 0
        track.updated = snap.step
        a = snap.agent(uav_id)
        while track.target is not None:
            t = track.target
            d = max(abs(t[0] - a.cell[0]), abs(t[1] - a.cell[1]))
            if d == 0 or not self._left(snap, track, t, a.radius):
                track.ptr += 1
                track.best_d, track.since_better = 1 << 30, 0
                continue
            if d < track.best_d:
                track.best_d, track.since_better = d, 0
            elif not first:
                track.since_better += 1
            if track.since_better >= STUCK_STEPS:
                track.ptr += 1
                track.best_d, track.since_better = 1 << 30, 0
                continue
            break

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        cells = snap.actions(uav_id)
        if not cells:
            return ActionValues(uav_id, (), (), (), self.name)
        plan = self.plan_for(snap)
        track = plan.tracks.get(uav_id)
        if track is not None:
            self._advance(snap, uav_id, track)
        target = track.target if track is not None else None
        if target is None:
            return self._helping(snap, uav_id, claimed, cells)
        radius = snap.agent(uav_id).radius
        xs = np.fromiter((c[0] for c in cells), dtype=np.int64, count=len(cells))
        ys = np.fromiter((c[1] for c in cells), dtype=np.int64, count=len(cells))
        dx, dy = np.abs(xs - target[0]), np.abs(ys - target[1])
        d = np.maximum(dx, dy)
        excess = np.hypot(dx, dy) - d
        straight = 1.0 - excess / (0.4143 * d + 1e-9)
        straight[d == 0] = 1.0
        new = self._greedy.new_cells(snap, claimed)
        gains = box_counts(summed_area(new), xs, ys, radius)
        far = max(snap.width, snap.height)
        v = (far + 1 - d) + 0.5 * straight + 0.45 * gains / (gains.max() + 1.0)
        scores = np.minimum(100.0 * v / v.max(), 100.0)   # no 100.00000000000001
        left = len(track.route) - track.ptr
        reasons = tuple(
            f"advances the sweep: lane point {target} (+{g} new cells, {left} waypoints left)"
            if k == 0 else f"{k} cells from lane point {target}, +{g} new cells"
            for k, g in zip(d.tolist(), gains.tolist()))
        return ActionValues(uav_id, tuple(cells), tuple(scores.tolist()), reasons, self.name)

    def _helping(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell],
                 cells: list[Cell]) -> ActionValues:
        """A UAV with no waypoint left scores like the frontier greedy planner."""
        v = self._greedy.score(snap, uav_id, claimed)
        reasons = tuple("sweep done, helping: " + r for r in v.reasons)
        scores = tuple(min(100.0, max(0.0, s)) for s in v.scores)
        return ActionValues(uav_id, v.cells, scores, reasons, self.name)


def describe_plan(planner: SweepPlanner, snap: Snapshot) -> dict:
    """Plain data about the plan for ``snap``: the step it was made at and per UAV the region
    size [cells], the uncovered free cells in it and the waypoints left."""
    plan = planner.plan_for(snap)
    work = snap.free & ~snap.covered
    out = {"plan_made_at_step": plan.made, "uavs": {}}
    for uid, t in plan.tracks.items():
        out["uavs"][uid] = {"region_cells": int(t.region.sum()),
                            "work_cells": int((t.region & work).sum()),
                            "waypoints_left": len(t.route) - t.ptr}
    return out
