"""Autopilot flight modes and COMMAND_LONG with COMMAND_ACK and bounded retries. No ROS here.

Modes are set with ``MAV_CMD_DO_SET_MODE``: param1 = ``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED``,
param2 = the custom mode (ArduCopter's mode number; PX4's main mode), param3 = PX4's sub mode.
A vehicle's heartbeat reports the mode in ``custom_mode``: ArduCopter's number as is; PX4's as
``main << 16 | sub << 24``.

``CommandQueue`` sends one command at a time and waits for its ``COMMAND_ACK``: on a timeout
it resends (``confirmation`` counts the resends, as the MAVLink command protocol asks) up to
``retries`` times; ``MAV_RESULT_IN_PROGRESS`` restarts the wait; ``TEMPORARILY_REJECTED``
waits a timeout and retries; ``DENIED``, ``UNSUPPORTED``, ``FAILED`` end the command.
Each finished command lands in ``results`` as a ``CommandResult``.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Optional

from pymavlink.dialects.v20 import ardupilotmega as mavlink

# ArduCopter custom modes (ArduCopter/mode.h)
ARDUCOPTER_MODES = {"STABILIZE": 0, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "LOITER": 5,
                    "RTL": 6, "LAND": 9, "BRAKE": 17}
# PX4 (main mode, sub mode) (px4_custom_mode.h); AUTO's sub modes
PX4_MODES = {"POSCTL": (3, 0), "OFFBOARD": (6, 0), "HOLD": (4, 3), "MISSION": (4, 4),
             "RTL": (4, 5), "LAND": (4, 6), "TAKEOFF": (4, 2), "READY": (4, 1)}
AUTOPILOTS = ("ardupilot", "px4")

RESULT_NAMES = {v: k for k, v in vars(mavlink).items()
                if k.startswith("MAV_RESULT_") and isinstance(v, int) and k != "MAV_RESULT_ENUM_END"}


def mode_params(autopilot: str, mode: str) -> tuple[float, float, float]:
    """(param1, param2, param3) of MAV_CMD_DO_SET_MODE for ``mode`` on ``autopilot``."""
    flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    if autopilot == "ardupilot":
        return flag, float(ARDUCOPTER_MODES[mode]), 0.0
    main, sub = PX4_MODES[mode]
    return flag, float(main), float(sub)


def heartbeat_custom_mode(autopilot: str, mode: str) -> int:
    """The heartbeat ``custom_mode`` a vehicle in ``mode`` reports."""
    if autopilot == "ardupilot":
        return ARDUCOPTER_MODES[mode]
    main, sub = PX4_MODES[mode]
    return (main << 16) | (sub << 24)


def mode_name(autopilot: str, custom_mode: int) -> str:
    """The name of a heartbeat's ``custom_mode`` ('UNKNOWN(n)' when not in the tables)."""
    for name in (ARDUCOPTER_MODES if autopilot == "ardupilot" else PX4_MODES):
        if heartbeat_custom_mode(autopilot, name) == custom_mode:
            return name
    return f"UNKNOWN({custom_mode})"


@dataclass
class CommandResult:
    """How a command ended: ``ok``, the last MAV_RESULT (None: no ack at all), attempts sent."""

    name: str
    command: int
    ok: bool
    result: Optional[int]
    attempts: int
    detail: str


@dataclass
class _Pending:
    name: str
    command: int
    params: tuple
    attempts: int = 0
    deadline: float = 0.0
    last_result: Optional[int] = None
    on_done: Optional[Callable[[CommandResult], None]] = field(default=None, repr=False)


class CommandQueue:
    """Commands to (``target_system``, ``target_component``) one after another.

    ``send(msg)`` writes a packet; ``encoder`` is a pymavlink MAVLink object (for
    ``command_long_encode``). ``timeout_s`` [s] per attempt; ``retries`` resends after the
    first attempt."""

    def __init__(self, send: Callable, encoder, target: tuple[int, int], timeout_s: float = 1.0,
                 retries: int = 3):
        self.send, self.encoder, self.target = send, encoder, target
        self.timeout_s, self.retries = timeout_s, retries
        self.queue: deque[_Pending] = deque()
        self.current: Optional[_Pending] = None
        self.results: list[CommandResult] = []
        self.resends = 0

    @property
    def idle(self) -> bool:
        return self.current is None and not self.queue

    def push(self, name: str, command: int, params=(),
             on_done: Optional[Callable[[CommandResult], None]] = None) -> None:
        """Queue COMMAND_LONG ``command`` with up to 7 ``params``; ``on_done(CommandResult)``
        is called when it ends (and the result appended to ``results``)."""
        p = tuple(float(v) for v in params) + (0.0,) * (7 - len(params))
        self.queue.append(_Pending(name, int(command), p, on_done=on_done))

    def clear(self) -> None:
        """Drop what waits and what is in flight (no result for them)."""
        self.queue.clear()
        self.current = None

    def _transmit(self, p: _Pending, now: float) -> None:
        msg = self.encoder.command_long_encode(self.target[0], self.target[1], p.command,
                                               min(p.attempts, 255), *p.params)
        self.send(msg)
        p.attempts += 1
        p.deadline = now + self.timeout_s

    def _finish(self, p: _Pending, ok: bool, detail: str) -> None:
        r = CommandResult(p.name, p.command, ok, p.last_result, p.attempts, detail)
        self.results.append(r)
        self.current = None
        if p.on_done is not None:
            p.on_done(r)

    def on_ack(self, msg, now: float) -> bool:
        """Handle a COMMAND_ACK; False when no command of its id is in flight (unexpected)."""
        p = self.current
        if p is None or int(msg.command) != p.command:
            return False
        p.last_result = int(msg.result)
        if p.last_result == mavlink.MAV_RESULT_ACCEPTED:
            self._finish(p, True, "accepted")
        elif p.last_result == mavlink.MAV_RESULT_IN_PROGRESS:
            p.deadline = now + self.timeout_s
        elif p.last_result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED:
            p.deadline = now + self.timeout_s    # try again after a timeout
        else:
            self._finish(p, False, RESULT_NAMES.get(p.last_result, str(p.last_result)))
        return True

    def poll(self, now: float) -> None:
        """Start the next command, resend on timeout, give up after the retries."""
        if self.current is None and self.queue:
            self.current = self.queue.popleft()
            self._transmit(self.current, now)
            return
        p = self.current
        if p is None or now < p.deadline:
            return
        if p.attempts > self.retries:
            what = (RESULT_NAMES.get(p.last_result, str(p.last_result))
                    if p.last_result is not None else "no COMMAND_ACK")
            self._finish(p, False, f"{what} after {p.attempts} attempts")
            return
        self.resends += 1
        self._transmit(p, now)
