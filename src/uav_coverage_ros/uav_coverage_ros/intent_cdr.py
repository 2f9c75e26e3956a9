"""Read the few fields of a serialized ``uav_coverage_msgs/Intent`` that sequencing needs
(step, UAV id, cell, attempt, plan fingerprint) straight from its CDR bytes, without building
the message.

Every node on the sequencing topic hears every intent of every UAV, values of all candidates
included; rebuilding those ActionValue objects in Python for each one costs more than the
decision. The simulator and the policy nodes subscribe raw and read only this prefix:

    encapsulation (4 bytes) | header.stamp.sec int32 | header.stamp.nanosec uint32 |
    header.frame_id string (uint32 length with the NUL, bytes) | pad to 4 |
    step uint32 | uav_id uint32 | x int32 | y int32 | attempt uint8 | pad to 4 |
    plan_fingerprint uint32 | state_fingerprint uint32 | ...

Offsets after the encapsulation are aligned to the field size (XCDR1, as Fast DDS writes it).
``tests/test_ros_codec.py`` holds this against ``rclpy.serialization``.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

_HEAD = {0: ">", 1: "<"}   # encapsulation kind byte: 0 CDR_BE, 1 CDR_LE


class IntentKey(NamedTuple):
    step: int       # [step]
    uav_id: int     # [-]
    x: int          # [grid cell, map frame]
    y: int          # [grid cell, map frame]
    attempt: int    # [-]
    plan_fingerprint: int = 0   # [-] CRC-32 of the sender's onboard plan (0: none)
    state_fingerprint: int = 0  # [-] CRC-32 of the sender's world replica (0: ground mode)


def read_intent(data: bytes) -> IntentKey:
    """The sequencing fields of a CDR-serialized Intent; ValueError on bytes that are not one."""
    if len(data) < 4 + 12 + 28 or data[0] != 0 or data[1] not in _HEAD:
        raise ValueError("not a CDR-serialized Intent (bad encapsulation or too short)")
    order = _HEAD[data[1]]
    (n,) = struct.unpack_from(order + "I", data, 4 + 8)
    body = 8 + 4 + n                      # offset after frame_id, relative to the data start
    body = (body + 3) & ~3                # align 4 for the uint32 step
    if 4 + body + 28 > len(data):
        raise ValueError("not a CDR-serialized Intent (frame_id runs past the end)")
    step, uav_id, x, y = struct.unpack_from(order + "IIii", data, 4 + body)
    plan, state = struct.unpack_from(order + "II", data, 4 + body + 20)
    return IntentKey(step, uav_id, x, y, data[4 + body + 16], plan, state)
