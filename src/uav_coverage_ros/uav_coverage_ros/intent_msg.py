"""The ``uav_coverage_msgs/Intent`` of one decision in the chain, as the policy node and the
teacher node publish it on ``/swarm/intents`` (``planners.chain.Choice`` -> message)."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from uav_coverage_msgs.msg import ActionValue, Intent

from uav_coverage_core.planners.chain import Choice


def intent_msg(choice: Choice, uav_id: int, stamp: Time) -> Intent:
    """The Intent for ``choice`` of UAV ``uav_id``: the chosen cell, the attempt (capped at the
    field's 255), the backend, the decision time, and every candidate's value (a non-finite
    score goes out as 0: NaN is never sent) with its reason."""
    d = choice.decision
    msg = Intent()
    msg.header.stamp = stamp
    msg.header.frame_id = "map"
    msg.step = choice.step
    msg.uav_id = uav_id
    msg.x, msg.y = int(d.cell[0]), int(d.cell[1])
    msg.attempt = min(choice.attempt, 255)
    msg.source = d.values.source
    msg.decision_time_ms = float(choice.decision_time_ms)
    msg.values = [ActionValue(x=int(c[0]), y=int(c[1]),
                              score=float(s) if math.isfinite(s) else 0.0, reason=str(r))
                  for c, s, r in zip(d.values.cells, d.values.scores, d.values.reasons)]
    return msg
