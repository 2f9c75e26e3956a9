"""The corrective re-query (the paper): a rejected UAV is asked again with a section naming the
conflicting move, through ``LLMPlanner.rescore_with_correction``.

``uav_policy_node.chain.IntentChain`` decides with ``planner.score``; ``CorrectingPlanner``
is the planner it is given: it asks the teacher plainly, except right after a rejection, when
the next question carries the conflict. ROS-free but for the message it reads (duck-typed).
"""
from __future__ import annotations

from typing import Optional

from uav_coverage_core.planners.base import ActionValues, Planner
from uav_coverage_core.teacher.llm_planner import LLMPlanner
from uav_coverage_core.world.grid import Cell
from uav_coverage_core.world.snapshot import Snapshot
from uav_coverage_sim.lockstep import REASON_CODES

KINDS = {code: kind for kind, code in REASON_CODES.items()}   # Rejection.reason -> kind


def conflict_of(rejection) -> dict:
    """A ``uav_coverage_msgs/Rejection`` as the conflict ``correction_text`` names: ``kind``
    (collision, obstacle, outside, too_far), ``target`` the refused cell [grid cell], ``other``
    the UAV it conflicts with (None when none)."""
    kind = KINDS.get(int(rejection.reason), "collision")
    other = int(rejection.other_uav_id)
    return {"kind": kind, "target": (int(rejection.x), int(rejection.y)),
            "other": other if other >= 0 else None, "detail": str(rejection.detail)}


class CorrectingPlanner(Planner):
    """One UAV's view of the shared teacher: ``score`` asks it, with the pending ``conflict``
    (then cleared) when a rejection came."""

    def __init__(self, teacher: LLMPlanner):
        self.teacher = teacher
        self.name = teacher.name
        self.conflict: Optional[dict] = None

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        conflict, self.conflict = self.conflict, None
        if conflict is None:
            return self.teacher.score(snap, uav_id, claimed)
        return self.teacher.rescore_with_correction(snap, uav_id, claimed, conflict)
