"""The policy node's state watchdog: one warning when no ``/swarm/state`` came for
``state_timeout_s`` while the mission runs (the simulator died or is out of radio reach), one
info line when states come back. The node keeps waiting; whoever started it stops it."""
from __future__ import annotations

import time

STATE_TIMEOUT_S = 5.0   # [s] the default of the node's state_timeout_s


class StateWatchdog:
    def __init__(self, node, timeout_s: float):
        self.node, self.timeout_s = node, float(timeout_s)
        self.last_t = None        # monotonic [s] of the last state
        self.last_step = None
        self.final = False        # the last state was the mission's final one
        self.silent = False       # the warning was given for this gap
        if self.timeout_s > 0:
            node.create_timer(min(1.0, self.timeout_s / 2), self._check)

    def on_state(self, msg) -> None:
        now = time.monotonic()
        if self.silent:
            self.node.get_logger().info(f"/swarm/state back at step {int(msg.step)} after "
                                        f"{now - self.last_t:.1f} s without one")
        self.silent = False
        self.last_t, self.last_step = now, int(msg.step)
        self.final = len(msg.decision_order) == 0

    def _check(self) -> None:
        if self.last_t is None or self.final or self.silent:
            return
        gap = time.monotonic() - self.last_t
        if gap >= self.timeout_s:
            self.silent = True
            self.node.get_logger().warning(
                f"no /swarm/state for {gap:.1f} s (last: step {self.last_step}): the "
                "simulator is gone or out of reach; waiting for it")
