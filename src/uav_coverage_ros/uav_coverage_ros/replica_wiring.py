"""Onboard coordination over ROS: a core ``Replica`` wired to topics and timers.

The policy node (``own`` = its UAV) and the ground observer (``own`` None) both hold one.
The wiring feeds the replica every intent heard on ``/swarm/intents`` (the node hands them
over: it subscribes once, raw), expires the round's phases with a timer, asks a peer for its
state on ``/swarm/sync`` when the replica is out of agreement or behind the swarm, answers
such requests, and takes ``/swarm/events`` (failures, joins, returns) with the step they
apply from. What to decide and publish stays with the node: ``on_round`` (a round opened),
``on_conflict`` (its UAV must decide again), ``on_closed`` (a round closed: applied or held),
``on_adopt`` (a peer's state was taken; it gets the replica's world from before).
All the rules are the core's (``uav_coverage_core.consensus.replica``).
"""
from __future__ import annotations

import time
from typing import Callable, Optional

from uav_coverage_msgs.msg import SwarmEvent as EventMsg
from uav_coverage_msgs.msg import SwarmSync

from uav_coverage_core.consensus.replica import FAIL, JOIN, RETURN, Replica, SwarmEvent
from uav_coverage_core.topics import GROUND_ID as GROUND   # the observer's id
from uav_coverage_core.topics import EVENTS_TOPIC, SYNC_TOPIC, sync_state_topic

from . import qos
from .events import NO_PUB_EVENTS, NO_SUB_EVENTS

SYNC_RETRY_MAX_S = 5.0       # [s] an unanswered request is sent again after 4 deadlines, at most
STATE_MATCH_S = 3.0          # [s] an answer waits this long for its writer to be matched
AHEAD_WAIT_S = 0.25          # [s] a round open this long may conclude that the swarm is ahead
OBSERVER_AHEAD_WAIT_S = 4.0  # [s] the observer's: longer than Fast DDS's 3 s repair of a lost
                             # sample, since a resync leaves the steps between out of its bag
KINDS = {FAIL: EventMsg.FAIL, JOIN: EventMsg.JOIN, RETURN: EventMsg.RETURN}
KIND_NAMES = {v: k for k, v in KINDS.items()}


def event_msg(e: SwarmEvent) -> EventMsg:
    m = EventMsg()
    m.step, m.kind, m.uav_id, m.radius = int(e.step), KINDS[e.kind], int(e.uav_id), int(e.radius)
    m.has_start = e.start is not None
    if e.start is not None:
        m.x, m.y = int(e.start[0]), int(e.start[1])
    return m


class ReplicaWiring:
    def __init__(self, node, replica: Replica, *, deadline_s: float, first_deadline_s: float,
                 on_round: Callable[[], None], on_closed: Callable[[object], None],
                 on_conflict: Callable[[object], None] = lambda c: None,
                 on_adopt: Callable[[object], None] = lambda before: None,
                 ahead_wait_s: Optional[float] = None, sync_on_lost: bool = False):
        self.node, self.replica = node, replica
        self.deadline_s, self.first_deadline_s = float(deadline_s), float(first_deadline_s)
        self.on_round, self.on_closed, self.on_conflict = on_round, on_closed, on_conflict
        self.on_adopt = on_adopt
        # an intent of a later step from a UAV the open round still awaits: its intent of this
        # round was lost (a reliable writer delivers in order; one that kept fewer samples
        # than a late-matched reader missed drops the oldest). The observer, which nobody
        # waits for, asks for the state at once instead of closing the round without it
        self.sync_on_lost = bool(sync_on_lost)
        self.probe_step: Optional[int] = None   # the step whose round asked for a state
        self.me = GROUND if replica.own is None else int(replica.own)
        self.sync_pub = node.create_publisher(SwarmSync, SYNC_TOPIC, qos.SYNC,
                                              event_callbacks=NO_PUB_EVENTS)
        # a state goes only to the one who asked, on its own topic: a 2 KB state sent to every
        # node of the swarm would fill the radios of a lossy link just when it is needed. The
        # writer to a peer is made at its first request (endpoints cost discovery bytes) and
        # the answer waits until it is matched (``_send_states``)
        self.state_pubs: dict[int, object] = {}
        self.outbox: dict[int, tuple] = {}     # requester -> (state message, monotonic [s])
        node.create_subscription(SwarmSync, sync_state_topic(self.me), self._on_sync, qos.SYNC,
                                 event_callbacks=NO_SUB_EVENTS)
        self.event_pub = node.create_publisher(EventMsg, EVENTS_TOPIC, qos.EVENTS,
                                               event_callbacks=NO_PUB_EVENTS)
        node.create_subscription(SwarmSync, SYNC_TOPIC, self._on_sync, qos.SYNC,
                                 event_callbacks=NO_SUB_EVENTS)
        node.create_subscription(EventMsg, EVENTS_TOPIC, self._on_event, qos.EVENTS,
                                 event_callbacks=NO_SUB_EVENTS)
        node.create_timer(0.02, lambda: self.outbox and self._send_states())
        self.timer = node.create_timer(self.deadline_s, self._on_deadline)
        self.timer.cancel()
        self.first_timer = node.create_timer(self.first_deadline_s, self._on_deadline)
        self.first_timer.cancel()
        # the observer's first round (its longer deadline) probes after a plain one
        self.probe_timer = node.create_timer(self.deadline_s, self._on_probe_timer)
        self.probe_timer.cancel()
        self.later = None              # one-shot: a held round starts again, a sync is retried
        self.started = False
        self.final_told = False
        self.accepted = 0              # intents accepted in the open phase
        # requester -> (monotonic [s], its step) of the last answer: a repeat of the same
        # request within 0.2 s is not answered twice; a request from a later step is
        self.answered: dict[int, tuple] = {}
        self.last_disagreements = 0
        self.disagreement_rounds = 0
        self.sync_t = 0.0
        self.round_t = 0.0             # monotonic [s] the open round began
        self.ahead_wait_s = (min(AHEAD_WAIT_S, self.deadline_s / 4) if ahead_wait_s is None
                             else float(ahead_wait_s))

    # ------------------------------------------------------------------ rounds
    def start(self) -> None:
        if not self.started:
            self.started = True
            self._begin()

    def _begin(self) -> None:
        rep = self.replica
        if rep.syncing is not None:
            return
        if rep.world.done:           # the final state (taken from a peer, or reached): say it
            if not self.final_told:
                self.final_told = True
                self.on_round()
            return
        rep.begin()
        self.round_t = time.monotonic()
        self.accepted = len(rep.round.intents)
        self._arm(self._first())
        if self.sync_on_lost and self._first():
            self.probe_timer.reset()
        self.on_round()
        self._maybe_close()

    def _on_probe_timer(self) -> None:
        self.probe_timer.cancel()
        self.probe()

    def _first(self) -> bool:
        """The open round is the mission's first (its every phase waits the longer deadline)."""
        return self.replica.world.step == 0 and not self.replica.resyncs

    def _arm(self, first: bool = False) -> None:
        """(Re)start the phase's deadline: ``first_deadline_s`` for the mission's first
        round (a cold start on a lossy link), else ``deadline_s``."""
        self.timer.cancel()
        self.first_timer.cancel()
        (self.first_timer if first else self.timer).reset()

    def offer(self, k) -> str:
        """An intent heard (``intent_cdr.IntentKey`` with ``state_fingerprint``)."""
        rep = self.replica
        verdict = rep.offer(k.uav_id, k.step, (k.x, k.y), k.attempt,
                            getattr(k, "state_fingerprint", 0), k.plan_fingerprint)
        if verdict == "accepted":
            self.accepted += 1
            if rep.round is not None and not rep.round.complete:
                self._arm(self._first())
            self._maybe_close()
        elif (self.sync_on_lost and verdict == "buffered" and rep.syncing is None
              and rep.round is not None and int(k.uav_id) in rep.round.awaiting):
            peer = rep.agreed(int(k.step))[1]
            self._request(int(k.uav_id) if peer is None else peer)
        elif rep.syncing is None and self.started and (
                time.monotonic() - self.round_t >= self.ahead_wait_s):
            # intents of later steps: only after a while, since intents of different senders
            # may arrive out of order (one of this round still on its way)
            peer = rep.ahead()
            if peer is not None:
                self._request(peer)
        return verdict

    def _maybe_close(self) -> None:
        r = self.replica.round
        if r is not None and r.complete and self.accepted:
            self._close()

    def _on_deadline(self) -> None:
        self.timer.cancel()
        self.first_timer.cancel()
        rep = self.replica
        if rep.round is None:
            return
        if self.sync_on_lost:
            # the observer waits 5 drones' deadlines: the drones have closed this round by
            # now, with the missing intents or without them. Ask one for its state and wait
            # once more (the round stays open); a later state is taken (``_on_sync``). A
            # round it heard nothing of is never closed on its own clock: it asks again
            if self.probe(again=not rep.round.intents):
                self._arm(self._first())
                return
        rep.expire()
        self._close()

    def probe(self, again: bool = False) -> bool:
        """Ask a drone for its state, the open round staying open (the observer's): the
        holder of the latest fingerprint heard, else the lowest flying UAV (an observer
        started after the drones fell silent). False: nobody to ask, or asked this round
        already (``again``: ask anyway)."""
        rep = self.replica
        if rep.round is None or not rep.round.awaiting or rep.syncing is not None \
                or (self.probe_step == rep.world.step and not again):
            return False
        peer = rep.agreed(max(rep.heard))[1] if rep.heard else None
        if peer is None:
            peer = min(rep.world.alive_ids(), default=None)
        if peer is None:
            return False
        self.probe_step = rep.world.step
        self._ask(peer)
        self.node.get_logger().info(f"step {rep.world.step}: still awaiting "
                                    f"{sorted(rep.round.awaiting)}; asking UAV {peer} for its "
                                    "state (taken if later than mine)")
        return True

    def _close(self) -> None:
        rep = self.replica
        self.timer.cancel()
        self.first_timer.cancel()
        conflicts, closed = rep.close_phase()
        if conflicts:
            self.accepted = 0
            self._arm()
            for c in conflicts:
                if c.uav_id == rep.own:
                    self.on_conflict(c)
            return
        self.last_disagreements = closed.disagreements
        self.disagreement_rounds += int(closed.disagreements > 0)
        if closed.need_sync is not None:
            self._request(closed.need_sync)
            return
        self.on_closed(closed)
        if closed.held:
            self._once(self.deadline_s, self._begin)
        else:
            self._begin()

    def _once(self, delay_s: float, fn) -> None:
        if self.later is not None:
            self.node.destroy_timer(self.later)

        def fire():
            self.node.destroy_timer(self.later)
            self.later = None
            fn()

        self.later = self.node.create_timer(max(delay_s, 1e-4), fire)

    # -------------------------------------------------------------------- sync
    def _request(self, peer: int) -> None:
        rep = self.replica
        waiting = sorted(rep.round.awaiting) if rep.round is not None else []
        rep.syncing = int(peer)
        rep.round = None
        self.timer.cancel()
        self.first_timer.cancel()
        self._ask(peer)
        self.node.get_logger().info(f"step {rep.world.step}: my state differs from the swarm's "
                                    f"or is behind it; asking UAV {peer} for its state"
                                    + (f" (still awaiting {waiting})" if waiting else ""))
        self._once(max(min(4 * self.deadline_s, SYNC_RETRY_MAX_S), 1.0), self._retry_sync)

    def _ask(self, peer: int) -> None:
        rep = self.replica
        m = SwarmSync()
        m.kind, m.from_uav, m.to_uav = SwarmSync.REQUEST, self.me, int(peer)
        m.step, m.fingerprint = int(rep.world.step), int(rep.fp)
        self.sync_pub.publish(m)
        self.sync_t = time.monotonic()

    def _retry_sync(self) -> None:
        rep = self.replica
        if rep.syncing is None:
            return
        peer = rep.ahead()
        rep.syncing = None
        if peer is None:
            peer = rep.agreed(max(rep.heard, default=rep.world.step))[1]
        if peer is None:
            self._begin()         # nobody to ask: fly on with the own state
        else:
            self._request(peer)

    def _on_sync(self, m: SwarmSync) -> None:
        rep = self.replica
        if m.kind == SwarmSync.REQUEST and int(m.to_uav) == self.me:
            now = time.monotonic()
            t, step = self.answered.get(int(m.from_uav), (-1e9, -1))
            if now - t < 0.2 and int(m.step) == step:
                return
            self.answered[int(m.from_uav)] = (now, int(m.step))
            r = SwarmSync()
            r.kind, r.from_uav, r.to_uav = SwarmSync.STATE, self.me, int(m.from_uav)
            r.step, r.fingerprint = int(rep.world.step), int(rep.fp or rep.fingerprint())
            r.state = rep.state_bytes()
            uid = int(m.from_uav)
            if uid not in self.state_pubs:
                self.state_pubs[uid] = self.node.create_publisher(
                    SwarmSync, sync_state_topic(uid), qos.SYNC, event_callbacks=NO_PUB_EVENTS)
            self.outbox[uid] = (r, now)
            self._send_states()
        elif m.kind == SwarmSync.STATE and int(m.to_uav) == self.me and (
                rep.syncing is not None
                or (self.probe_step == rep.world.step and int(m.step) > rep.world.step)):
            before = rep.world
            try:
                step = rep.adopt(bytes(m.state))
            except ValueError as e:
                self.node.get_logger().warning(f"state from UAV {m.from_uav} refused: {e}")
                return
            self.node.get_logger().info(
                f"took UAV {m.from_uav}'s state at step {step} "
                f"({(time.monotonic() - self.sync_t) * 1e3:.0f} ms after asking)")
            ret = rep.return_event()
            if ret is not None:
                self.send_event(ret)
            self.on_adopt(before)
            self._begin()

    def _send_states(self) -> None:
        """Send each waiting answer once its writer is matched (given up after 3 s: the
        asker asks again)."""
        now = time.monotonic()
        for uid, (msg, t) in list(self.outbox.items()):
            pub = self.state_pubs[uid]
            if pub.get_subscription_count() > 0:
                pub.publish(msg)
            elif now - t < STATE_MATCH_S:
                continue
            del self.outbox[uid]

    # ------------------------------------------------------------------ events
    def send_event(self, e: SwarmEvent) -> None:
        self.replica.add_event(e)
        self.event_pub.publish(event_msg(e))

    def _on_event(self, m: EventMsg) -> None:
        kind = KIND_NAMES.get(int(m.kind))
        if kind is None:
            return
        start: Optional[tuple] = (int(m.x), int(m.y)) if m.has_start else None
        self.replica.add_event(SwarmEvent(int(m.step), kind, int(m.uav_id), int(m.radius), start))
