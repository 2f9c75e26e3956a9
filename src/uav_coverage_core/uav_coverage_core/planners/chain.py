"""Intent chaining for one UAV, ROS-free (the paper's footnote 1).

At step t the UAVs decide in the state's ``decision_order``. The first decides at once; the
k-th decides once it holds the intents of the k-1 before it for step t (strict chaining), or
with decision waves only those of its wait list in the state (``wait_count`` / ``wait_for``,
``planners.waves``: the earlier UAVs whose claims can change its decision), or once
``deadline_s`` has passed with no news, with what it has. The wait is counted from the
state's arrival or from the last intent it heard from a UAV it waits for, whichever is later:
a long chain of deciders that are slow but alive (30 UAVs on one host) is never cut short,
so the mission stays the headless one, while a UAV that sends nothing costs one deadline. The cells claimed by the
intents it holds are never picked (``planners.base.decide_one``). After a rejection it decides
again with the rejection's blocked cells excluded. The policy node (one chain) and the teacher
node (one per UAV it teaches) feed this class messages and a clock and publish what it
returns.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional

from ..world.grid import Cell
from ..world.msg_codec import snapshot_from_states
from ..world.snapshot import Snapshot
from .base import Decision, Planner, decide_one
from .plan_tracker import plan_fingerprint
from .waves import wait_list_of

KEEP_STEPS = 3   # intents are kept for this many steps back (they may arrive before the state)


@dataclass(frozen=True)
class Choice:
    """What to publish: the decision for ``step``, its attempt and the backend's time [ms]."""

    step: int
    attempt: int
    decision: Decision
    decision_time_ms: float
    plan_fingerprint: int = 0       # the onboard lane plan decided on (0: the backend has none)


class IntentChain:
    """The chaining state of UAV ``uav_id`` deciding with ``planner``. ``waves``: wait only for
    the state's wait list of this UAV (strict chaining when the state has none); False:
    always for every UAV before it (a decider that reads every earlier move, the LLM).
    ``min_separation`` [cells]: the simulator's rule the planner avoids (world.separation;
    None: the default the state's snapshot carries)."""

    def __init__(self, uav_id: int, planner: Planner, deadline_s: float, waves: bool = True,
                 min_separation: Optional[float] = None):
        self.uav_id = uav_id
        self.min_separation = min_separation
        self.waves = waves
        self.planner = planner
        self.deadline_s = deadline_s
        self.msg = None                    # the AgentStates of the step being decided
        self.step: Optional[int] = None    # its step (None: not flying)
        self.newest: Optional[int] = None  # the newest step heard (older states are stale)
        self.order: tuple[int, ...] = ()   # its decision order
        self._snap: Optional[Snapshot] = None
        self.state_t = 0.0                 # monotonic [s] when the state arrived
        self.progress_t = 0.0              # ... or, if later, the last awaited intent came
        self.waiting = False               # a state is in and this UAV has not decided yet
        self.progressed = False            # the last on_intent restarted the wait
        self.before: tuple[int, ...] = ()  # UAVs it waits for (ahead of it in the order)
        self.attempt = 0
        self.intents: dict[int, dict[int, tuple[Cell, int]]] = {}  # step -> uav -> (cell, attempt)

    # ----------------------------------------------------------------- input
    def on_state(self, msg, now: Optional[float] = None) -> Optional[Choice]:
        """A new AgentStates. Returns a Choice to publish when this UAV can decide at once."""
        order = [int(u) for u in msg.decision_order]
        step = int(msg.step)
        if self.newest is not None and step < self.newest and order:
            return None     # an older state replayed or repaired after a newer one: stale
        self.newest = step if order else None    # a mission over: the next may start at 0
        self._prune(step)
        if self.uav_id not in order:
            self.msg, self.step, self._snap = None, None, None   # not flying, or mission over
            self.waiting = False
            return None
        snap = self._decode(msg)     # ValueError (a corrupt state): nothing changes here
        self.msg, self.step, self.order, self._snap = msg, step, tuple(order), snap
        self.state_t = time.monotonic() if now is None else now
        self.progress_t = self.state_t
        if self.waves:
            self.before = wait_list_of(order, getattr(msg, "wait_count", ()),
                                       getattr(msg, "wait_for", ()), self.uav_id)
        else:
            self.before = tuple(order[:order.index(self.uav_id)])
        self.attempt = 0
        self.waiting = True
        return self._maybe_decide(self.state_t)

    def on_intent(self, step: int, uav_id: int, cell: Cell, attempt: int,
                  now: Optional[float] = None) -> Optional[Choice]:
        """An intent heard on the sequencing topic (its own ones included). One from a UAV
        this one waits for restarts the wait (``progressed`` tells the caller's timer)."""
        self.progressed = False
        if uav_id == self.uav_id:
            return None
        per_step = self.intents.setdefault(int(step), {})
        known = per_step.get(uav_id)
        if known is None or attempt >= known[1]:
            per_step[uav_id] = ((int(cell[0]), int(cell[1])), int(attempt))
        if step == self.step:
            now = time.monotonic() if now is None else now
            if self.waiting and uav_id in self.before:
                self.progress_t = max(self.progress_t, now)
                self.progressed = True
            return self._maybe_decide(now)
        return None

    def on_deadline(self, now: Optional[float] = None) -> Optional[Choice]:
        """Called by the node's timer: decide if the wait for the UAVs ahead is over."""
        return self._maybe_decide(time.monotonic() if now is None else now)

    def on_rejection(self, step: int, attempt: int, blocked: list[Cell]) -> Optional[Choice]:
        """The simulator refused this UAV's intent ``attempt`` for ``step``: decide again
        without ``blocked``. Rejections for another step or an older attempt are ignored."""
        if self.step is None or step != self.step or self.waiting or attempt != self.attempt:
            return None
        self.attempt = attempt + 1
        return self._decide(extra_blocked=blocked)

    # ------------------------------------------------------------- deciding
    def _decode(self, msg) -> Snapshot:
        snap = snapshot_from_states(msg)
        if self.min_separation is not None:
            import dataclasses
            snap = dataclasses.replace(snap, min_separation=float(self.min_separation))
        return snap

    @property
    def snap(self) -> Optional[Snapshot]:
        """The Snapshot of the current state (decoded as it came: a corrupt one is refused in
        ``on_state``)."""
        if self._snap is None and self.msg is not None:
            self._snap = self._decode(self.msg)
        return self._snap

    @property
    def pending(self) -> tuple[int, ...]:
        """The UAVs ahead whose intent for this step has not come yet."""
        if self.step is None:
            return ()
        have = self.intents.get(self.step, {})
        return tuple(u for u in self.before if u not in have)

    def time_left(self, now: Optional[float] = None) -> float:
        """Seconds [s] until the wait for the UAVs ahead is over (<= 0: over): ``deadline_s``
        after the state came or the last intent it waits for, whichever is later."""
        now = time.monotonic() if now is None else now
        return self.progress_t + self.deadline_s - now

    def _maybe_decide(self, now: float) -> Optional[Choice]:
        if not self.waiting:
            return None
        if self.pending and self.time_left(now) > 0:
            return None
        return self._decide()

    def claimed(self) -> dict[int, Cell]:
        """The cells claimed at this step by the other UAVs' intents, in decision order: the
        UAVs ahead, and any behind that decided already after a missed deadline (one that
        should have waited for this UAV). A UAV behind that does not wait for this one (it
        decided in an earlier wave) is left out, as strict chaining would not have it yet."""
        have = self.intents.get(self.step, {})
        k = self.order.index(self.uav_id)
        counts = getattr(self.msg, "wait_count", ()) if self.waves else ()
        flat = getattr(self.msg, "wait_for", ()) if self.waves else ()
        return {u: have[u][0] for i, u in enumerate(self.order)
                if u in have and u != self.uav_id
                and (i < k or self.uav_id in wait_list_of(self.order, counts, flat, u))}

    def prepare(self) -> float:
        """While this UAV waits for the ones ahead: the planner's work that their claims do
        not change (``Planner.prepare``, e.g. the lane-plan update), so that the decision
        once their intents are in is shorter and gives the same move. Returns the time it
        took [ms] (0 when there is nothing to wait for). An error there is left for the
        decision, which does the same work again and reports it."""
        if not self.waiting or self.snap is None:
            return 0.0
        t0 = time.perf_counter()
        try:
            self.planner.prepare(self.snap, self.uav_id)
        except Exception:  # noqa: BLE001 - the decision raises it in its place
            pass
        return (time.perf_counter() - t0) * 1e3

    def _decide(self, extra_blocked=()) -> Choice:
        self.waiting = False
        t0 = time.perf_counter()
        decision = decide_one(self.planner, self.snap, self.uav_id, self.claimed(), extra_blocked)
        ms = (time.perf_counter() - t0) * 1e3
        return Choice(self.step, self.attempt, decision, ms, plan_fingerprint(self.planner))

    def _prune(self, step: int) -> None:
        for s in [s for s in self.intents if s < step - KEEP_STEPS or s > step + KEEP_STEPS]:
            del self.intents[s]
