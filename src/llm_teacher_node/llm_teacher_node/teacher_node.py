"""The teacher node: the LLM teacher (or the built-in expert) decides for the UAVs it teaches,
in the policy nodes' place in the intent chain, and the mission is recorded into a bag.

``ros2 run llm_teacher_node teacher_node --ros-args --params-file <share>/uav_coverage_bringup/params/teacher.yaml
-p backend:=gemini -p bag_dir:=DIR [-p uav_ids:=[0,2]]``

On each ``/swarm/state`` every UAV it teaches (``uav_ids``; unset: every UAV in the decision
order) gets an ``uav_coverage_core.planners.chain.IntentChain``, the policy node's own
chaining: a UAV decides once the intents of the UAVs ahead of it are in (its own UAVs' are
handed over at once; the others' come on ``/swarm/intents`` or their wait of
``intent_deadline_s`` passes), never on a claimed cell. The teacher is asked UAV by UAV (``teacher.factory.make_teacher``: prompt,
checked answer, retries, fallback to the expert) and each ``Intent`` goes out on
``/swarm/intents`` (for the chain) and, with the value and reason of every candidate, on
``/swarm/intent_values``. Its chains wait strictly for every UAV ahead (the prompt lists
every move already chosen), whatever wait lists the state carries. A ``Rejection`` on
``/uavN/rejection`` is answered by the corrective re-query naming the conflict
(``teacher.correction.CorrectingPlanner``). Tokens, dollars and seconds are logged per call and
per mission; the API key never (the backends keep it).

Topic names are absolute on purpose, as in the policy node: the swarm shares one state and
one sequencing topic, and the rejections live in each UAV's namespace (``/uavN``).
Recording (``bag_dir``): see ``recording``.
"""
from __future__ import annotations

import json
import math
import statistics
from typing import Optional

import rclpy
from rclpy.node import Node
from uav_coverage_msgs.msg import AgentStates, Intent, MissionStatus, Rejection

from uav_coverage_core.planners.chain import Choice, IntentChain
from uav_coverage_core.teacher.correction import CorrectingPlanner, conflict_of
from uav_coverage_core.teacher.factory import teacher_report
from uav_coverage_core.world.grid import index_cell
from uav_coverage_ros import qos
from uav_coverage_ros.intent_msg import intent_msg
from uav_coverage_ros.names import (INTENT_TOPIC, INTENT_VALUES_TOPIC, STATE_TOPIC,
                                    STATUS_TOPIC, interface_msg_dir, rejection_topic)
from uav_coverage_ros.params import ParamError, declare_all
from uav_coverage_ros.run import run_node

from .params import PARAMS, build_teacher, declare_uav_ids
from .recording import MissionRecording

# Deciding wants the latest state only (depth 1 drops a stale one if a newer one is in);
# the recording must keep every message, however long a teacher call blocks the executor.
STATE_QOS, INTENT_QOS, REJECT_QOS, RECORD_QOS = qos.STATE, qos.INTENTS, qos.REJECTIONS, qos.RECORD
RECORDED = ((STATE_TOPIC, AgentStates), (INTENT_TOPIC, Intent), (INTENT_VALUES_TOPIC, Intent),
            (STATUS_TOPIC, MissionStatus))


class TeacherNode(Node):
    def __init__(self):
        super().__init__("teacher_node")
        self.p = declare_all(self, PARAMS)
        self.owned = declare_uav_ids(self)
        self.teacher = build_teacher(self.p)
        self.teacher.reset(self.p["seed"])
        self.chains: dict[int, IntentChain] = {}
        self.planners: dict[int, CorrectingPlanner] = {}
        self.reject_subs: dict[int, object] = {}
        self.last_step: Optional[int] = None
        self.reported = False          # the mission's totals were logged
        self.times_s: list[float] = []
        self.recording: Optional[MissionRecording] = None
        if self.p["bag_dir"]:
            try:
                self.recording = MissionRecording(
                    self.p["bag_dir"], interface_msg_dir(), chunk_kib=self.p["chunk_kib"],
                    flush_s=self.p["flush_s"], log=self.get_logger().info,
                    custom_data={"teacher": json.dumps(self.teacher.backend.describe()),
                                 "uav_ids": json.dumps(sorted(self.owned or []))})
            except ValueError as e:
                raise ParamError(str(e)) from None
            for topic, kind in RECORDED:
                self.create_subscription(kind, topic, lambda data, t=topic: self._record(t, data),
                                         RECORD_QOS, raw=True)
            self.create_timer(self.p["flush_s"], self.recording.tick)
        self.intent_pub = self.create_publisher(Intent, INTENT_TOPIC, INTENT_QOS)
        self.values_pub = self.create_publisher(Intent, INTENT_VALUES_TOPIC, INTENT_QOS)
        self.create_subscription(AgentStates, STATE_TOPIC, self._on_state, STATE_QOS)
        self.create_subscription(Intent, INTENT_TOPIC, self._on_intent, INTENT_QOS)
        if self.owned is not None:
            for uid in sorted(self.owned):
                self._chain(uid)
        self.timer = self.create_timer(self.p["intent_deadline_s"], self._on_deadline)
        self.timer.cancel()
        who = "every UAV" if self.owned is None else f"UAVs {sorted(self.owned)}"
        model = self.teacher.backend.model
        self.get_logger().info(
            f"teaching {who} with {self.p['backend']} ({model})"
            + (f"; recording into {self.recording.path}" if self.recording else "")
            + "; ready")

    # ------------------------------------------------------------------ chains
    def _chain(self, uid: int) -> IntentChain:
        if uid not in self.chains:
            self.planners[uid] = CorrectingPlanner(self.teacher)
            # strict: the prompt lists every move already chosen, so it waits for all ahead
            sep = self.p["min_separation"]
            self.chains[uid] = IntentChain(uid, self.planners[uid], self.p["intent_deadline_s"],
                                           waves=False, min_separation=sep if sep >= 0 else None)
            self.reject_subs[uid] = self.create_subscription(
                Rejection, rejection_topic(uid),
                lambda msg, u=uid: self._on_rejection(u, msg), REJECT_QOS)
        return self.chains[uid]

    def _teaches(self, uid: int) -> bool:
        return self.owned is None or uid in self.owned

    # ------------------------------------------------------------------- input
    def _record(self, topic: str, data: bytes) -> None:
        self.recording.write(topic, data, self.get_clock().now().nanoseconds)

    def _on_state(self, msg: AgentStates) -> None:
        step = int(msg.step)
        if self.last_step is not None and step < self.last_step:
            self._mission_end("a new mission started")
            self.teacher.reset(self.p["seed"])
            self.reported = False
        self.last_step = step
        order = [int(u) for u in msg.decision_order]
        if not order:
            self._mission_end(f"the mission is over at step {step}")
            return
        for uid in order:
            if self._teaches(uid):
                self._chain(uid)
        ready = [(uid, chain.on_state(msg)) for uid, chain in self.chains.items()]
        if any(chain.waiting for chain in self.chains.values()):
            self.timer.reset()
        self._publish_all(ready)

    def _on_intent(self, msg: Intent) -> None:
        uid = int(msg.uav_id)
        if uid in self.chains:
            return     # its own: handed to the other chains when it was published
        cell = (int(msg.x), int(msg.y))
        ready = [(u, chain.on_intent(int(msg.step), uid, cell, int(msg.attempt)))
                 for u, chain in self.chains.items()]
        if any(c.progressed and c.waiting for c in self.chains.values()):
            self.timer.reset()       # an awaited intent came: the wait starts again
        self._publish_all(ready)

    def _on_deadline(self) -> None:
        self.timer.cancel()
        waiting = [(u, c) for u, c in self.chains.items() if c.waiting]
        for uid, chain in waiting:
            self.get_logger().warning(
                f"step {chain.snap.step}: UAV {uid} waited {self.p['intent_deadline_s']:g} s "
                f"for UAV(s) {list(chain.pending)}; deciding without them")
        self._publish_all([(u, c.on_deadline(now=math.inf)) for u, c in waiting])

    def _on_rejection(self, uid: int, msg: Rejection) -> None:
        if int(msg.reason) == Rejection.STALE:
            self.get_logger().debug(f"stale: {msg.detail}")
            return
        chain = self.chains[uid]
        width = chain.snap.width if chain.snap is not None else 1
        blocked = [index_cell(int(i), width) for i in msg.blocked]
        self.planners[uid].conflict = conflict_of(msg)
        choice = chain.on_rejection(int(msg.step), int(msg.attempt), blocked)
        if choice is None:
            self.planners[uid].conflict = None
            return
        self.get_logger().info(f"rejected ({msg.detail}); asking again with the conflict, "
                               f"attempt {choice.attempt}")
        self._publish_all([(uid, choice)])

    # ------------------------------------------------------------------ output
    def _publish_all(self, pending: list[tuple[int, Optional[Choice]]]) -> None:
        """Publish every decision made, handing each to the other chains at once (so the
        next of its own UAVs decides without a round trip over DDS)."""
        queue = [(u, c) for u, c in pending if c is not None]
        while queue:
            uid, choice = queue.pop(0)
            self._publish(uid, choice)
            cell = choice.decision.cell
            for other, chain in self.chains.items():
                if other != uid:
                    nxt = chain.on_intent(choice.step, uid, cell, choice.attempt)
                    if nxt is not None:
                        queue.append((other, nxt))
        if not any(chain.waiting for chain in self.chains.values()):
            self.timer.cancel()

    def _publish(self, uid: int, choice: Choice) -> None:
        stamp = self.get_clock().now().to_msg()
        msg = intent_msg(choice, uid, stamp)
        self.intent_pub.publish(intent_msg(choice, uid, stamp, values=False))
        self.values_pub.publish(msg)
        self._log_call(uid, choice)

    def _log_call(self, uid: int, choice: Choice) -> None:
        """One line per decision: the teacher's trace of it (tokens, dollars, seconds)."""
        self.times_s.append(choice.decision_time_ms / 1e3)
        t = next((t for t in reversed(self.teacher.traces[-4 * len(self.chains) - 4:])
                  if t.uav_id == uid and t.step == choice.step), None)
        if t is None:
            return
        if self.recording is not None:
            self.recording.trace(t)
        cached = sum(a.cached for a in t.attempts)
        extra = (", fallback" if t.fallback else "") + (", corrective" if t.corrective else "")
        extra += f", {cached} cached" if cached else ""
        extra += f", errors: {'; '.join(t.errors)[:300]}" if t.errors else ""
        cell = tuple(choice.decision.cell)
        self.get_logger().info(
            f"step {choice.step} UAV {uid} attempt {choice.attempt}: -> {cell} [{t.source}] "
            f"{len(t.attempts)} call(s), {t.input_tokens} in + {t.output_tokens} out tokens, "
            f"${t.dollars:.5f}, {t.seconds:.3f} s{extra}")

    def _mission_end(self, why: str) -> None:
        if self.reported or not self.teacher.traces:
            return
        self.reported = True
        self.get_logger().info(f"{why}; teacher: {self.report_line()}")
        if self.recording is not None:
            self.recording.bag.flush()

    def report_line(self) -> str:
        r = teacher_report(self.teacher)
        med = statistics.median(self.times_s) if self.times_s else 0.0
        return (f"{r['decisions']} decisions, {r['calls']} calls ({r['cache_hits']} cached, "
                f"{r.get('failed_calls', 0)} more failed; {r.get('attempts', 0)} HTTP tries), "
                f"{r['input_tokens']} in + {r['output_tokens']} out tokens, "
                f"${r['dollars']:.4f}, {r['seconds']:.2f} s in calls (median decision "
                f"{med:.3f} s), {r['fallbacks']} fallbacks, {r['corrections']} corrections"
                + (f", the circuit breaker opened {r['breaker_openings']}x and answered "
                   f"{r['breaker_open_decisions']} decisions by the fallback"
                   if r.get("breaker_openings") else ""))

    def close(self) -> None:
        """Log the totals and close the bag (metadata.yaml written). Called after a signal
        shut the context down, so it logs to the console only (not through /rosout)."""
        log = rclpy.logging.get_logger(f"{self.get_logger().name}.shutdown")
        if not self.reported and self.teacher.traces:
            log.info(f"shutting down; teacher: {self.report_line()}")
        if self.recording is not None:
            self.recording.close(teacher_report(self.teacher))
            counts = ", ".join(f"{k}: {v}" for k, v in sorted(self.recording.counts.items()))
            log.info(f"bag closed: {self.recording.path} ({counts})")


def main(args=None):
    run_node(TeacherNode, "teacher_node", args)


if __name__ == "__main__":
    main()
