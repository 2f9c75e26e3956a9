"""One drone's replica of the world, and the rounds it applies itself (onboard coordination).

Every policy node (and the ground observer, which only listens) holds a ``Replica``: the
core's own ``World`` of the same scenario and seed, advanced round by round with the rules the
simulator's round enforces (``world.lockstep.Round``: collisions, separation, re-decisions,
who stays; then ``World.apply``). Inputs are plain data (intents, deadline expiries, swarm
events, a peer's state), so every replica that heard the same intents computes the same next
state, and the unit tests drive it without ROS.

A round of step t: every alive UAV not left out (``absent``) is awaited; it closes when all
are in or ``deadline_s`` passed with no new intent (the first round: ``first_deadline_s``,
a cold start on a lossy link). Conflicts are pinned on UAVs exactly as the simulator pins
them; the culprit decides again and every replica awaits its new attempt. A UAV whose intent
did not come stays and is left out of the next rounds (no one waits for it) until it asks to
return, an event that names the step it applies from, like failures and joins.

Agreement: each intent carries the fingerprint of the state it was decided on. At the close
of a round the replica takes the most common fingerprint among the round's intents and its own
(ties: the one the lowest UAV id holds); when its own is not that one it asks that UAV for
its state (``need_sync``) and starts no round until the state comes (``adopt``).

A drone that hears no peer in a round while others are flying holds its cell: its own move is
not applied and the round starts again at the same step, so it never advances blind; once it
hears the swarm ahead of it, it takes the swarm's state.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Optional

from ..planners.plan_tracker import disagreements as plan_disagreements
from ..planners.waves import flatten, wait_lists
from ..world.grid import Cell
from ..world.lockstep import Conflict, Round, apply_fail, apply_join
from ..world.msg_codec import states_fields
from ..world.world import World
from .fingerprint import world_fingerprint
from .world_codec import decode_world, encode_world

FAIL, JOIN, RETURN = "fail", "join", "return"
AHEAD_STEPS = 3          # [steps] intents this far ahead of the round mean: take a peer's state
RETURN_MARGIN = 4        # [steps] a return applies this many steps after the state it follows


@dataclass(frozen=True, order=True)
class SwarmEvent:
    """A failure, a join or a UAV's return, applied by every replica at the boundary of
    ``step`` (before that step's round)."""

    step: int
    kind: str
    uav_id: int
    radius: int = 0
    start: Optional[Cell] = None


@dataclass
class Closed:
    """What closing a round gave: ``applied`` (the world is at the next step), ``held`` (no
    peer heard: nothing applied, the round starts again), ``need_sync`` (the UAV whose state
    to take), the round's ``disagreements`` (intents whose state fingerprint differed from the
    agreed one) and ``missing`` (UAVs without an intent, left out from now on)."""

    step: int
    applied: bool = False
    held: bool = False
    need_sync: Optional[int] = None
    disagreements: int = 0
    missing: tuple[int, ...] = ()
    moves: dict = field(default_factory=dict)


class Replica:
    """The world replica of UAV ``own_id`` (None: the ground observer, which decides for
    nobody and whose fingerprint does not count)."""

    def __init__(self, world: World, own_id: Optional[int], max_retries: int = 2):
        self.world = world
        self.own = own_id
        self.max_retries = max_retries
        self.absent: set[int] = set()          # alive UAVs not awaited (they stay)
        self.plan_epoch = 0
        self.events: set[SwarmEvent] = set()   # pending, applied at their step
        self.round: Optional[Round] = None
        self.heard: dict[int, dict[int, int]] = {}     # step -> uav -> state fingerprint
        self.buffer: dict[int, list[tuple]] = {}       # step -> intents heard before the round
        self.syncing: Optional[int] = None     # the UAV asked for its state
        self.fp = 0                            # fingerprint of the current state
        self.held_rounds = 0                   # rounds held in a row (no peer heard)
        self.resyncs = 0                       # states taken from a peer

    # ------------------------------------------------------------ fingerprints
    def extra(self) -> tuple:
        return (tuple(sorted(self.absent)), int(self.plan_epoch))

    def fingerprint(self) -> int:
        return world_fingerprint(self.world, self.extra())

    # ------------------------------------------------------------------ rounds
    def begin(self) -> Round:
        """Apply the events due at this step and open its round (call when ``round`` is None,
        the world is not done and no sync is pending)."""
        w = self.world
        for e in sorted(ev for ev in self.events if ev.step <= w.step):
            self.events.discard(e)
            if e.kind == RETURN:
                self.absent.discard(e.uav_id)
            elif e.kind == FAIL:
                apply_fail(w, e.uav_id)
            elif e.kind == JOIN:
                apply_join(w, e.uav_id, e.radius, e.start)
        self.absent &= set(w.alive_ids())
        self.fp = self.fingerprint()
        self.round = Round(w, self.max_retries)
        self.round.leave_out(self.absent)
        self.round.missing.clear()      # left out, not missed: reported by ``absent``
        for args in self.buffer.pop(w.step, []):
            self.offer(*args)
        for s in [s for s in self.buffer if s < w.step]:
            del self.buffer[s]
        for s in [s for s in self.heard if s < w.step - 3]:
            del self.heard[s]
        return self.round

    @property
    def awaits_own(self) -> bool:
        """This replica's UAV decides in the open round."""
        r = self.round
        return r is not None and self.own is not None and self.own in r.awaiting

    def peers_flying(self) -> list[int]:
        return [u for u in self.world.alive_ids() if u != self.own]

    def alone(self) -> bool:
        """Every other flying UAV is left out: a round here has nobody to hear."""
        peers = self.peers_flying()
        return self.own is not None and bool(peers) and set(peers) <= self.absent

    def decision_view(self, chaining: str = "waves", wave_rule: str = "greedy"):
        """The open round as an AgentStates-like object (``planners.chain.IntentChain``
        decides on it exactly as on the simulator's state: the same Snapshot fields)."""
        snap = dataclasses.replace(self.world.snapshot(), plan_epoch=self.plan_epoch)
        m = SimpleNamespace(**states_fields(snap))
        m.agents = [SimpleNamespace(**a) for a in m.agents]
        m.wait_count, m.wait_for = [], []
        if chaining == "waves":   # its own list and those after it (IntentChain.claimed)
            order = list(snap.order)
            after = order[order.index(self.own):] if self.own in order else None
            waits = wait_lists(snap, wave_rule, only=after)
            waits = {u: tuple(j for j in js if j not in self.absent) for u, js in waits.items()}
            m.wait_count, m.wait_for = flatten(snap.order, waits)
        return m

    def offer(self, uav_id: int, step: int, cell: Cell, attempt: int, state_fp: int = 0,
              plan_fp: int = 0) -> str:
        """An intent heard (this UAV's own included). ``accepted``, ``buffered`` (for a later
        step), ``stale`` (an earlier step), or the round's verdict."""
        if attempt == 0 and state_fp:
            self.heard.setdefault(int(step), {}).setdefault(int(uav_id), int(state_fp))
        r = self.round
        if r is None or step > r.step:
            if self.round is None and step == self.world.step or step > self.world.step:
                self.buffer.setdefault(int(step), []).append(
                    (uav_id, step, cell, attempt, state_fp, plan_fp))
                return "buffered"
            return "stale"
        return r.offer(uav_id, step, cell, attempt, plan_fp)

    def ahead(self) -> Optional[int]:
        """When intents were heard for a step more than ``AHEAD_STEPS`` past this round's,
        or (while this drone holds for want of peers) for any later step: the UAV to take the
        state from. Closer than that, the intents it holds let it catch up by itself (a state
        over a lossy radio takes longer than a few rounds)."""
        newest = max(self.heard, default=-1)
        step = self.world.step
        if newest <= step or (newest <= step + AHEAD_STEPS and not self.held_rounds):
            return None
        return self.agreed(newest)[1]

    def agreed(self, step: int) -> tuple[int, Optional[int]]:
        """``(fingerprint, holder)``: the most common state fingerprint among the first
        intents heard for ``step`` (this replica's own counted when it is there), ties to the
        one the lowest UAV id holds, and the lowest UAV id holding it (None: only this one)."""
        fps = dict(self.heard.get(step, {}))
        if self.own is not None and step == self.world.step and self.fp:
            fps[self.own] = self.fp
        if not fps:
            return self.fp, None
        count: dict[int, int] = {}
        for f in fps.values():
            count[f] = count.get(f, 0) + 1
        best = min(count, key=lambda f: (-count[f], min(u for u, g in fps.items() if g == f)))
        holders = sorted(u for u, g in fps.items() if g == best and u != self.own)
        return best, (holders[0] if holders else None)

    def expire(self) -> list[int]:
        """The phase's deadline passed: the UAVs still awaited stay (``Round.expire``)."""
        return self.round.expire() if self.round is not None else []

    def close_phase(self) -> tuple[list[Conflict], Optional[Closed]]:
        """Close the phase: ``(conflicts, None)`` when a retry phase begins (the culprits
        decide again), else ``([], closed)`` with the round applied, held or out of sync."""
        r = self.round
        conflicts = r.next_phase(self.world)
        if conflicts:
            return conflicts, None
        return [], self._finish(r)

    def _finish(self, r: Round) -> Closed:
        self.round = None
        heard = self.heard.get(r.step, {})
        agreed, holder = self.agreed(r.step)
        n_dis = sum(1 for u, f in heard.items() if f != agreed and u != self.own)
        n_dis += int(self.own is not None and self.fp != agreed)
        if self.fp != agreed and holder is not None:
            self.syncing = holder
            return Closed(r.step, need_sync=holder, disagreements=n_dis)
        peers = [u for u in r.order if u != self.own]
        if self.own is not None and peers and not any(u in r.intents for u in peers):
            self.held_rounds += 1         # nobody heard: hold, do not advance blind
            return Closed(r.step, held=True, disagreements=n_dis)
        self.held_rounds = 0
        moves = r.moves()
        missing = tuple(sorted(r.missing))
        self.absent |= set(missing)
        if plan_disagreements(r.fingerprints.values()):
            self.plan_epoch = self.world.step + 1
        self.world.apply(moves)
        return Closed(r.step, applied=True, disagreements=n_dis, missing=missing, moves=moves)

    # ------------------------------------------------------------ events, sync
    def add_event(self, event: SwarmEvent) -> None:
        self.events.add(event)

    def return_event(self) -> Optional[SwarmEvent]:
        """This UAV is left out in the agreed state: the event that brings it back."""
        if self.own is None or self.own not in self.absent:
            return None
        return SwarmEvent(self.world.step + RETURN_MARGIN, RETURN, self.own)

    def state_bytes(self) -> bytes:
        """This replica's state for a peer that asked (``adopt`` on the other side)."""
        extra = {"absent": sorted(self.absent), "plan_epoch": self.plan_epoch,
                 "events": [[e.step, e.kind, e.uav_id, e.radius,
                             None if e.start is None else list(e.start)]
                            for e in sorted(self.events)]}
        return encode_world(self.world, extra)

    def adopt(self, blob: bytes) -> int:
        """Take a peer's state (ValueError: refused, nothing changes). Returns its step; the
        open round is dropped and the next ``begin`` opens the state's round."""
        world, extra = decode_world(self.world.scenario, blob)
        self.world = world
        self.absent = {int(u) for u in extra.get("absent", ())}
        self.plan_epoch = int(extra.get("plan_epoch", 0))
        for s, kind, uid, radius, start in extra.get("events", ()):
            self.events.add(SwarmEvent(int(s), str(kind), int(uid), int(radius),
                                       None if start is None else (int(start[0]), int(start[1]))))
        self.round, self.syncing, self.held_rounds = None, None, 0
        self.resyncs += 1
        return world.step
