"""One lockstep round of the simulator, ROS-free: collect an intent per alive UAV for step t,
find the intents that break a rule, ask those UAVs again (bounded), then hand the moves to
``World.apply``.

The simulator node feeds it intents and deadline expiries and sends what it returns
(rejections) over ROS; everything here is plain data, so it is unit-testable without ROS.
Cells are ``(x, y)`` grid cells [map frame]; steps are world steps.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from uav_coverage_core.world.grid import Cell
from uav_coverage_core.world.reasons import REASON_CODES  # noqa: F401 (Conflict.kind's table)
from uav_coverage_core.world.world import World


@dataclass(frozen=True)
class Conflict:
    """An intent the simulator refuses: ``uav_id`` must decide again without ``blocked``.

    kind:    one of REASON_CODES.
    cell:    the refused cell.
    other:   the UAV it conflicts with (collisions), else None.
    attempt: the attempt that was refused.
    blocked: the cells the UAV must not pick next (the other UAVs' targets and ``cell``).
    """

    uav_id: int
    kind: str
    cell: Cell
    other: Optional[int]
    attempt: int
    blocked: tuple[Cell, ...]
    detail: str


class Round:
    """The round of step ``world.step``. Phases: ``collect`` (first intents, until all alive
    UAVs have sent one or the deadline passed), then up to ``max_retries`` ``retry`` phases
    (only the rejected UAVs are awaited), then ``closed``."""

    def __init__(self, world: World, max_retries: int):
        self.step = world.step
        self.order: list[int] = world.decision_order()
        self.current: dict[int, Cell] = world.positions()
        self.max_retries = max_retries
        self.intents: dict[int, Cell] = {}
        self.attempts: dict[int, int] = {}
        self.fingerprints: dict[int, int] = {}   # first intent's plan fingerprint per UAV
        self.awaiting: set[int] = set(self.order)
        self.missing: set[int] = set()
        self.rejected: set[int] = set()
        self.conflicts: list[Conflict] = []   # every rejection sent this round
        self.retries = 0
        self.phase = "collect"

    # ----------------------------------------------------------------- input
    def offer(self, uav_id: int, step: int, cell: Cell, attempt: int,
              plan_fingerprint: int = 0) -> str:
        """Take an intent (and, from a UAV's first one, its plan fingerprint). Returns ``accepted``, ``stale`` (for another step), ``unknown`` (not
        an alive UAV of this step), or ``ignored`` (not awaited now: a late first intent of a
        UAV reported missing, a repeat, or an old attempt)."""
        if step != self.step:
            return "stale"
        if uav_id not in self.current:
            return "unknown"
        if uav_id not in self.awaiting or self.phase == "closed":
            return "ignored"
        if self.phase == "retry" and attempt <= self.attempts.get(uav_id, -1):
            return "ignored"
        self.intents[uav_id] = (int(cell[0]), int(cell[1]))
        self.attempts[uav_id] = int(attempt)
        self.fingerprints.setdefault(uav_id, int(plan_fingerprint))
        self.awaiting.discard(uav_id)
        return "accepted"

    @property
    def complete(self) -> bool:
        """Every awaited intent is in: the phase can close before its deadline."""
        return not self.awaiting

    def leave_out(self, uids) -> None:
        """UAVs that no node decides for (``sim_node``: none listens on their rejection
        topic): not awaited; they stay where they are and are reported missing."""
        for uid in set(uids) & self.awaiting:
            self.awaiting.discard(uid)
            self.missing.add(uid)

    def expire(self) -> list[int]:
        """The deadline of the phase passed: UAVs still awaited stay where they are. In the
        collect phase they are reported missing. Returns them."""
        late = sorted(self.awaiting)
        for uid in late:
            self.intents.pop(uid, None)
            if self.phase == "collect":
                self.missing.add(uid)
        self.awaiting.clear()
        return late

    # ------------------------------------------------------------- the rules
    def targets(self) -> dict[int, Cell]:
        """Every alive UAV's cell at t+1 as asked now (no intent: it stays)."""
        return {uid: self.intents.get(uid, self.current[uid]) for uid in self.order}

    def find_conflicts(self, world: World) -> list[Conflict]:
        """The intents that break a rule (``World.check_moves``), each pinned on the UAV that
        should decide again: for a collision, the one moving into a cell that a staying UAV
        holds, or, of two movers, the later in the decision order (the earlier claimed first).
        A UAV without an intent is never asked. One conflict per UAV."""
        targets = self.targets()
        out: dict[int, Conflict] = {}
        for v in world.check_moves(targets):
            culprit, other = v.uav_id, v.other
            if v.kind == "collision" and other is not None:
                if self._stays(culprit, targets):
                    culprit, other = other, culprit
            if culprit in out or culprit not in self.intents or self._stays(culprit, targets):
                continue
            blocked = {c for uid, c in targets.items() if uid != culprit}
            blocked.add(v.target)
            blocked |= air_blocked(world, culprit, targets)
            out[culprit] = Conflict(culprit, v.kind, v.target, other,
                                    self.attempts.get(culprit, 0), tuple(sorted(blocked)),
                                    _detail(culprit, v.kind, v.target, other, self.step))
        return [out[uid] for uid in self.order if uid in out]

    def _stays(self, uid: int, targets: dict[int, Cell]) -> bool:
        return targets[uid] == self.current[uid]

    def next_phase(self, world: World) -> list[Conflict]:
        """Close the current phase. Returns the conflicts to send back (a retry phase begins
        and awaits those UAVs), or [] when the round is closed and ``moves()`` is final."""
        conflicts = self.find_conflicts(world) if self.retries < self.max_retries else []
        if not conflicts:
            self.phase = "closed"
            return []
        self.retries += 1
        self.phase = "retry"
        for c in conflicts:
            self.rejected.add(c.uav_id)
            self.awaiting.add(c.uav_id)
        self.conflicts.extend(conflicts)
        return conflicts

    def moves(self) -> dict[int, Cell]:
        """The moves for ``World.apply``: intents in, missing UAVs absent (they stay). What
        still breaks a rule after the last retry is settled by the world (the UAV stays)."""
        return dict(self.intents)


def stale_conflict(uav_id: int, step: int, cell: Cell, attempt: int, current_step: int) -> Conflict:
    """The answer to an intent for another step than the one being decided."""
    return Conflict(uav_id, "stale", (int(cell[0]), int(cell[1])), None, attempt, (),
                    f"UAV {uav_id}: the intent is for step {step}, but step {current_step} "
                    "is being decided")


def air_blocked(world: World, uid: int, targets: dict[int, Cell]) -> set:
    """The cells whose move would swap with or pass too close to another UAV's target move
    (``world.separation``): the rejected UAV must not pick them either."""
    from uav_coverage_core.world.separation import separation_blocked

    u = world.uavs[uid]
    others = [(world.uavs[j].cell, c) for j, c in targets.items() if j != uid]
    return separation_blocked(u.cell, world.actions(uid), others, u.radius,
                              world.scenario.min_separation)


def _detail(uid: int, kind: str, cell: Cell, other: Optional[int], step: int) -> str:
    where = f"cell ({cell[0]}, {cell[1]})"
    if kind == "collision":
        return f"UAV {uid} at step {step}: {where} is held or claimed by UAV {other}"
    if kind == "obstacle":
        return f"UAV {uid} at step {step}: {where} holds an obstacle"
    if kind == "outside":
        return f"UAV {uid} at step {step}: {where} is outside the grid"
    if kind == "swap":
        return f"UAV {uid} at step {step}: {where} would swap cells with UAV {other}"
    if kind == "separation":
        return (f"UAV {uid} at step {step}: the move to {where} passes closer than the minimum "
                f"separation to UAV {other}'s move")
    return f"UAV {uid} at step {step}: {where} is farther than its radius"


# ------------------------------------------------ failures and joins at a step boundary
MAX_JOIN_RADIUS = 10   # [cells] AddUav.srv's radius range is 1..10


def apply_fail(world: World, uav_id: int) -> dict:
    """Fail UAV ``uav_id`` now (between steps): the fields of a FailUav response."""
    u = world.uavs.get(uav_id)
    if u is None:
        return {"success": False, "step": world.step,
                "message": f"UAV {uav_id} is unknown; flying: {world.alive_ids()}"}
    if not u.alive:
        return {"success": False, "step": world.step, "message": f"UAV {uav_id} has already failed"}
    world.fail_uav(uav_id)
    return {"success": True, "step": world.step,
            "message": f"UAV {uav_id} failed at step {world.step}"}


def apply_join(world: World, uav_id: int, radius: int, start: Optional[Cell]) -> dict:
    """Add UAV ``uav_id`` now (between steps) at ``start`` (None: a cell drawn from the seed;
    a taken start: the nearest free cell): the fields of an AddUav response."""
    from uav_coverage_core.scenario.model import UavSpec
    from uav_coverage_core.world.grid import in_grid

    fail = {"success": False, "step": world.step, "x": 0, "y": 0}
    if uav_id in world.uavs and world.uavs[uav_id].alive:
        return {**fail, "message": f"UAV {uav_id} is already flying; pick another id"}
    if not 1 <= radius <= MAX_JOIN_RADIUS:
        return {**fail, "message": f"radius {radius} is outside 1..{MAX_JOIN_RADIUS} [cells]"}
    if start is not None and not in_grid(start, world.width, world.height):
        return {**fail, "message": f"start {tuple(start)} is outside the {world.width}x"
                                   f"{world.height} grid"}
    try:
        cell = world.add_uav(UavSpec(int(uav_id), int(radius), start))
    except ValueError as e:
        return {**fail, "message": str(e)}
    return {"success": True, "step": world.step, "x": int(cell[0]), "y": int(cell[1]),
            "message": f"UAV {uav_id} (radius {radius}) joined at step {world.step} on "
                       f"cell ({cell[0]}, {cell[1]})"}
