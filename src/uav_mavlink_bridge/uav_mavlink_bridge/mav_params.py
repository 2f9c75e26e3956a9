"""MAVLink parameter values on the wire, and the link-loss failsafe parameters of ArduPilot and
PX4: what each value does, which ones would do nothing, and the safe value to write. No ROS.

``PARAM_VALUE`` / ``PARAM_SET`` carry every value in a float32 field. ArduPilot casts an
integer to float ("C cast" encoding); PX4 copies the integer's bytes into the field
("bytewise" encoding, ``MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE``). ``encode`` / ``decode``
do both, picked per autopilot by ``bytewise(autopilot)``.

Failsafe parameters (ArduCopter 4.x, PX4 1.14):
* ``FS_GCS_ENABLE`` (int8): 0 disabled, 1 RTL, 2 continue the mission in AUTO (else RTL),
  3 SmartRTL or RTL, 4 SmartRTL or LAND, 5 LAND, 6 DO_LAND_START or RTL, 7 BRAKE or LAND.
  ``FS_GCS_TIMEOUT`` (float) [s]; ``FS_OPTIONS`` (int32 bitmask): bit 1 (2) continue in AUTO on
  a GCS failsafe, bit 4 (16) continue in pilot-controlled modes.
* ``NAV_DLL_ACT`` (int32): 0 disabled, 1 HOLD, 2 RTL, 3 LAND, 5 terminate, 6 disarm;
  ``COM_DL_LOSS_T`` (int32) [s]; ``COM_OF_LOSS_T`` (float) [s] offboard setpoints lost;
  ``COM_OBL_RC_ACT`` (int32): 0 position, 1 altitude, 2 manual, 3 RTL, 4 LAND, 5 HOLD,
  6 terminate, 7 disarm (with no RC, altitude and manual leave the vehicle to the wind).
"""
from __future__ import annotations

import struct
from typing import Optional

from pymavlink.dialects.v20 import ardupilotmega as mavlink

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
INT8, INT16, INT32 = (mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_INT16,
                      mavlink.MAV_PARAM_TYPE_INT32)
_INT_FORMATS = {mavlink.MAV_PARAM_TYPE_UINT8: "B", mavlink.MAV_PARAM_TYPE_INT8: "b",
                mavlink.MAV_PARAM_TYPE_UINT16: "H", mavlink.MAV_PARAM_TYPE_INT16: "h",
                mavlink.MAV_PARAM_TYPE_UINT32: "I", mavlink.MAV_PARAM_TYPE_INT32: "i"}

FAILSAFE_PARAMS = {"ardupilot": ("FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_OPTIONS"),
                   "px4": ("NAV_DLL_ACT", "COM_DL_LOSS_T", "COM_OF_LOSS_T", "COM_OBL_RC_ACT")}
ACTIONS = ("land", "rtl", "hold")
# the value each parameter gets for a safe action (bridge parameter failsafe_action)
SAFE_VALUES = {"land": {"FS_GCS_ENABLE": 5, "NAV_DLL_ACT": 3, "COM_OBL_RC_ACT": 4},
               "rtl": {"FS_GCS_ENABLE": 1, "NAV_DLL_ACT": 2, "COM_OBL_RC_ACT": 3},
               "hold": {"FS_GCS_ENABLE": 7, "NAV_DLL_ACT": 1, "COM_OBL_RC_ACT": 5}}
FS_OPTIONS_CONTINUE_AUTO = 2       # FS_OPTIONS bit 1: continue the mission in AUTO
MAX_TIMEOUT_S = 60.0               # [s] a link-loss timeout longer than this does nothing useful


def bytewise(autopilot: str) -> bool:
    return autopilot == "px4"


def encode(value, param_type: int, by_bytes: bool) -> float:
    """The float32 field's value for ``value`` of ``param_type``."""
    if param_type == REAL32 or param_type not in _INT_FORMATS:
        return float(value)
    if not by_bytes:
        return float(int(value))
    raw = struct.pack("<" + _INT_FORMATS[param_type], int(value)).ljust(4, b"\0")
    return struct.unpack("<f", raw)[0]


def decode(wire: float, param_type: int, by_bytes: bool):
    """The value a PARAM_VALUE's float field stands for (an int for integer types)."""
    if param_type == REAL32 or param_type not in _INT_FORMATS:
        return float(wire)
    if not by_bytes:
        return int(round(wire))
    fmt = _INT_FORMATS[param_type]
    return struct.unpack("<" + fmt, struct.pack("<f", wire)[:struct.calcsize(fmt)])[0]


def name_of(msg) -> str:
    """The parameter name of a PARAM_* message (pymavlink gives str or bytes, NUL-padded)."""
    pid = msg.param_id
    if isinstance(pid, bytes):
        pid = pid.decode("ascii", "replace")
    return pid.split("\0", 1)[0]


def unsafe_reason(autopilot: str, mode: str, values: dict) -> Optional[str]:
    """One line naming the parameter whose value leaves a lost link without a failsafe
    action, for a bridge in ``mode`` (guided / mission); None when all is safe. ``values``:
    name -> decoded value (a missing name is reported as unread)."""
    for name in FAILSAFE_PARAMS[autopilot]:
        if name not in values:
            return f"failsafe parameter {name} could not be read from the vehicle"
    v = values
    if autopilot == "ardupilot":
        if v["FS_GCS_ENABLE"] == 0:
            return "FS_GCS_ENABLE = 0: the GCS failsafe is disabled, a lost link would do nothing"
        if mode == "mission" and v["FS_GCS_ENABLE"] == 2:
            return "FS_GCS_ENABLE = 2: the mission would go on in AUTO with the link lost"
        if mode == "mission" and int(v["FS_OPTIONS"]) & FS_OPTIONS_CONTINUE_AUTO:
            return (f"FS_OPTIONS = {v['FS_OPTIONS']} (bit 1 set): the mission would go on in AUTO "
                    "with the link lost")
        if not 0 < v["FS_GCS_TIMEOUT"] <= MAX_TIMEOUT_S:
            return f"FS_GCS_TIMEOUT = {v['FS_GCS_TIMEOUT']:g} s is outside 0..{MAX_TIMEOUT_S:g} s"
        return None
    if v["NAV_DLL_ACT"] == 0:
        return "NAV_DLL_ACT = 0: the data link loss failsafe is disabled, a lost link would do nothing"
    if not 0 < v["COM_DL_LOSS_T"] <= MAX_TIMEOUT_S:
        return f"COM_DL_LOSS_T = {v['COM_DL_LOSS_T']} s is outside 0..{MAX_TIMEOUT_S:g} s"
    if mode == "guided":
        if v["COM_OBL_RC_ACT"] in (1, 2):
            return (f"COM_OBL_RC_ACT = {v['COM_OBL_RC_ACT']}: with no pilot the offboard loss "
                    "failsafe would leave the vehicle drifting")
        if not 0 < v["COM_OF_LOSS_T"] <= MAX_TIMEOUT_S:
            return f"COM_OF_LOSS_T = {v['COM_OF_LOSS_T']:g} s is outside 0..{MAX_TIMEOUT_S:g} s"
    return None


def safe_settings(autopilot: str, action: str, timeout_s: float, values: dict) -> dict:
    """name -> value to write for ``action`` with link-loss timeout ``timeout_s`` [s]; only
    the parameters whose value differs from ``values``."""
    want = {k: v for k, v in SAFE_VALUES[action].items() if k in FAILSAFE_PARAMS[autopilot]}
    if autopilot == "ardupilot":
        want["FS_GCS_TIMEOUT"] = float(timeout_s)
        if "FS_OPTIONS" in values:
            want["FS_OPTIONS"] = int(values["FS_OPTIONS"]) & ~FS_OPTIONS_CONTINUE_AUTO
    else:
        want["COM_DL_LOSS_T"] = int(round(timeout_s))
    return {k: v for k, v in want.items() if values.get(k) != v}
