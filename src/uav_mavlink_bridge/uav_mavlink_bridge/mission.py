"""The MAVLink mission protocol, GCS side: build the items of a path of cells, upload them,
download them back. No ROS here; both transfers are sans-IO state machines driven by
``on_message(msg, now)`` and ``poll(now)`` (``now``: monotonic seconds).

Upload: ``MISSION_COUNT`` -> the vehicle asks ``MISSION_REQUEST_INT(seq)`` (or the legacy
``MISSION_REQUEST``) for each item -> ``MISSION_ITEM_INT(seq)`` -> ``MISSION_ACK``. On a
timeout the last packet (the count, or the last item) is sent again, at most ``retries``
times in a row; any progress resets the count. A duplicate or earlier request is answered
again (the vehicle re-asks after its own timeout).
Download: ``MISSION_REQUEST_LIST`` -> ``MISSION_COUNT`` -> ``MISSION_REQUEST_INT(seq)`` ->
``MISSION_ITEM_INT(seq)`` ... -> our ``MISSION_ACK``; timeouts resend the last request.
A lost final ``MISSION_ACK`` leaves an upload unconfirmed: download and compare to be sure.

ArduPilot keeps its home position at seq 0 (it overwrites whatever is uploaded there), so an
ArduPilot mission starts with a home item; PX4 missions start with the first real item.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .geo import GridFrame

MISSION_RESULT_NAMES = {v: k for k, v in vars(mavlink).items()
                        if k.startswith("MAV_MISSION_") and isinstance(v, int)
                        and not k.startswith("MAV_MISSION_TYPE") and "ENUM_END" not in k}


@dataclass(frozen=True)
class Item:
    """One mission item as MISSION_ITEM_INT carries it: x, y = lat, lon [deg * 1e7], z [m]
    (relative to home in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT), params 1..4 as the command says."""

    seq: int
    frame: int
    command: int
    x: int
    y: int
    z: float
    params: tuple = (0.0, 0.0, 0.0, 0.0)
    autocontinue: int = 1

    def same_as(self, other: "Item") -> bool:
        """Equal as sent on the wire (z and params compared as float32)."""
        def f32(v):
            return float(struct.unpack("<f", struct.pack("<f", v))[0])

        def eq(a, b):
            a, b = f32(a), f32(b)
            return a == b or (math.isnan(a) and math.isnan(b))

        return ((self.seq, self.frame, self.command, self.x, self.y, self.autocontinue)
                == (other.seq, other.frame, other.command, other.x, other.y, other.autocontinue)
                and eq(self.z, other.z) and all(eq(a, b) for a, b in zip(self.params, other.params)))


def e7(deg: float) -> int:
    """[deg] -> [deg * 1e7] as MAVLink's int32 lat/lon (1e-7 deg is 1.1 cm or less)."""
    return int(round(deg * 1e7))


def path_items(frame: GridFrame, cells: Sequence[tuple[int, int]], altitude_m: float,
               autopilot: str, takeoff: bool = True, acceptance_m: float = 1.0) -> list[Item]:
    """The mission flying ``cells`` (consecutive repeats dropped) at ``altitude_m`` [m, relative]:
    ArduPilot's home item at seq 0, then NAV_TAKEOFF over the first cell when ``takeoff``, then
    one NAV_WAYPOINT per cell centre (acceptance radius ``acceptance_m`` [m])."""
    path = [c for i, c in enumerate(cells) if i == 0 or tuple(c) != tuple(cells[i - 1])]
    if not path:
        return []
    rel = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    lat0, lon0 = frame.cell_to_geodetic(*path[0])
    out: list[Item] = []
    if autopilot == "ardupilot":
        out.append(Item(0, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_WAYPOINT, e7(lat0),
                        e7(lon0), 0.0))
    if takeoff:
        out.append(Item(len(out), rel, mavlink.MAV_CMD_NAV_TAKEOFF, e7(lat0), e7(lon0),
                        float(altitude_m), (0.0, 0.0, 0.0, math.nan)))
    for c in path:
        lat, lon = frame.cell_to_geodetic(*c)
        out.append(Item(len(out), rel, mavlink.MAV_CMD_NAV_WAYPOINT, e7(lat), e7(lon),
                        float(altitude_m), (0.0, float(acceptance_m), 0.0, math.nan)))
    return out


def item_from_msg(msg) -> Item:
    return Item(int(msg.seq), int(msg.frame), int(msg.command), int(msg.x), int(msg.y),
                float(msg.z), (float(msg.param1), float(msg.param2), float(msg.param3),
                               float(msg.param4)), int(msg.autocontinue))


class _Transfer:
    """What upload and download share: target, timeouts, retries, the end state."""

    def __init__(self, send: Callable, encoder, target: tuple[int, int], timeout_s: float = 1.5,
                 retries: int = 5, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION):
        self.send, self.encoder, self.target = send, encoder, target
        self.timeout_s, self.retries, self.mission_type = timeout_s, retries, mission_type
        self.state = "idle"              # idle, running, done, failed
        self.detail = ""
        self.deadline = 0.0
        self.tries_left = retries
        self.resends = 0                 # [packets] sent again after a timeout, in all

    @property
    def finished(self) -> bool:
        return self.state in ("done", "failed")

    def _fail(self, detail: str) -> None:
        self.state, self.detail = "failed", detail

    def _progress(self, now: float) -> None:
        self.tries_left = self.retries
        self.deadline = now + self.timeout_s

    def _for_us(self, msg) -> bool:
        return getattr(msg, "mission_type", 0) == self.mission_type

    def poll(self, now: float) -> None:
        if self.state != "running" or now < self.deadline:
            return
        if self.tries_left <= 0:
            self._fail(f"timeout: {self._waiting_for()} did not come after {self.retries} resends")
            return
        self.tries_left -= 1
        self.resends += 1
        self.deadline = now + self.timeout_s
        self._resend()


class MissionUpload(_Transfer):
    """Upload ``items`` (seq 0..n-1). ``state`` ends 'done' on MISSION_ACK(ACCEPTED) after every
    item was asked for, 'failed' on an error ack or when the retries run out."""

    def start(self, items: Sequence[Item], now: float) -> None:
        self.items = list(items)
        if [it.seq for it in self.items] != list(range(len(self.items))):
            raise ValueError("mission items must be numbered 0..n-1 in order")
        self.last_sent: Optional[int] = None
        self.highest = -1
        self.state = "running"
        self._send_count()
        self._progress(now)

    def _send_count(self) -> None:
        self.send(self.encoder.mission_count_encode(self.target[0], self.target[1],
                                                    len(self.items), self.mission_type))

    def _send_item(self, seq: int) -> None:
        it = self.items[seq]
        self.send(self.encoder.mission_item_int_encode(
            self.target[0], self.target[1], it.seq, it.frame, it.command, 0, it.autocontinue,
            *it.params, it.x, it.y, it.z, self.mission_type))
        self.last_sent = seq

    def _waiting_for(self) -> str:
        return ("the first MISSION_REQUEST_INT" if self.last_sent is None
                else f"the request after item {self.last_sent}")

    def _resend(self) -> None:
        if self.last_sent is None:
            self._send_count()
        else:
            self._send_item(self.last_sent)

    def on_message(self, msg, now: float) -> bool:
        """Handle MISSION_REQUEST(_INT) and MISSION_ACK; False when not expected now."""
        if self.state != "running" or not self._for_us(msg):
            return False
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = int(msg.seq)
            if not 0 <= seq < len(self.items):
                return False
            if seq > self.highest:
                self.highest = seq
                self._progress(now)
            self._send_item(seq)
            return True
        if kind == "MISSION_ACK":
            if int(msg.type) != mavlink.MAV_MISSION_ACCEPTED:
                self._fail("MISSION_ACK " + MISSION_RESULT_NAMES.get(int(msg.type), str(msg.type)))
            elif self.highest == len(self.items) - 1:
                self.state, self.detail = "done", f"{len(self.items)} items accepted"
            else:
                self._fail(f"MISSION_ACK accepted after only {self.highest + 1} of "
                           f"{len(self.items)} items")
            return True
        return False


class MissionDownload(_Transfer):
    """Read the vehicle's mission back into ``items``; 'done' once all are in (and our
    MISSION_ACK went out)."""

    def start(self, now: float) -> None:
        self.items: list[Item] = []
        self.count: Optional[int] = None
        self.state = "running"
        self._resend()
        self._progress(now)

    def _waiting_for(self) -> str:
        return "MISSION_COUNT" if self.count is None else f"item {len(self.items)}"

    def _resend(self) -> None:
        if self.count is None:
            self.send(self.encoder.mission_request_list_encode(self.target[0], self.target[1],
                                                               self.mission_type))
        else:
            self.send(self.encoder.mission_request_int_encode(self.target[0], self.target[1],
                                                              len(self.items), self.mission_type))

    def _next(self, now: float) -> None:
        if len(self.items) >= self.count:
            self.send(self.encoder.mission_ack_encode(self.target[0], self.target[1],
                                                      mavlink.MAV_MISSION_ACCEPTED,
                                                      self.mission_type))
            self.state, self.detail = "done", f"{self.count} items read"
            return
        self._resend()
        self._progress(now)

    def on_message(self, msg, now: float) -> bool:
        if self.state != "running" or not self._for_us(msg):
            return False
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            if self.count is not None:
                return int(msg.count) == self.count   # a repeat: our list request was resent
            self.count = int(msg.count)
            self._next(now)
            return True
        if kind == "MISSION_ITEM_INT" and self.count is not None:
            if int(msg.seq) != len(self.items):
                return False                          # a late repeat of an earlier item
            self.items.append(item_from_msg(msg))
            self._next(now)
            return True
        return False


def same_mission(sent: Sequence[Item], read: Sequence[Item], autopilot: str) -> tuple[bool, str]:
    """Whether a read-back mission equals the uploaded one (ArduPilot's seq 0 is its home, not
    compared); (ok, what differs)."""
    if len(sent) != len(read):
        return False, f"{len(read)} items read back, {len(sent)} sent"
    for a, b in zip(sent, read):
        if autopilot == "ardupilot" and a.seq == 0:
            continue
        if not a.same_as(b):
            return False, f"item {a.seq} differs: sent {a}, read {b}"
    return True, "equal"


MISSION_ATTEMPTS = 3         # [-] uploads (each verified by a download) before giving up


class MissionFlow:
    """Upload ``items``, read them back, compare; on any failure upload again, at most
    ``attempts`` times. ``state``: uploading, verifying, verified, failed (``detail`` why)."""

    def __init__(self, send: Callable, encoder, target: tuple[int, int], autopilot: str,
                 timeout_s: float = 1.5, retries: int = 5, attempts: int = MISSION_ATTEMPTS,
                 log: Optional[Callable[[str, str], None]] = None):
        self.args = (send, encoder, target, timeout_s, retries)
        self.autopilot, self.attempts = autopilot, attempts
        self.log = log or (lambda level, text: None)
        self.items: list[Item] = []
        self.tries = 0
        self.resends = 0
        self.transfer: Optional[_Transfer] = None
        self.state, self.detail = "idle", ""

    @property
    def finished(self) -> bool:
        return self.state in ("verified", "failed")

    def start(self, items: Sequence[Item], now: float) -> None:
        self.items = list(items)
        self._upload(now)

    def _upload(self, now: float) -> None:
        self.tries += 1
        self.transfer = MissionUpload(*self.args)
        self.transfer.start(self.items, now)
        self.state = "uploading"
        self.log("info", f"uploading {len(self.items)} mission items (attempt {self.tries})")

    def on_message(self, msg, now: float) -> bool:
        if self.transfer is None or not self.transfer.on_message(msg, now):
            return False
        self._step(now)
        return True

    def poll(self, now: float) -> None:
        if self.transfer is not None:
            self.transfer.poll(now)
            self._step(now)

    def _step(self, now: float) -> None:
        t = self.transfer
        if t is None or not t.finished:
            return
        self.resends += t.resends
        self.transfer = None
        if isinstance(t, MissionUpload) and t.state == "done":
            self.transfer = MissionDownload(*self.args)
            self.transfer.start(now)
            self.state = "verifying"
            return
        ok, detail = (same_mission(self.items, t.items, self.autopilot)
                      if t.state == "done" else (False, t.detail))
        if ok:
            self.state, self.detail = "verified", f"{len(self.items)} items uploaded and read back"
        elif self.tries < self.attempts:
            self.log("warn", f"mission transfer failed: {detail}; again")
            self._upload(now)
        else:
            self.state, self.detail = "failed", f"{self.tries} uploads failed, last: {detail}"
