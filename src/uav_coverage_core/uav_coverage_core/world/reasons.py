"""Why an intent was refused: the kinds of ``World.check_moves`` (``VIOLATION_KINDS``) plus
``stale`` (an intent for another step), and their codes in ``uav_coverage_msgs/Rejection``
(``Rejection.COLLISION`` ...; ``tests/test_ros_lockstep.py`` holds the two equal). The one
table the simulator, the teacher's corrective re-query and the bag summary read."""
from __future__ import annotations

from .world import VIOLATION_KINDS

REASON_CODES: dict[str, int] = {"collision": 1, "obstacle": 2, "outside": 3, "too_far": 4,
                                "stale": 5, "swap": 6, "separation": 7}
REASON_KINDS: dict[int, str] = {code: kind for kind, code in REASON_CODES.items()}
assert set(VIOLATION_KINDS) | {"stale"} == set(REASON_CODES)


def reason_kind(code: int, default: str = "stale") -> str:
    """The kind of a ``Rejection.reason`` code; ``default`` for a code no table knows."""
    return REASON_KINDS.get(int(code), default)
