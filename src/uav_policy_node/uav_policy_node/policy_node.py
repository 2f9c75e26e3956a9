"""One UAV's policy node: decides its UAV's move every step, chained with the other UAVs.

Runs in its UAV's namespace (``-r __ns:=/uav3``); its own topic ``rejection`` is relative, so
it resolves to ``/uav3/rejection``. The swarm-wide bus is absolute on purpose: every UAV must
hear the same ``/swarm/state`` and share one sequencing topic ``/swarm/intents``, whatever its
namespace. On a state for step t it decides at once if it waits for nobody, else once the
intents of the UAVs it waits for are in (all ahead of it in the decision order, or with
decision waves the state's wait list for its UAV) or ``intent_deadline_s`` has passed with
no news: since the state, or since the last intent it waits for if that came later
(``uav_coverage_core.planners.chain.IntentChain``), and publishes its
``Intent`` (the cell and the fingerprint of its onboard plan; the candidates' values only on
``/swarm/intent_values`` and only with ``publish_values``, to keep the radio link small). On a
``Rejection`` of its current attempt it decides again without the blocked cells.
"""
from __future__ import annotations

import statistics
import time

from rclpy.node import Node
from uav_coverage_msgs.msg import AgentStates, Intent, Rejection

from uav_coverage_core.planners.chain import Choice, IntentChain
from uav_coverage_core.planners.progress_guard import STALL_STEPS
from uav_coverage_core.planners.registry import planner_names
from uav_coverage_core.swarm_rules import CHAIN_WAIT_S
from uav_coverage_core.world.grid import index_cell
from uav_coverage_ros import qos
from uav_coverage_ros.events import NO_PUB_EVENTS, NO_SUB_EVENTS
from uav_coverage_ros.intent_cdr import read_intent
from uav_coverage_ros.intent_msg import intent_msg
from uav_coverage_ros.names import INTENT_TOPIC, INTENT_VALUES_TOPIC, REJECTION, STATE_TOPIC
from uav_coverage_ros.params import Param, ParamError, declare_all
from uav_coverage_ros.run import run_node
from uav_coverage_ros import world_params

from .backend import make_backend
from .watchdog import STATE_TIMEOUT_S, StateWatchdog

PARAMS = (
    Param("uav_id", -1, "-", "the id of the UAV this node flies (required)", -1, 2**31 - 1),
    Param("backend", "greedy", "-", "who decides: a core planner name ("
          + ", ".join(planner_names()) + ") or a registered backend such as onnx"),
    Param("model_path", "", "path", "model file of a learned backend (onnx); empty: "
          "$UAV_COVERAGE_STUDENT_MODEL if set, else the student installed in "
          "share/uav_policy_node/models (uav_coverage_core.swarm_rules.choose_model)"),
    Param("ort_threads", 1, "threads", "ONNX Runtime intra-op threads (spinning off)", 1, 64),
    Param("progress_guard_steps", STALL_STEPS, "steps", "a learned backend: once the "
          "swarm's coverage has not grown for this many steps, its choice is kept to moves "
          "that cover a cell, get closer to one or follow the lane plan "
          "(uav_coverage_core.planners.progress_guard); 0: off", 0, 10000),
    Param("intent_deadline_s", CHAIN_WAIT_S, "s", "longest wait for the next intent of the "
          "UAVs ahead in the order, from the state's arrival or the last of them heard; half "
          "the simulator's deadline (uav_coverage_core.swarm_rules.chain_wait_s)",
          0.001, 60.0),
    Param("seed", 0, "-", "seed of seeded backends (random)", 0, 2**31 - 1),
    Param("prepare_while_waiting", True, "-", "while the UAVs ahead decide, do the part of "
          "the decision their claims do not change (the student's lane-plan update and "
          "conv part): a shorter round where each drone has its own computer; false where "
          "many nodes share one host (run --ros, the launch file), since there it takes the "
          "CPU from the UAV whose turn it is"),
    Param("min_separation", -1.0, "cells", "closest two UAVs may pass in the air, the "
          "simulator's rule the planner avoids (world.separation); -1: the default (1)",
          -1.0, 3.0),
    Param("wait_for_subscribers", 0, "-", "subscribe to /swarm/state only once /swarm/intents "
          "has this many matched subscriptions (this node's own included), so the simulator, "
          "which waits for the state subscriptions, starts no round before every node hears "
          "this UAV's intents; 0: at once", 0, 1000),
    Param("start_timeout_s", 30.0, "s", "subscribe anyway after this long", 0.0, 600.0),
    Param("publish_values", False, "-", "also publish each intent with every candidate's value "
          "on /swarm/intent_values (for recording training data; off: less radio)"),
    Param("state_timeout_s", STATE_TIMEOUT_S, "s", "log a warning when no /swarm/state came "
          "for this long during the mission (the node keeps waiting); 0: never", 0.0, 3600.0),
    Param("wait_for_publishers", 0, "-", "onboard: start the first round only once "
          "/swarm/intents has this many matched publishers (this node's own included); 0: "
          "at once", 0, 1000),
    Param("status_file", "", "path", "onboard: a JSON file of the replica's progress, "
          "rewritten after every round; empty: none"),
    *world_params.PARAMS,
)

# uav_coverage_ros.qos: the latest state only (depth 1), every intent, every rejection.
STATE_QOS, INTENT_QOS, REJECT_QOS = qos.STATE, qos.INTENTS, qos.REJECTIONS
STALE = Rejection.STALE
LOG_EVERY = 50   # decisions between two info lines with the median decision time
FIRST_CHAIN_SHARE = 0.9   # the first round's chain wait, of first_round_deadline_s


class PolicyNode(Node):
    def __init__(self):
        super().__init__("policy_node")
        self.p = declare_all(self, PARAMS)
        if self.p["uav_id"] < 0:
            raise ParamError("parameter 'uav_id' is required: the id of the UAV (>= 0)")
        try:
            planner = make_backend(self.p["backend"], model_path=self.p["model_path"],
                                   ort_threads=self.p["ort_threads"], seed=self.p["seed"],
                                   progress_guard_steps=self.p["progress_guard_steps"])
        except ValueError as e:
            raise ParamError(str(e)) from None
        self.uav_id = self.p["uav_id"]
        sep = self.p["min_separation"]
        self.chain = IntentChain(self.uav_id, planner, self.p["intent_deadline_s"],
                                 min_separation=sep if sep >= 0 else None)
        self.times_ms: list[float] = []
        self.onboard = None
        intent_qos, sub_qos = qos.DRONE_INTENTS, INTENT_QOS
        if self.p["coordination"] == "onboard":
            from .onboard import Onboard

            self.onboard = Onboard(self)
        self.intent_pub = self.create_publisher(Intent, INTENT_TOPIC, intent_qos,
                                                event_callbacks=NO_PUB_EVENTS)
        self.values_pub = (self.create_publisher(Intent, INTENT_VALUES_TOPIC, INTENT_QOS,
                                                 event_callbacks=NO_PUB_EVENTS)
                           if self.p["publish_values"] else None)
        # raw: only step, id, cell and attempt are read (intent_cdr), not every candidate's value
        self.intent_sub = self.create_subscription(Intent, INTENT_TOPIC, self._on_intent,
                                                   sub_qos, raw=True,
                                                   event_callbacks=NO_SUB_EVENTS)
        self.create_subscription(Rejection, REJECTION, self._on_rejection, REJECT_QOS,
                                 event_callbacks=NO_SUB_EVENTS)
        self.timer = self.create_timer(self.p["intent_deadline_s"], self._on_deadline)
        self.timer.cancel()
        # the first round's chain wait is nearly its whole longer deadline: the nodes open it
        # seconds apart on busy cores (seen: 5 s at 8 drones on 2 cores) and make their first
        # plan in it (a flown lane plan: about a second at 60 x 60); one that decided without
        # the UAVs ahead would not fly the headless mission, and the round's own deadline
        # restarts with every intent, so its decision still counts
        self.first_timer = self.create_timer(
            FIRST_CHAIN_SHARE * self.p["first_round_deadline_s"], self._on_first_wait)
        self.first_timer.cancel()
        self.first_round = False
        self.state_sub = None
        self.gate_t = time.monotonic()
        self.gate = self.create_timer(0.05, self._on_gate)
        self.watchdog = StateWatchdog(self, 0.0 if self.onboard else self.p["state_timeout_s"])
        model = getattr(planner, "model_path", None)
        self.get_logger().info(f"UAV {self.uav_id}: backend {self.p['backend']}"
                               + (f" (model {model})" if model else "") + ", chain wait "
                               f"{self.p['intent_deadline_s']:g} s")

    def _on_gate(self) -> None:
        """Subscribe to the states once the intents reach everyone (``wait_for_subscribers``)."""
        n = self.intent_pub.get_subscription_count()
        late = time.monotonic() - self.gate_t >= self.p["start_timeout_s"]
        n_pub = self.intent_sub.get_publisher_count()
        if (n < self.p["wait_for_subscribers"]
                or n_pub < self.p["wait_for_publishers"]) and not late:
            return
        if n < self.p["wait_for_subscribers"]:
            self.get_logger().warning(f"/swarm/intents has {n} of "
                                      f"{self.p['wait_for_subscribers']} subscriptions after "
                                      f"{self.p['start_timeout_s']:g} s; joining anyway")
        self.gate.cancel()
        self.destroy_timer(self.gate)
        if self.onboard is not None:    # no simulator to wait for: the replica's rounds begin
            self.onboard.start()
            return
        self.state_sub = self.create_subscription(AgentStates, STATE_TOPIC, self._on_state,
                                                  STATE_QOS, event_callbacks=NO_SUB_EVENTS)

    def chain_wait(self, first: bool) -> None:
        """Set the chain's wait for a round opening now (the mission's first is longer)."""
        self.first_round = first
        self.chain.deadline_s = (FIRST_CHAIN_SHARE * self.p["first_round_deadline_s"] if first
                                 else self.p["intent_deadline_s"])

    def wait_timer(self):
        """The timer of the chain's wait in the open round."""
        return self.first_timer if self.first_round else self.timer

    def _on_first_wait(self) -> None:
        self.first_timer.cancel()
        self._on_deadline()

    def _on_state(self, msg: AgentStates) -> None:
        self.watchdog.on_state(msg)
        self.chain_wait(int(msg.step) == 0)
        try:
            choice = self.chain.on_state(msg)
        except ValueError as e:     # a state that does not decode: this UAV stays this round
            self.get_logger().error(f"/swarm/state step {msg.step}: {e}; not deciding on it",
                                    throttle_duration_sec=5.0)
            return
        if self.chain.waiting:
            self.wait_timer().reset()
        self._publish(choice)
        if self.chain.waiting and self.p["prepare_while_waiting"]:
            self.chain.prepare()      # the claim-free part of the decision while it waits

    def _on_intent(self, data: bytes) -> None:
        try:
            k = read_intent(data)
        except ValueError as e:
            self.get_logger().warning(f"/swarm/intents: {e}", throttle_duration_sec=5.0)
            return
        choice = self.chain.on_intent(k.step, k.uav_id, (k.x, k.y), k.attempt)
        if choice is None and self.chain.progressed:   # an awaited intent came: wait again
            self.wait_timer().reset()
        self._publish(choice)
        if self.onboard is not None:
            self.onboard.on_intent(k)

    def _on_deadline(self) -> None:
        self.timer.cancel()
        if self.chain.waiting:
            self.get_logger().warning(
                f"step {self.chain.step}: no intent from UAV(s) {list(self.chain.pending)} "
                f"within {self.chain.deadline_s:g} s; deciding without them")
            self._publish(self.chain.on_deadline(now=float("inf")))

    def _on_rejection(self, msg: Rejection) -> None:
        if msg.reason == STALE:
            self.get_logger().debug(f"stale: {msg.detail}")
            return
        width = int(self.chain.msg.width) if self.chain.msg is not None else 1
        blocked = [index_cell(int(i), width) for i in msg.blocked]
        choice = self.chain.on_rejection(int(msg.step), int(msg.attempt), blocked)
        if choice is not None:
            self.get_logger().info(f"rejected ({msg.detail}); deciding again, attempt "
                                   f"{choice.attempt}")
        self._publish(choice)

    def _publish(self, choice: Choice | None) -> None:
        if choice is None:
            return
        self.timer.cancel()
        self.first_timer.cancel()
        stamp = self.get_clock().now().to_msg()
        state_fp = self.onboard.replica.fp if self.onboard is not None else 0
        self.intent_pub.publish(intent_msg(choice, self.uav_id, stamp, values=False,
                                           state_fingerprint=state_fp))
        if self.onboard is not None:
            self.onboard.offer_own(choice)
        if self.values_pub is not None:
            self.values_pub.publish(intent_msg(choice, self.uav_id, stamp))
        self.times_ms.append(choice.decision_time_ms)
        self.get_logger().debug(f"step {choice.step} attempt {choice.attempt}: -> "
                                f"{choice.decision.cell} in {choice.decision_time_ms:.2f} ms")
        if len(self.times_ms) % LOG_EVERY == 1:
            self.get_logger().info(
                f"step {choice.step}: decision {choice.decision_time_ms:.2f} ms (median "
                f"{statistics.median(self.times_ms[-LOG_EVERY:]):.2f} ms over the last "
                f"{min(len(self.times_ms), LOG_EVERY)})")


def main(args=None):
    run_node(PolicyNode, "policy_node", args)


if __name__ == "__main__":
    main()
