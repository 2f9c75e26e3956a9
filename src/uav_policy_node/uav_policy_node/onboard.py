"""Onboard coordination for one policy node (``coordination:=onboard``): the node's world
replica (``uav_coverage_core.consensus.Replica``, wired by ``uav_coverage_ros.replica_wiring``)
takes the simulator's place. Each round the node decides on its replica's state exactly as it
would on ``/swarm/state`` (the same Snapshot, the same waves), publishes its intent with the
fingerprint of that state, and its replica applies the round once every awaited intent is in
or the deadline passed. A conflict the rules find is answered here by deciding again (the
simulator's Rejection, computed by every replica alike). With ``status_file`` the node writes
its replica's progress after every round, for a supervisor without ROS (the runner ends the
mission from it when the ground is gone)."""
from __future__ import annotations

import json
import os
import time

from uav_coverage_core.consensus.replica import Replica
from uav_coverage_ros.intent_cdr import IntentKey
from uav_coverage_ros.replica_wiring import ReplicaWiring
from uav_coverage_ros.world_params import load_world


class Onboard:
    def __init__(self, node):
        self.node = node
        p = node.p
        sep = p["min_separation"]
        world = load_world(p, sep)
        self.replica = Replica(world, node.uav_id, p["max_retries"])
        self.wiring = ReplicaWiring(node, self.replica, deadline_s=p["round_deadline_s"],
                                    first_deadline_s=p["first_round_deadline_s"],
                                    on_round=self._on_round, on_closed=self._on_closed,
                                    on_conflict=self._on_conflict)
        self.status_file = p["status_file"]
        self.round_t = None
        self.round_ms = 0.0
        self.done_logged = False

    def start(self) -> None:
        self.wiring.start()

    # -------------------------------------------------------------- callbacks
    def _on_round(self) -> None:
        rep, node = self.replica, self.node
        now = time.perf_counter()
        if self.round_t is not None:
            self.round_ms = (now - self.round_t) * 1e3
        self.round_t = now
        if not rep.awaits_own:
            return
        view = rep.decision_view(node.p["chaining"], node.p["wave_rule"])
        node.chain_wait(self.wiring._first())     # the first round's wait is longer
        choice = node.chain.on_state(view)
        if node.chain.waiting:
            node.wait_timer().reset()
        node._publish(choice)
        if node.chain.waiting and node.p["prepare_while_waiting"]:
            node.chain.prepare()

    def _on_conflict(self, c) -> None:
        r = self.replica.round
        if r is None:
            return
        choice = self.node.chain.on_rejection(r.step, int(c.attempt), list(c.blocked))
        if choice is not None:
            self.node.get_logger().info(f"conflict ({c.detail}); deciding again, attempt "
                                        f"{choice.attempt}")
        self.node._publish(choice)

    def _on_closed(self, closed) -> None:
        rep = self.replica
        if closed.missing:
            self.node.get_logger().warning(
                f"step {closed.step}: no intent from UAV(s) {list(closed.missing)} in time; "
                "they stay and are not waited for until they return")
        if closed.held:
            self.node.get_logger().warning(
                f"step {closed.step}: heard no other UAV; holding the cell",
                throttle_duration_sec=5.0)
        if rep.world.done and not self.done_logged:
            self.done_logged = True
            t = rep.world.steps_to_threshold()
            self.node.get_logger().info(f"mission done at step {rep.world.step}: "
                                        + (f"tau reached at step {t}" if t is not None
                                           else "tau not reached"))
        self.write_status()

    # ---------------------------------------------------------------- intents
    def offer_own(self, choice) -> int:
        """This UAV's decision into its own replica; the state fingerprint it carries."""
        rep = self.replica
        if rep.round is None or choice.step != rep.round.step:
            return rep.fp
        key = IntentKey(choice.step, self.node.uav_id, int(choice.decision.cell[0]),
                        int(choice.decision.cell[1]), min(choice.attempt, 255),
                        choice.plan_fingerprint, rep.fp)
        fp = rep.fp
        self.wiring.offer(key)
        return fp

    def on_intent(self, k) -> None:
        if k.uav_id != self.node.uav_id:
            self.wiring.offer(k)

    # ----------------------------------------------------------------- status
    def write_status(self) -> None:
        if not self.status_file:
            return
        w, rep = self.replica.world, self.replica
        t = w.steps_to_threshold()
        data = {"uav_id": self.node.uav_id, "step": w.step,
                "coverage": float(w.coverage_history[-1]), "threshold": w.threshold,
                "reached": bool(w.reached), "done": bool(w.done),
                "steps_to_threshold": -1 if t is None else t, "alive": w.alive_ids(),
                "absent": sorted(rep.absent), "fingerprint": rep.fp,
                "resyncs": rep.resyncs, "round_time_ms": self.round_ms,
                "state_disagreements": self.wiring.last_disagreements,
                "disagreement_rounds": self.wiring.disagreement_rounds,
                "positions": {str(u): list(c) for u, c in w.positions().items()}}
        if w.done:     # the whole flight, for a summary when the ground recorded none of it
            data["paths"] = {str(u): [list(c) for c in s.path] for u, s in w.uavs.items()}
        tmp = f"{self.status_file}.tmp"
        with open(tmp, "w") as f:
            json.dump(data, f)
        os.replace(tmp, self.status_file)
