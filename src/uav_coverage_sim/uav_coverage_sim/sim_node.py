"""The swarm simulator node: the world of one scenario, stepped in lockstep rounds.

Each round: publish ``/swarm/state`` for step t, collect one ``Intent`` per alive UAV on
``/swarm/intents`` until ``intent_deadline_s`` passes with no new one (counted from the state
and restarted by every intent accepted, so a long chain of slow deciders is not cut short; a
UAV without one stays and is reported in ``/swarm/status.missing``), send a ``Rejection`` to ``/uavN/rejection`` for every intent that
breaks a rule and wait for its new decision (at most ``max_retries`` times, then it stays),
then step the world and publish t+1. With ``wait_for_arrival`` (MAVLink bridges flying the
moves) the round also waits until every alive UAV's vehicle has reached its cell of step t
(``/uavN/arrived_step`` >= t, see ``arrival``) or ``arrival_timeout_s`` after state t went out
(a warning names the UAVs that did not arrive), so the swarm advances at the vehicles' speed.
With ``follow_vehicles`` too, the world follows the vehicles (``flight``, ``world.flown``):
coverage only from cells a vehicle reached, a lagging UAV kept at the last cell it reached, a
drifting one followed; ``flight_file`` gets the flight's figures.
Failures and joins asked through ``/swarm/fail_uav`` and ``/swarm/add_uav`` take effect at
the next step boundary. When the mission is done the final state (empty decision order) and
status (done) go out and the node keeps serving until it is shut down, or for ``linger_s``
seconds.

A UAV that no node decides for (one added by ``/swarm/add_uav`` with no policy node) is not
waited for once found (``attendance``): it stays, and one warning says how to start its node.

Topic names are absolute: the simulator serves the whole swarm. Rules live in the core
(``World``) and in ``lockstep.Round``; this file only wires them to ROS.

Chaining (``chaining``): ``strict`` has every UAV wait for all before it in the decision order;
``waves`` (default) puts per UAV in the state the earlier UAVs whose claims can change its
decision (``planners.waves``, rule ``wave_rule``: ``greedy`` is safe for every policy-node
backend, ``local`` for expert, student and random only), so UAVs far apart decide at once
with the same result. Each intent carries the fingerprint of the sender's onboard lane plan;
the status counts those of a round that are not the most common one (``plan_disagreements``)
and, when any are, the next state moves ``plan_epoch`` so every node plans anew from it.
The state goes out packed (``pack_state``: bit grids, paths as moves), deflated
(``compress_state``) and latched.
"""
from __future__ import annotations

import dataclasses
import time
from types import SimpleNamespace

from rclpy.node import Node
from uav_coverage_msgs.msg import AgentStates, Intent, MissionStatus, Rejection

from uav_coverage_core.planners.plan_tracker import disagreements
from uav_coverage_core.planners.waves import wait_lists
from uav_coverage_core.swarm_rules import mission_uav_ids
from uav_coverage_ros import qos
from uav_coverage_ros.events import NO_PUB_EVENTS, NO_SUB_EVENTS
from uav_coverage_ros.intent_cdr import read_intent
from uav_coverage_ros.names import (INTENT_TOPIC, STATE_TOPIC, STATUS_TOPIC, rejection_topic,
                                    uav_namespace)
from uav_coverage_ros.params import declare_all

from . import messages
from .map_outputs import MapOutputs
from .arrival import Arrivals, subscribe_flags
from .attendance import Attendance, without
from .flight import FlightWiring, write_json
from uav_coverage_core.world.lockstep import Round, apply_fail, apply_join, stale_conflict
from .sim_params import PARAMS, load_world
from .sim_services import RequestQueue

# QoS (uav_coverage_ros.qos): maps and the state latched (REP-2003) so a late joiner gets them.
# The mission topics' publishers take their profiles from qos.MISSION_TOPICS (_publisher).
LATCHED, INTENTS = qos.LATCHED, qos.INTENTS
STATUS_FILE_PERIOD_S = 0.1   # [s] the status file is rewritten at most this often (and at the end)



class SimNode(Node):
    def __init__(self, requests: RequestQueue):
        super().__init__("sim_node")
        self.p = declare_all(self, PARAMS)
        self.world = load_world(self.p)
        self.requests = requests
        self.finished = False          # main() stops spinning once set (after linger_s)
        pub = self._publisher
        self.state_pub = pub(AgentStates, STATE_TOPIC)
        # latched, depth 1: `ros2 topic echo /swarm/status --once` answers after the mission
        self.status_pub = pub(MissionStatus, STATUS_TOPIC)
        self.maps = MapOutputs(pub, self.p)
        self.reject_pubs: dict[int, object] = {}
        self.arrivals = Arrivals()
        self.arrival_subs: dict[int, tuple] = {}
        self.arrival_timer = None      # set while a closed round waits for the vehicles
        self.wait_t0 = 0.0             # monotonic [s] when that wait began
        self.flight = (FlightWiring(self, self.world, self.p["cell_size_m"], self.p["flight_file"])
                       if self.p["follow_vehicles"] else None)
        for uid in mission_uav_ids(self.world.scenario):   # up front, so recorders find them
            self._rejection_pub(uid)
            self._watch_arrival(uid)
        # raw: only step, id, cell and attempt are read (intent_cdr), not every candidate's value
        self.intent_sub = self.create_subscription(Intent, INTENT_TOPIC, self._on_intent,
                                                   INTENTS, raw=True,
                                                   event_callbacks=NO_SUB_EVENTS)
        self.round: Round | None = None
        self.last_state_t = None       # perf_counter [s] when the last state went out
        self.round_time_ms = 0.0
        self.prev_missing: set[int] = set()
        self.attendance = Attendance(self)   # which UAVs have no node deciding for them
        self.prev_rejected: set[int] = set()
        self.deadline = self.create_timer(self.p["intent_deadline_s"], self._on_deadline)
        # the first round waits longer (swarm_rules.FIRST_ROUND_DEADLINE_S): cold decisions
        self.first_deadline = self.create_timer(self.p["first_round_deadline_s"],
                                                self._on_deadline)
        self.first_deadline.cancel()
        self.prev_disagreements = 0
        self.plan_epoch = 0            # the step every onboard plan was last asked to restart at
        self.deadline.cancel()
        self.once = None               # one-shot timer (step period, linger)
        self.last_status_write_t = float("-inf")
        self.start_wait_t = time.monotonic()
        self.ready_t = None
        self.start_timer = self.create_timer(0.05, self._on_start_check)
        self.get_logger().info(
            f"scenario {self.world.scenario.name}: {self.world.width}x{self.world.height}, "
            f"UAVs {self.world.alive_ids()}, seed {self.world.scenario.seed}, tau "
            f"{self.world.threshold:g}, deadline {self.p['intent_deadline_s']:g} s")

    # ------------------------------------------------------------------ start
    def _publisher(self, msg_type, topic: str):
        """A publisher of a mission topic, with the profile ``qos.MISSION_TOPICS`` gives it
        (the one the recorder asks for)."""
        return self.create_publisher(msg_type, topic, qos.MISSION_TOPICS[topic].profile,
                                     event_callbacks=NO_PUB_EVENTS)

    def _rejection_pub(self, uid: int):
        if uid not in self.reject_pubs:
            self.reject_pubs[uid] = self.create_publisher(Rejection, rejection_topic(uid),
                                                          qos.REJECTIONS,
                                                          event_callbacks=NO_PUB_EVENTS)
        return self.reject_pubs[uid]

    def _watch_arrival(self, uid: int) -> None:
        """With wait_for_arrival: subscribe UAV ``uid``'s bridge flags (latched, as published)."""
        if self.p["wait_for_arrival"] and uid not in self.arrival_subs:
            self.arrival_subs[uid] = subscribe_flags(self, uid, uav_namespace(uid), self.arrivals,
                                                     self._on_arrival, LATCHED, NO_SUB_EVENTS)
        if self.flight is not None:
            self.flight.watch(uid, uav_namespace(uid), LATCHED, NO_SUB_EVENTS)

    def _on_start_check(self) -> None:
        n_alive = len(self.world.alive_ids())
        need_sub = self.p["wait_for_subscribers"] or n_alive
        need_pub = self.p["wait_for_publishers"] or n_alive
        n_sub = self.state_pub.get_subscription_count()
        n_pub = self.intent_sub.get_publisher_count()
        now = time.monotonic()
        matched = n_sub >= need_sub and n_pub >= need_pub
        if matched and self.ready_t is None:
            self.ready_t = now
        timed_out = now - self.start_wait_t >= self.p["start_timeout_s"]
        settled = self.ready_t is not None and now - self.ready_t >= self.p["start_settle_s"]
        if not (timed_out or settled):
            return
        if timed_out and not matched:
            self.get_logger().warning(
                f"starting without every policy node: {n_sub}/{need_sub} state subscribers, "
                f"{n_pub}/{need_pub} intent publishers after {self.p['start_timeout_s']:g} s")
        self.start_timer.cancel()
        self.destroy_timer(self.start_timer)
        if self.flight is not None:
            self.flight.follower.started(time.monotonic())
        self._begin_round()

    # ------------------------------------------------------------ the rounds
    def _begin_round(self) -> None:
        w = self.world
        stamp = self.get_clock().now().to_msg()
        done = w.done
        snap = dataclasses.replace(w.snapshot(), plan_epoch=self.plan_epoch)
        nodeless = (self.attendance.nodeless(w.alive_ids(), self.prev_missing)
                    if not done else set())
        waits = without(wait_lists(snap, self.p["wave_rule"]), nodeless) if (
            self.p["chaining"] == "waves" and not done) else None
        self.state_pub.publish(messages.agent_states(w, stamp, deciding=not done,
                                                     packed=self.p["pack_state"], waits=waits,
                                                     plan_epoch=self.plan_epoch, snap=snap,
                                                     compressed=self.p["compress_state"]))
        now = time.perf_counter()
        if self.last_state_t is not None:
            self.round_time_ms = (now - self.last_state_t) * 1e3
        self.last_state_t = now
        if not done:
            self.round = Round(w, self.p["max_retries"])
            self.round.leave_out(nodeless)
            self._arm_deadline(first=w.step == 0)
        status = messages.mission_status(w, stamp, self.prev_missing, self.prev_rejected,
                                         self.round_time_ms, self.prev_disagreements)
        self.status_pub.publish(status)
        self.maps.publish(w, stamp, done)
        if done or now - self.last_status_write_t >= STATUS_FILE_PERIOD_S:
            self._write_status(status)
            self.last_status_write_t = now
        if done:
            self._finish()

    def _on_intent(self, data: bytes) -> None:
        r = self.round
        if r is None or r.phase == "closed":
            return
        try:
            k = read_intent(data)
        except ValueError as e:
            self.get_logger().warning(f"/swarm/intents: {e}", throttle_duration_sec=5.0)
            return
        verdict = r.offer(k.uav_id, k.step, (k.x, k.y), k.attempt, k.plan_fingerprint)
        if verdict == "accepted" and not r.complete:   # the round waits for the next one
            self._arm_deadline(first=r.step == 0)
        if verdict == "stale":
            self._send_rejection(stale_conflict(k.uav_id, k.step, (k.x, k.y), k.attempt, r.step),
                                 k.step)
        elif verdict != "accepted":
            self.get_logger().debug(f"intent of UAV {k.uav_id} for step {k.step} {verdict}")
        if r.complete:
            self._close_phase()

    def _arm_deadline(self, first: bool = False) -> None:
        self.deadline.cancel()
        self.first_deadline.cancel()
        (self.first_deadline if first else self.deadline).reset()

    def _on_deadline(self) -> None:
        self.deadline.cancel()
        self.first_deadline.cancel()
        r = self.round
        if r is None or r.phase == "closed":
            return
        waited = time.perf_counter() - self.last_state_t
        if (r.phase == "collect" and not r.intents and r.awaiting
                and waited < self.p["first_round_deadline_s"]):
            # nobody answered: the state (not the drones) is late, e.g. resent on a lossy
            # link; a round where every UAV stays moves nobody, so wait on, up to the
            # first round's deadline
            self.get_logger().warning(f"step {r.step}: no intent from any UAV within "
                                      f"{waited:.1f} s; waiting up to "
                                      f"{self.p['first_round_deadline_s']:g} s",
                                      throttle_duration_sec=5.0)
            self.deadline.reset()
            return
        late = r.expire()
        if late:
            what = "intent" if r.phase == "collect" else "new intent after a rejection"
            self.get_logger().warning(f"step {r.step}: no {what} from UAV(s) {late} within "
                                      f"{self.p['intent_deadline_s']:g} s; they stay")
        self._close_phase()

    def _close_phase(self) -> None:
        r = self.round
        self.deadline.cancel()
        self.first_deadline.cancel()
        conflicts = r.next_phase(self.world)
        if conflicts:
            for c in conflicts:
                self._send_rejection(c, r.step)
            self._arm_deadline()
            return
        if not self.p["wait_for_arrival"] or not self.arrivals.waiting(r.step, r.order):
            self.arrivals.round_closed(r.order, (), 0)
            self._end_round()
            return
        left = self.p["arrival_timeout_s"] - (time.perf_counter() - self.last_state_t)
        self.wait_t0 = time.monotonic()
        self.arrival_timer = self.create_timer(max(left, 1e-4), self._on_arrival_timeout)

    def _on_arrival(self) -> None:
        r = self.round
        if self.arrival_timer is not None and not self.arrivals.waiting(r.step, r.order):
            self.arrivals.round_closed(r.order, (), 0)
            self._end_round()

    def _on_arrival_timeout(self) -> None:
        r = self.round
        if r is None or self.arrival_timer is None:
            return
        late = self.arrivals.waiting(r.step, r.order)
        n = self.p["arrival_max_timeouts"]
        failing = self.arrivals.round_closed(r.order, late, n)
        if late:
            self.get_logger().warning(
                f"step {r.step}: the vehicle(s) of UAV(s) {late} did not reach their cells "
                f"within {self.p['arrival_timeout_s']:g} s; the swarm goes on without them")
        for uid in failing:   # served at this step boundary, as a /swarm/fail_uav call
            self.get_logger().warning(f"UAV {uid}: its vehicle missed {n} arrival timeouts in "
                                      "a row; failing it")
            self.requests.submit("fail", SimpleNamespace(uav_id=uid))
        self._end_round(timed_out=True)

    def _end_round(self, timed_out: bool = False) -> None:
        """The round is closed (and the vehicles are there): step the world, publish t+1."""
        if self.arrival_timer is not None:
            self.destroy_timer(self.arrival_timer)
            self.arrival_timer = None
            if self.flight is not None:
                self.flight.follower.waited(time.monotonic() - self.wait_t0, timed_out)
        r = self.round
        if self.flight is not None:     # credit and correct step t from the vehicles first
            self.flight.close_step(self.arrivals)
            self.flight.follower.apply(self.world, r.moves())
        else:
            self.world.apply(r.moves())
        self.prev_missing, self.prev_rejected = set(r.missing), set(r.rejected)
        self.round = None
        self.prev_disagreements = disagreements(r.fingerprints.values())
        if self.prev_disagreements:
            self.plan_epoch = self.world.step
            self.get_logger().warning(
                f"step {r.step}: {self.prev_disagreements} onboard plan(s) disagreed with the "
                f"swarm's; every node plans anew from step {self.plan_epoch}")
        if not self.world.done:
            self._serve_requests()
        else:
            self.requests.close(f"the mission is over at step {self.world.step}")
        if self.flight is not None:     # a join's start is not credited before its vehicle
            self.flight.follower.after_step(self.world)
        wait = self.p["step_period_s"] - (time.perf_counter() - self.last_state_t)
        if self.p["step_period_s"] > 0 and wait > 0:
            self._one_shot(wait, self._begin_round)
        else:
            self._begin_round()

    def _send_rejection(self, conflict, step: int) -> None:
        msg = messages.rejection(conflict, step, self.world.width, self.get_clock().now().to_msg())
        self._rejection_pub(conflict.uav_id).publish(msg)
        self.get_logger().info(f"rejected: {conflict.detail}")

    def _serve_requests(self) -> None:
        """Apply the queued service requests at this step boundary (``world.step`` = t+1)."""
        for p in self.requests.drain():
            q = p.request
            if p.kind == "fail":
                result = apply_fail(self.world, int(q.uav_id))
            else:
                start = (int(q.x), int(q.y)) if q.has_start else None
                result = apply_join(self.world, int(q.uav_id), int(q.radius), start)
                if result["success"]:
                    self._rejection_pub(int(q.uav_id))
                    self._watch_arrival(int(q.uav_id))
                    self.attendance.joined(int(q.uav_id))
            self.get_logger().info(result["message"])
            p.resolve(**result)

    # ------------------------------------------------------------- the end
    def _finish(self) -> None:
        w = self.world
        self.requests.close(f"the mission is over at step {w.step}")
        t = w.steps_to_threshold()
        self.get_logger().info(
            f"mission done at step {w.step}: coverage {w.coverage_history[-1]:.4f}, "
            + (f"tau reached at step {t}" if t is not None else "tau not reached"))
        if self.flight is not None:
            self.flight.write(force=True)
        if self.p["linger_s"] >= 0:
            self._one_shot(self.p["linger_s"], self._stop)

    def _stop(self) -> None:
        self.finished = True

    def _one_shot(self, delay_s: float, callback) -> None:
        if self.once is not None:
            self.destroy_timer(self.once)

        def fire():
            self.destroy_timer(self.once)
            self.once = None
            callback()

        self.once = self.create_timer(max(delay_s, 1e-4), fire)

    def _write_status(self, s: MissionStatus) -> None:
        path = self.p["status_file"]
        if not path:
            return
        data = {"step": s.step, "coverage": s.coverage, "threshold": s.threshold,
                "reached": s.reached, "done": s.done, "steps_to_threshold": s.steps_to_threshold,
                "alive": list(s.alive), "missing": list(s.missing), "rejected": list(s.rejected),
                "round_time_ms": s.round_time_ms, "plan_disagreements": s.plan_disagreements,
                "lagging": self.arrivals.lagging(),
                "drifted": self.flight.drifted if self.flight is not None else []}
        write_json(path, data)


def main(args=None):
    """``ros2 run uav_coverage_sim sim_node``: the simulator, or under onboard coordination
    the ground observer, with the fail/add services on a thread of their own (``sim_main``)."""
    from .sim_main import run
    run(SimNode, args)


if __name__ == "__main__":
    main()
