"""The ground node under onboard coordination (``coordination:=onboard``): an observer.

Every drone applies the rounds itself (``uav_coverage_core.consensus``); this node keeps a
replica of its own, fed by the same intents, and publishes from it what the ground shows:
``/swarm/state`` (for RViz, Foxglove, the recorder and the MAVLink bridges), ``/swarm/status``
(with the round's state disagreements and the resyncs seen), ``/occupancy``, ``/coverage`` and
the markers. It sends failures and joins (``/swarm/fail_uav``, ``/swarm/add_uav``) as
``/swarm/events`` naming the step they apply from (four steps ahead of its own). Nothing here is
waited for: no drone subscribes what it publishes, so killing it changes nothing the drones
do. Its replica does not count in the drones' agreement; when it is out of step (an intent it
never got) it takes a drone's state like any drone, and publishes the steps it skipped,
rebuilt from that state's paths (``consensus.replay``), so its bag still holds every step."""
from __future__ import annotations

import time
from collections import deque

from rclpy.node import Node
from uav_coverage_msgs.msg import AgentStates, Intent, MissionStatus, SwarmSync

from uav_coverage_core.consensus.replay import replay
from uav_coverage_core.consensus.replica import FAIL, JOIN, Replica, SwarmEvent
from uav_coverage_core.topics import GROUND_ID, SYNC_TOPIC
from uav_coverage_ros import qos
from uav_coverage_ros.events import NO_PUB_EVENTS, NO_SUB_EVENTS
from uav_coverage_ros.intent_cdr import read_intent
from uav_coverage_ros.names import INTENT_TOPIC, STATE_TOPIC, STATUS_TOPIC
from uav_coverage_ros.params import declare_all
from uav_coverage_ros.replica_wiring import OBSERVER_AHEAD_WAIT_S, ReplicaWiring

from . import messages
from .map_outputs import MapOutputs
from .flight import write_json
from .sim_params import PARAMS, load_world

SILENT_START_S = 3.0      # [s] with no intent heard this long, the rounds open anyway (a
                          # ground started after the drones fell silent asks for their state)
OBSERVER_DEADLINE_FACTOR = 5   # the observer's round deadline: this many drones' deadlines

EVENT_MARGIN = 4          # [steps] a failure or join applies this many steps after the ground's
REPLAY_PERIOD_S = 0.01    # [s] rebuilt steps are published one per tick: the state's writer
                          # keeps one sample, and a burst would reach a slow recorder as one


class ObserverNode(Node):
    def __init__(self, requests):
        super().__init__("sim_node")
        self.p = declare_all(self, PARAMS)
        self.requests = requests
        self.finished = False
        world = load_world(self.p)
        self.replica = Replica(world, None, self.p["max_retries"])
        pub = self._publisher
        self.state_pub = pub(AgentStates, STATE_TOPIC)
        self.status_pub = pub(MissionStatus, STATUS_TOPIC)
        self.maps = MapOutputs(pub, self.p)
        # nobody waits for the observer: it waits longer than the drones for a late intent
        # (a loaded ground computer), so it closes a round as they did, not on its own clock
        self.wiring = ReplicaWiring(self, self.replica,
                                    deadline_s=OBSERVER_DEADLINE_FACTOR * self.p["intent_deadline_s"],
                                    first_deadline_s=self.p["first_round_deadline_s"],
                                    on_round=self._on_round, on_closed=self._on_closed,
                                    on_adopt=self._on_adopt, sync_on_lost=True,
                                    ahead_wait_s=OBSERVER_AHEAD_WAIT_S)
        self.create_subscription(Intent, INTENT_TOPIC, self._on_intent,
                                 qos.OBSERVER_INTENTS, raw=True,
                                 event_callbacks=NO_SUB_EVENTS)
        self.create_subscription(SwarmSync, SYNC_TOPIC, self._count_sync, qos.SYNC,
                                 event_callbacks=NO_SUB_EVENTS)
        self.resyncs_seen = 0          # the drones' requests for a peer's state
        self.own_resyncs = 0           # this observer's
        self.rebuilt_steps = 0         # steps it skipped in a resync and published rebuilt
        self.outbox: deque = deque()   # the steps to publish, in order (a replay's, paced)
        self.create_timer(REPLAY_PERIOD_S, self._drain)
        self.last_t = None
        self.round_ms = 0.0
        self.last_missing: tuple = ()
        self.once = None
        self.create_timer(0.05, self._serve_requests)
        self.pending: list = []        # intents heard before the rounds opened
        self.start_t = time.monotonic()
        self.create_timer(0.05, self._maybe_start)
        self.get_logger().info(
            f"observer of onboard coordination: scenario {world.scenario.name}, UAVs "
            f"{world.alive_ids()}; the drones apply the rounds, nothing here is waited for")

    def _publisher(self, msg_type, topic: str):
        return self.create_publisher(msg_type, topic, qos.MISSION_TOPICS[topic].profile,
                                     event_callbacks=NO_PUB_EVENTS)

    # ----------------------------------------------------------------- input
    def _on_intent(self, data: bytes) -> None:
        try:
            k = read_intent(data)
        except ValueError as e:
            self.get_logger().warning(f"/swarm/intents: {e}", throttle_duration_sec=5.0)
            return
        if not self.wiring.started:     # held until what the ground records can hear it
            self.pending.append(k)
            self._maybe_start()
            return
        self.wiring.offer(k)

    def _maybe_start(self) -> None:
        """Open the observer's rounds at the first intent heard once ``/swarm/state`` has
        ``wait_for_subscribers`` subscriptions (the recorder, the bridges: with announcements
        every 8 s, a recorder not found at the start would miss the whole mission), or after
        ``start_timeout_s``. Nothing waits for this: the drones fly meanwhile."""
        if self.wiring.started:
            return
        need = self.p["wait_for_subscribers"]
        waited = time.monotonic() - self.start_t
        late = waited >= self.p["start_timeout_s"]
        if self.state_pub.get_subscription_count() < need and not late:
            return
        if not self.pending and waited < SILENT_START_S:
            return      # no intent yet: the drones may still be starting, or done already
        self.wiring.start()
        if not self.pending:
            self.wiring.probe()     # silent drones: done already, or still starting
        for k in self.pending:
            self.wiring.offer(k)
        self.pending = []

    def _count_sync(self, m: SwarmSync) -> None:
        if m.kind == SwarmSync.REQUEST:    # each answered on the asker's own state topic
            if int(m.from_uav) == GROUND_ID:
                self.own_resyncs += 1
            else:
                self.resyncs_seen += 1

    # ---------------------------------------------------------------- output
    def _on_round(self) -> None:
        self._emit(self._bundle(self.replica.world, self.round_ms))

    def _on_adopt(self, before) -> None:
        """A drone's state was taken: the steps between the observer's own and it, rebuilt
        from its paths, are published first (nothing when they cannot be rebuilt)."""
        after = self.replica.world
        rebuilt = replay(before, after, lambda w: self._bundle(w, 0.0))
        if rebuilt is None:
            if after.step > before.step + 1:
                self.get_logger().warning(
                    f"steps {before.step + 1}..{after.step - 1} cannot be rebuilt from UAV "
                    f"state (the observer's own had diverged): the bag holds none of them")
            return
        self.rebuilt_steps += len(rebuilt)
        idle = not self.outbox
        self.outbox.extend(rebuilt)      # one a tick (``_drain``), the adopted step after them
        if idle and self.outbox:
            self._drain()

    def _bundle(self, w, round_ms: float) -> tuple:
        """Every message of the world's step, built now (the world moves on): a tuple of
        ``(publisher, message)`` pairs, the status, and whether the mission is done."""
        stamp = self.get_clock().now().to_msg()
        done = w.done
        out = [(self.state_pub, messages.agent_states(
            w, stamp, deciding=not done, packed=self.p["pack_state"],
            plan_epoch=self.replica.plan_epoch, compressed=self.p["compress_state"]))]
        s = messages.mission_status(w, stamp, self.last_missing, (), round_ms)
        s.coordination = "onboard"
        s.state_disagreements = int(self.wiring.last_disagreements)
        s.disagreement_rounds = int(self.wiring.disagreement_rounds)
        s.resyncs = int(self.resyncs_seen)
        out.append((self.status_pub, s))
        out += self.maps.messages(w, stamp, done)
        return tuple(out), s, done

    def _emit(self, bundle: tuple) -> None:
        """Publish a step's messages now, or after those still waiting (a replay's)."""
        self.outbox.append(bundle)
        if len(self.outbox) == 1:
            self._drain()

    def _drain(self) -> None:
        """Publish the oldest waiting step; when a replay queued several, one per tick."""
        if not self.outbox:
            return
        pairs, status, done = self.outbox.popleft()
        for pub, msg in pairs:
            pub.publish(msg)
        self._write_status(status)
        if done:
            self._finish()

    def _on_closed(self, closed) -> None:
        now = time.perf_counter()
        if self.last_t is not None:
            self.round_ms = (now - self.last_t) * 1e3
        self.last_t = now
        self.last_missing = tuple(closed.missing)      # missed this round (now left out)

    def _serve_requests(self) -> None:
        """Failures and joins asked through the services: sent to every replica as events
        for ``EVENT_MARGIN`` steps after the observer's step (answered with that step)."""
        w = self.replica.world
        for p in self.requests.drain():
            q = p.request
            step = w.step + EVENT_MARGIN
            if p.kind == "fail":
                uid = int(q.uav_id)
                if uid not in w.uavs or not w.uavs[uid].alive:
                    p.resolve(success=False, step=w.step,
                              message=f"UAV {uid} is not flying; flying: {w.alive_ids()}")
                    continue
                self.wiring.send_event(SwarmEvent(step, FAIL, uid))
                p.resolve(success=True, step=step, message=f"UAV {uid} fails at step {step}")
            else:
                uid = int(q.uav_id)
                start = (int(q.x), int(q.y)) if q.has_start else None
                if uid in w.uavs and w.uavs[uid].alive:
                    p.resolve(success=False, step=w.step, x=0, y=0,
                              message=f"UAV {uid} is already flying; pick another id")
                    continue
                self.wiring.send_event(SwarmEvent(step, JOIN, uid, int(q.radius), start))
                x, y = start if start is not None else (0, 0)
                p.resolve(success=True, step=step, x=x, y=y,
                          message=f"UAV {uid} (radius {q.radius}) joins at step {step}")
            self.get_logger().info(f"{p.kind} of UAV {q.uav_id} sent for step {step}")

    # ------------------------------------------------------------------ end
    def _finish(self) -> None:
        if self.once is not None:
            return
        w = self.replica.world
        self.requests.close(f"the mission is over at step {w.step}")
        t = w.steps_to_threshold()
        self.get_logger().info(
            f"mission done at step {w.step}: coverage {w.coverage_history[-1]:.4f}, "
            + (f"tau reached at step {t}" if t is not None else "tau not reached"))
        if self.p["linger_s"] >= 0:
            self.once = self.create_timer(max(self.p["linger_s"], 1e-4), self._stop)
        else:
            self.once = True

    def _stop(self) -> None:
        self.finished = True

    def _write_status(self, s: MissionStatus) -> None:
        path = self.p["status_file"]
        if not path:
            return
        write_json(path, {"step": s.step, "coverage": s.coverage, "threshold": s.threshold,
                          "reached": s.reached, "done": s.done,
                          "steps_to_threshold": s.steps_to_threshold, "alive": list(s.alive),
                          "missing": list(s.missing), "rejected": [],
                          "round_time_ms": s.round_time_ms, "plan_disagreements": 0,
                          "coordination": "onboard",
                          "state_disagreements": s.state_disagreements,
                          "disagreement_rounds": s.disagreement_rounds,
                          "resyncs": s.resyncs, "observer_resyncs": self.own_resyncs,
                          "observer_rebuilt_steps": self.rebuilt_steps,
                          "lagging": [], "drifted": []})


def choose_node(requests, sim_cls):
    """The simulator (``sim_cls``), or under onboard coordination the ground observer: the
    node's ``coordination`` parameter, read before either is built."""
    probe = Node("sim_node_params", automatically_declare_parameters_from_overrides=True)
    try:
        mode = (probe.get_parameter("coordination").value
                if probe.has_parameter("coordination") else "ground")
    finally:
        probe.destroy_node()
    return ObserverNode(requests) if mode == "onboard" else sim_cls(requests)
