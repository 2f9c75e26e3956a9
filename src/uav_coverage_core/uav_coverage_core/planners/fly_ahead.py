"""Flying the team ahead from a snapshot, headless: the model of the world the rollout teacher
(``planners.rollout``) and the expert's choice of plan (``planners.expert``, plan_kind
``flown``) fly their candidates in.

The model is built from the Snapshot alone, so it runs wherever a planner runs and the same
snapshot gives the same flight: the obstacles stay as they are now, no failure or join comes,
the decision order stays the snapshot's. Where that is the world (static obstacles, no events,
the ``id`` order), a flight of a deterministic planner is the mission it would fly from there.
"""
from __future__ import annotations

import math
from typing import Callable, Iterator, Optional

import numpy as np

from ..world.grid import Cell, footprint_slices
from ..world.snapshot import AgentView, Snapshot
from .base import decide_one


def scenario_threshold(tau: float) -> float:
    """The scenario's tau from a snapshot's (the state message carries it as float32, e.g.
    0.99 as 0.99000001): the shortest decimal with the same float32, so that C >= tau is
    tested as the world tests it."""
    for digits in range(1, 10):
        t = round(float(tau), digits)
        if np.float32(t) == np.float32(tau):
            return t
    return float(tau)


def cells_needed(snap: Snapshot) -> int:
    """The fewest covered free cells with C >= tau, as the world tests it (count / free)."""
    n_free = int(np.count_nonzero(~snap.obstacles))
    tau = scenario_threshold(snap.threshold)
    need = math.ceil(tau * n_free)
    while need > 0 and (need - 1) / max(n_free, 1) >= tau:
        need -= 1
    while need < n_free and need / max(n_free, 1) < tau:
        need += 1
    return need


def shortfall(snap: Snapshot) -> int:
    """Covered free cells still missing for tau in ``snap`` (0: reached)."""
    return max(0, cells_needed(snap) - int(np.count_nonzero(snap.covered & ~snap.obstacles)))


class RolloutWorld:
    """The team flown ahead from ``snap`` (the model of the module docstring): cells, the
    covered map and the step; ``apply`` moves every UAV at once and marks the footprints."""

    def __init__(self, snap: Snapshot):
        self.snap0 = snap
        self.step = snap.step
        self.free = ~snap.obstacles
        self.covered = snap.covered.copy()
        self.cells = {a.id: a.cell for a in snap.agents}
        self.radii = {a.id: a.radius for a in snap.agents}
        self.need = cells_needed(snap)
        self.count = int(np.count_nonzero(self.covered & self.free))

    @property
    def shortfall(self) -> int:
        """Covered free cells still missing for tau (0: reached)."""
        return max(0, self.need - self.count)

    def snapshot(self) -> Snapshot:
        s = self.snap0
        agents = tuple(AgentView(a.id, self.cells[a.id], a.radius, (self.cells[a.id],))
                       for a in s.agents)
        return Snapshot(self.step, s.width, s.height, s.threshold, s.obstacles,
                        self.covered.copy(), agents, (), s.plan_epoch, s.min_separation)

    def apply(self, moves: dict[int, Cell]) -> None:
        w, h = self.snap0.width, self.snap0.height
        for i, c in moves.items():
            self.cells[i] = (int(c[0]), int(c[1]))
            sl = footprint_slices(self.cells[i], self.radii[i], w, h)
            cov = self.covered[sl]
            cov |= self.free[sl]
        self.step += 1
        self.count = int(np.count_nonzero(self.covered & self.free))




def _decide(planner, snap: Snapshot, uav_id: int, claims: dict[int, Cell]) -> Cell:
    """The planner's cell: its own ``decide`` when it has one (the expert: no values or
    reasons), else the chain's pick from its ``score``."""
    if hasattr(planner, "decide"):
        return planner.decide(snap, uav_id, claims)
    return decide_one(planner, snap, uav_id, claims).cell


def flight(snap: Snapshot, planner, claims: Optional[dict[int, Cell]] = None,
           after_first: Optional[Callable[[], None]] = None) -> Iterator[RolloutWorld]:
    """The team flown from ``snap`` with every UAV deciding as ``planner`` (changed: give it a
    fresh one or a fork), the UAVs of ``claims`` on their claims this step: the world after
    each step, without end (the caller stops; the next step is decided only when asked for).
    ``after_first``: called once this step's moves are decided (the rollout's replan)."""
    world = RolloutWorld(snap)
    moves = dict(claims or {})
    for j in snap.order:
        if j not in moves:
            moves[j] = _decide(planner, snap, j, moves)
    if after_first is not None:
        after_first()
    while True:
        world.apply(moves)
        yield world
        nxt = world.snapshot()
        moves = {}
        for i in nxt.order:
            moves[i] = _decide(planner, nxt, i, moves)


def fly(snap: Snapshot, planner, step_limit: int,
        claims: Optional[dict[int, Cell]] = None) -> tuple[int, int]:
    """``flight`` until tau or step ``step_limit``: ``(steps flown, covered cells still
    missing for tau)``; 0 missing when tau was reached."""
    for steps, world in enumerate(flight(snap, planner, claims), 1):
        if world.shortfall == 0 or world.step >= step_limit:
            return steps, world.shortfall
    raise AssertionError("unreachable: a flight has no end")
