"""The corrective re-query (the paper), in one place: a UAV whose move broke a rule is asked
again with a section naming the conflicting move.

- ``correction_text``: that section, from a ``world.Violation``, a mapping or a text;
- ``correction_resolver``: the headless runner's hook into ``World.apply``;
- ``conflict_of`` and ``CorrectingPlanner``: the teacher node's side. ``planners.chain.
  IntentChain`` decides with ``planner.score``; ``CorrectingPlanner`` is the planner it is
  given: it asks the teacher plainly, except right after a rejection, when the next question
  carries the conflict read from the ``Rejection`` (duck-typed: no ROS here).
The teacher itself is ``teacher.llm_planner.LLMPlanner`` (``rescore_with_correction``).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Optional

from ..planners.base import ActionValues, Planner, blocked_cells, choose
from ..world.grid import Cell
from ..world.lockstep import Round
from ..world.reasons import reason_kind
from ..world.snapshot import Snapshot

if TYPE_CHECKING:
    from .llm_planner import LLMPlanner


def correction_text(conflict: Any, claimed: Mapping[int, Cell] = {}) -> str:
    """The corrective section for a move that broke a rule. ``conflict``: a
    ``world.Violation`` (``kind``, ``target``, ``other``), a mapping with those keys, or a
    ready text."""
    if isinstance(conflict, str):
        return conflict
    if isinstance(conflict, Mapping):
        get = conflict.get
    else:
        def get(key, default=None):
            return getattr(conflict, key, default)
    target = get("target")
    kind = get("kind", "collision")
    other = get("other")
    if target is None:
        raise ValueError("a conflict needs a target cell (the move that broke a rule)")
    cell = f"[{int(target[0])},{int(target[1])}]"
    if kind == "collision":
        who = f"UAV {other}" if other is not None else "another UAV"
        where = ("has also chosen" if other in claimed else "is on or has chosen")
        what = f"Your move to {cell} collides with {who}, which {where} {cell} this step."
    elif kind == "obstacle":
        what = f"Your move to {cell} enters an obstacle cell."
    else:
        what = f"Your move to {cell} is not allowed ({kind})."
    return (f"{what} Two UAVs may never share a cell and no UAV may enter an obstacle. "
            f"Score {cell} 0 and score the other reachable cells again.")


def correction_resolver(planner: "LLMPlanner"):
    """A ``World.apply`` resolver: the UAVs the simulator's round would send back
    (``world.lockstep.Round.find_conflicts``: of two movers into one cell the later in the
    order, a mover into a staying UAV's cell, any move that breaks another rule) are asked
    again with ``rescore_with_correction`` and each picks its best cell that no other UAV is
    taking, so a headless mission re-decides exactly as one over ROS."""

    def resolve(world, violations, moves):
        snap = world.snapshot()
        round_ = Round(world, max_retries=1)
        for uid, cell in moves.items():
            round_.offer(uid, world.step, cell, 0)
        out: dict[int, Cell] = {}
        for c in round_.find_conflicts(world):
            claimed = {i: cell for i, cell in {**moves, **out}.items() if i != c.uav_id}
            conflict = {"kind": c.kind, "target": c.cell, "other": c.other}
            values = planner.rescore_with_correction(snap, c.uav_id, claimed, conflict)
            blocked = blocked_cells(snap, c.uav_id, claimed) | set(c.blocked)
            out[c.uav_id] = choose(values, blocked, snap.agent(c.uav_id).cell)
        return out

    return resolve


def conflict_of(rejection) -> dict:
    """A ``uav_coverage_msgs/Rejection`` as the conflict ``correction_text`` names: ``kind``
    (collision, obstacle, outside, too_far), ``target`` the refused cell [grid cell], ``other``
    the UAV it conflicts with (None when none)."""
    kind = reason_kind(rejection.reason, default="collision")
    other = int(rejection.other_uav_id)
    return {"kind": kind, "target": (int(rejection.x), int(rejection.y)),
            "other": other if other >= 0 else None, "detail": str(rejection.detail)}


class CorrectingPlanner(Planner):
    """One UAV's view of the shared teacher: ``score`` asks it, with the pending ``conflict``
    (then cleared) when a rejection came."""

    def __init__(self, teacher: "LLMPlanner"):
        self.teacher = teacher
        self.name = teacher.name
        self.conflict: Optional[dict] = None

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        conflict, self.conflict = self.conflict, None
        if conflict is None:
            return self.teacher.score(snap, uav_id, claimed)
        return self.teacher.rescore_with_correction(snap, uav_id, claimed, conflict)
