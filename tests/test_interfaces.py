"""uav_coverage_msgs: every message and service is generated, imports, and round-trips
through rclpy.serialization (CDR bytes) with every field set to a non-default value.

Run in the workspace environment (`make test`, or `source install/setup.bash` first).
"""
import importlib
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "uav_coverage_msgs"
SHARE = ROOT / "install" / "uav_coverage_msgs" / "share" / "uav_coverage_msgs"

try:
    from rclpy.serialization import deserialize_message, serialize_message
    import uav_coverage_msgs.msg  # noqa: F401
except ImportError as exc:  # pragma: no cover - a set-up problem, not a test result
    pytest.fail(f"uav_coverage_msgs does not import ({exc}): run `make test`, or `make setup` "
                "then `source install/setup.bash`", pytrace=False)

MSG_NAMES = sorted(p.stem for p in (SRC / "msg").glob("*.msg"))
SRV_NAMES = sorted(p.stem for p in (SRC / "srv").glob("*.srv"))

# Non-default values per basic type; `k` varies them between fields so swapped fields show.
_BASIC = {
    "boolean": lambda k: True,
    "octet": lambda k: bytes([200 + k % 50]),
    "uint8": lambda k: 200 + k % 50,
    "int8": lambda k: -100 + k,
    "uint16": lambda k: 60000 + k,
    "int16": lambda k: -30000 + k,
    "uint32": lambda k: 4_000_000_000 + k,
    "int32": lambda k: -2_000_000_000 + k,
    "uint64": lambda k: 2**63 + k,
    "int64": lambda k: -(2**62) - k,
    "float": lambda k: 0.25 + k,          # float32: exactly representable
    "double": lambda k: math.pi + k,
    "string": lambda k: f"field {k}: déjà vu ✓",
}


def _value(type_name, k):
    """A non-default value for a field whose type is `type_name` (rosidl's spelling)."""
    seq = re.fullmatch(r"sequence<(.+?)(?:, \d+)?>", type_name)
    if seq:
        return [_value(seq.group(1), k + i) for i in range(3)]
    arr = re.fullmatch(r"(.+)\[(\d+)\]", type_name)
    if arr:
        return [_value(arr.group(1), k + i) for i in range(int(arr.group(2)))]
    if type_name in _BASIC:
        return _BASIC[type_name](k)
    bounded = re.fullmatch(r"string<\d+>", type_name)
    if bounded:
        return "s"
    pkg, _, name = type_name.partition("/")
    return _filled(getattr(importlib.import_module(f"{pkg}.msg"), name), k)


def _filled(cls, k=0):
    """An instance of message class `cls` with every field (recursively) set off its default."""
    msg = cls()
    for i, (field, type_name) in enumerate(cls.get_fields_and_field_types().items()):
        setattr(msg, field, _value(type_name, k + i + 1))
    return msg


def _roundtrip(msg):
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 4
    back = deserialize_message(data, type(msg))
    assert back is not msg
    return back


def test_every_interface_file_was_generated():
    assert MSG_NAMES and SRV_NAMES, f"no .msg/.srv under {SRC}"
    for kind, names in (("msg", MSG_NAMES), ("srv", SRV_NAMES)):
        module = importlib.import_module(f"uav_coverage_msgs.{kind}")
        missing = [n for n in names if not hasattr(module, n)]
        assert not missing, f"not generated (listed in CMakeLists.txt?): {missing}"
        installed = sorted(p.stem for p in (SHARE / kind).glob(f"*.{kind}"))
        assert installed == names


@pytest.mark.parametrize("name", MSG_NAMES)
def test_message_roundtrip_non_default(name):
    cls = getattr(importlib.import_module("uav_coverage_msgs.msg"), name)
    msg = _filled(cls)
    default = cls()
    for field in cls.get_fields_and_field_types():
        assert getattr(msg, field) != getattr(default, field), f"{name}.{field} left at default"
    back = _roundtrip(msg)
    assert back == msg
    assert back != default
    # Every field survives, not only the message as a whole.
    for field in cls.get_fields_and_field_types():
        assert getattr(back, field) == getattr(msg, field), f"{name}.{field} changed"


@pytest.mark.parametrize("name", SRV_NAMES)
def test_service_roundtrip_non_default(name):
    srv = getattr(importlib.import_module("uav_coverage_msgs.srv"), name)
    for part in (srv.Request, srv.Response):
        msg = _filled(part)
        assert msg != part()
        assert _roundtrip(msg) == msg


def test_intent_with_values_roundtrip_exact():
    from uav_coverage_msgs.msg import ActionValue, Intent

    values = [ActionValue(x=x, y=y, score=float(10 * x + y), reason=f"cell {x},{y}")
              for x in range(3) for y in range(3)]
    intent = Intent(step=41, uav_id=3, x=2, y=1, attempt=2, source="greedy",
                    decision_time_ms=1.5, values=values)
    intent.header.frame_id = "map"
    intent.header.stamp.sec = 1_700_000_000
    intent.header.stamp.nanosec = 999_999_999
    back = _roundtrip(intent)
    assert back == intent
    assert [(v.x, v.y, v.score, v.reason) for v in back.values] == \
        [(v.x, v.y, v.score, v.reason) for v in values]
    assert back.header.stamp.nanosec == 999_999_999


def test_agent_states_grids_roundtrip():
    from uav_coverage_msgs.msg import AgentState, AgentStates

    width, height = 7, 5
    obstacles = [1 if (x + y) % 4 == 0 else 0 for y in range(height) for x in range(width)]
    covered = [1 if x < 3 else 0 for y in range(height) for x in range(width)]
    states = AgentStates(step=12, decision_order=[2, 0], width=width, height=height,
                         threshold=0.75, obstacles=obstacles, covered=covered,
                         coverage_history=[0.0, 0.25, 0.5],
                         agents=[AgentState(id=0, x=1, y=2, radius=1, alive=True, path=[0, 8, 15]),
                                 AgentState(id=1, x=6, y=4, radius=3, alive=False, path=[34]),
                                 AgentState(id=2, x=0, y=0, radius=2, alive=True, path=[0])])
    back = _roundtrip(states)
    assert back == states
    assert list(back.obstacles) == obstacles and list(back.covered) == covered
    assert [a.alive for a in back.agents] == [True, False, True]
    assert back.threshold == 0.75  # float32: exactly representable values only


def test_rejection_constants_unique_and_declared():
    from uav_coverage_msgs.msg import Rejection

    text = (SRC / "msg" / "Rejection.msg").read_text()
    declared = dict(re.findall(r"^\s*uint8\s+([A-Z_][A-Z0-9_]*)\s*=\s*(\d+)", text, re.M))
    assert {"COLLISION", "OBSTACLE", "OUTSIDE", "TOO_FAR", "STALE"} <= set(declared)
    for name, value in declared.items():
        assert getattr(Rejection, name) == int(value)
    values = [getattr(Rejection, name) for name in declared]
    assert len(set(values)) == len(values), f"duplicate Rejection constants: {declared}"
    assert 0 not in values, "0 is the default of `reason`: no constant may use it"
    msg = Rejection(reason=Rejection.TOO_FAR, other_uav_id=-1, blocked=[3, 4], detail="too far")
    assert _roundtrip(msg).reason == Rejection.TOO_FAR


def test_deserialize_rejects_truncated_bytes():
    from uav_coverage_msgs.msg import Intent

    data = serialize_message(_filled(Intent))
    with pytest.raises(Exception):
        deserialize_message(data[: len(data) // 3], Intent)
