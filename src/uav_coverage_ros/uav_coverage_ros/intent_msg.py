"""The ``uav_coverage_msgs/Intent`` of one decision in the chain, as the policy node and the
teacher node publish it (``planners.chain.Choice`` -> message): without the candidates' values
on the sequencing topic ``/swarm/intents`` (all the chain needs, small on the radio), with
them on ``/swarm/intent_values`` (for the recorder and the teacher)."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from uav_coverage_msgs.msg import ActionValue, Intent

from uav_coverage_core.planners.chain import Choice


def intent_msg(choice: Choice, uav_id: int, stamp: Time, values: bool = True,
               plan_fingerprint: int | None = None, state_fingerprint: int = 0) -> Intent:
    """The Intent for ``choice`` of UAV ``uav_id``: the chosen cell, the attempt (capped at the
    field's 255), the fingerprint of the plan decided on (``choice``'s unless given), the
    backend, the world replica's fingerprint (onboard coordination; 0: ground), the decision time, and with ``values`` every candidate's value (a non-finite
    score goes out as 0: NaN is never sent) with its reason."""
    d = choice.decision
    msg = Intent()
    msg.header.stamp = stamp
    msg.header.frame_id = "map"
    msg.step = choice.step
    msg.uav_id = uav_id
    msg.x, msg.y = int(d.cell[0]), int(d.cell[1])
    msg.attempt = min(choice.attempt, 255)
    fp = choice.plan_fingerprint if plan_fingerprint is None else plan_fingerprint
    msg.plan_fingerprint = int(fp) & 0xFFFFFFFF
    msg.state_fingerprint = int(state_fingerprint) & 0xFFFFFFFF
    msg.source = d.values.source
    msg.decision_time_ms = float(choice.decision_time_ms)
    if not values:
        return msg
    msg.values = [ActionValue(x=int(c[0]), y=int(c[1]),
                              score=float(s) if math.isfinite(s) else 0.0, reason=str(r))
                  for c, s, r in zip(d.values.cells, d.values.scores, d.values.reasons)]
    return msg
