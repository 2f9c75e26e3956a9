"""The one interface every decision-maker implements: planners, the teacher and the student.

A planner scores every candidate move of one UAV (``ActionValues``: Q in [0, 100] with a
reason). The UAVs decide one after another (the paper's footnote 1): each sees the cells the
UAVs earlier in the order have claimed, and never picks a blocked cell. ``decide_team`` runs
that chain headless; the policy node runs the same ``choose`` for its own UAV.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

from ..world.grid import Cell
from ..world.separation import conflict, near_moves, separation_blocked
from ..world.snapshot import Snapshot


@dataclass(frozen=True)
class ActionValues:
    """The values of every candidate action of one UAV at one step.

    cells:   the candidate cells, as ``Snapshot.actions`` lists them.
    scores:  Q [0, 100] per cell, higher is better.
    reasons: one short reason per cell (may be empty strings).
    source:  who scored them (``greedy``, ``expert``, ``gemini``, ``student``, ...).
    """

    uav_id: int
    cells: tuple[Cell, ...]
    scores: tuple[float, ...]
    reasons: tuple[str, ...]
    source: str

    def __post_init__(self):
        if not (len(self.cells) == len(self.scores) == len(self.reasons)):
            raise ValueError("cells, scores and reasons must have one entry per candidate")


def blocked_cells(snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> set[Cell]:
    """Cells UAV ``uav_id`` must not pick: those claimed by earlier intents, the current
    cells of the other UAVs that have not decided yet (they may stay), and those whose move
    would swap with, or pass closer than ``snap.min_separation`` to, one of those moves
    (``world.separation``: the rules would refuse it)."""
    blocked, others = _held(snap, uav_id, claimed)
    me = snap.by_id.get(uav_id)
    if me is not None and others:
        blocked |= separation_blocked(me.cell, snap.actions(uav_id), others, me.radius,
                                      snap.min_separation)
    return blocked


def first_unblocked(snap: Snapshot, uav_id: int, claimed: dict[int, Cell], cells: Sequence[Cell],
                    ranked: Iterable[int]) -> Optional[int]:
    """The first index of ``ranked`` (into ``cells``, candidates of ``snap.actions``) whose
    cell ``blocked_cells`` would not hold, testing only as far as that one; None when all
    are blocked."""
    held, others = _held(snap, uav_id, claimed)
    me = snap.by_id.get(uav_id)
    near = near_moves(me.cell, others, me.radius, snap.min_separation) if me is not None else []
    sep = snap.min_separation
    for k in ranked:
        c = cells[k]
        if c in held:
            continue
        if near and c != me.cell and any(conflict(me.cell, c, b0, b1, sep) for b0, b1 in near):
            continue
        return k
    return None


def _held(snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> tuple[set, list]:
    """The cells claimed or held by an undecided UAV, and every other UAV's ``(start,
    target)`` (an undecided one staying)."""
    blocked = set(claimed.values())
    others = []
    for a in snap.agents:
        if a.id == uav_id:
            continue
        if a.id in claimed:
            others.append((a.cell, tuple(claimed[a.id])))
        else:
            blocked.add(a.cell)
            others.append((a.cell, a.cell))
    return blocked, others


def choose(values: ActionValues, blocked: Iterable[Cell], current: Cell) -> Cell:
    """The best-scored candidate that is not blocked (ties: the earlier candidate). When every
    candidate is blocked the UAV stays where it is."""
    blocked = set(blocked)
    best: Optional[Cell] = None
    best_score = float("-inf")
    for cell, score in zip(values.cells, values.scores):
        if cell in blocked:
            continue
        if score > best_score:
            best, best_score = cell, score
    return best if best is not None else current


class Planner(ABC):
    """Scores the candidate moves of one UAV. Subclasses set ``name``."""

    name = "planner"

    def reset(self, seed: int = 0) -> None:
        """Called at the start of a mission (seeded planners re-seed here)."""

    @abstractmethod
    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        """Score every cell of ``snap.actions(uav_id)`` given the earlier UAVs' claims."""

    def prepare(self, snap: Snapshot, uav_id: int) -> None:
        """Do ahead the part of ``score(snap, uav_id, ...)`` that the earlier UAVs' claims do
        not change (a chain calls it while it waits for them); ``score`` then gives exactly
        what it gives without it. Default: nothing."""


@dataclass(frozen=True)
class Decision:
    uav_id: int
    cell: Cell
    values: ActionValues


def decide_one(planner: Planner, snap: Snapshot, uav_id: int,
               claimed: dict[int, Cell], extra_blocked: Iterable[Cell] = ()) -> Decision:
    """One UAV's decision in the chain."""
    values = planner.score(snap, uav_id, claimed)
    blocked = blocked_cells(snap, uav_id, claimed) | set(extra_blocked)
    return Decision(uav_id, choose(values, blocked, snap.agent(uav_id).cell), values)


def decide_team(planner: Planner, snap: Snapshot) -> dict[int, Decision]:
    """Every alive UAV decides in ``snap.order``, each seeing the earlier claims."""
    claimed: dict[int, Cell] = {}
    out: dict[int, Decision] = {}
    for uav_id in snap.order:
        d = decide_one(planner, snap, uav_id, claimed)
        claimed[uav_id] = d.cell
        out[uav_id] = d
    return out
