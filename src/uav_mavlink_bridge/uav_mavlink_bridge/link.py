"""The MAVLink link: a pymavlink transport, MAVLink 2 framing, sanity counters, heartbeats and
the heartbeat-timeout monitor. No ROS here.

pymavlink's ``mavutil`` opens the transport from a connection string (``udpout:HOST:PORT``,
``udpin:HOST:PORT``, ``tcp:HOST:PORT``, ``tcpin:HOST:PORT``, a serial device such as
``/dev/ttyACM0`` or ``/dev/ttyUSB0,57600``). Packing and parsing use one fixed dialect module
(``pymavlink.dialects.v20.ardupilotmega``, a superset of ``common``) of this link's own, so
nothing depends on mavutil's process-wide dialect switching.

Robustness: the parser runs with pymavlink's ``robust_parsing`` (bad CRC, bad prefix and bad
framing come back as ``BAD_DATA`` instead of raising), unknown message ids come back as
``MAVLink_unknown``; both are counted in ``LinkStats`` and never handed on. On a datagram
link a packet never spans two datagrams, so bytes left over at the end of one (a truncated
or garbage packet) are counted and dropped instead of swallowing the next datagram.
"""
from __future__ import annotations

import re
from dataclasses import asdict, dataclass
from typing import Optional

from pymavlink.dialects.v20 import ardupilotmega as mavlink

HEARTBEAT_PERIOD_S = 1.0   # [s] MAVLink heartbeats go out at 1 Hz
_HOST_PORT = r"([A-Za-z0-9_.\-]+):(\d{1,5})"
_NET_PREFIXES = ("udpout", "udpin", "udp", "tcp", "tcpin")


class ConnectionStringError(ValueError):
    """A connection string the bridge cannot open; the message says what to write."""


def parse_connection(text: str) -> tuple[str, str, Optional[int]]:
    """``(kind, address, port)`` of a pymavlink connection string: kind is one of udpout,
    udpin, udp, tcp, tcpin (address = host, port = int) or serial (address = the device with
    an optional ``,baud``; port None). ConnectionStringError names what is wrong."""
    text = text.strip()
    m = re.fullmatch(r"(\w+):" + _HOST_PORT, text)
    if m and m.group(1) in _NET_PREFIXES:
        port = int(m.group(3))
        if not 1 <= port <= 65535:
            raise ConnectionStringError(f"connection {text!r}: port {port} is outside 1..65535")
        return m.group(1), m.group(2), port
    if re.fullmatch(r"(/dev/\S+|COM\d+)(,\d+)?", text):
        return "serial", text, None
    raise ConnectionStringError(
        f"connection {text!r} is not a pymavlink connection string: write udpout:HOST:PORT, "
        "udpin:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or a serial device "
        "(/dev/ttyACM0 or /dev/ttyUSB0,57600)")


def open_transport(text: str, system_id: int, component_id: int):
    """Open the transport of connection string ``text`` with pymavlink's mavutil (serial needs
    pyserial). Returns an object with ``recv() -> bytes``, ``write(bytes)`` and ``close()``."""
    from pymavlink import mavutil

    kind, address, _ = parse_connection(text)
    try:
        if kind == "serial":
            device, _, baud = address.partition(",")
            return mavutil.mavlink_connection(device, baud=int(baud or 57600),
                                              source_system=system_id,
                                              source_component=component_id)
        return mavutil.mavlink_connection(text.strip(), source_system=system_id,
                                          source_component=component_id)
    except ImportError as e:
        raise ConnectionStringError(f"connection {text!r}: {e} (serial links need pyserial: "
                                    "pip install pyserial)") from None
    except OSError as e:
        raise ConnectionStringError(f"connection {text!r} could not be opened: {e}") from None


def is_datagram(text: str) -> bool:
    return parse_connection(text)[0] in ("udpout", "udpin", "udp")


@dataclass
class LinkStats:
    """Counters [packets] of one link (all only ever grow)."""

    sent: int = 0
    received: int = 0          # well-formed packets handed on
    bad_data: int = 0          # bad CRC, bad prefix, bad framing (pymavlink BAD_DATA)
    unknown_id: int = 0        # well-framed, message id not in the dialect
    truncated: int = 0         # datagrams that ended inside a packet
    foreign: int = 0           # from a system/component this bridge does not talk to
    unexpected: int = 0        # well-formed but not wanted now (an ack for nothing, ...)
    handler_errors: int = 0    # a packet whose fields made a handler fail (then ignored)
    send_errors: int = 0
    recv_errors: int = 0

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def malformed(self) -> int:
        return self.bad_data + self.unknown_id + self.truncated


class _Sink:
    """The ``file`` pymavlink's MAVLink.send writes to: the transport, errors counted."""

    def __init__(self, transport, stats: LinkStats):
        self.transport, self.stats = transport, stats

    def write(self, buf: bytes) -> None:
        try:
            self.transport.write(buf)
        except OSError:
            self.stats.send_errors += 1


class MavLink:
    """One MAVLink 2 link as (system_id, component_id): ``send(msg)``, ``poll()``.

    ``transport``: what ``open_transport`` returns (or any object with recv/write/close);
    ``datagram``: True for UDP (leftover bytes of a datagram are dropped, see the module)."""

    def __init__(self, transport, system_id: int, component_id: int, datagram: bool = True):
        self.transport = transport
        self.datagram = datagram
        self.stats = LinkStats()
        self.mav = mavlink.MAVLink(_Sink(transport, self.stats), srcSystem=system_id,
                                   srcComponent=component_id)
        self.mav.robust_parsing = True
        self.parser = self._new_parser()

    def _new_parser(self):
        p = mavlink.MAVLink(None, srcSystem=self.mav.srcSystem, srcComponent=self.mav.srcComponent)
        p.robust_parsing = True
        return p

    def send(self, msg) -> None:
        """Pack ``msg`` (a pymavlink message object) and write it."""
        self.mav.send(msg)
        self.stats.sent += 1

    def poll(self, max_reads: int = 500) -> list:
        """Every well-formed packet that has arrived (non-blocking)."""
        out = []
        for _ in range(max_reads):
            try:
                data = self.transport.recv()
            except OSError:
                self.stats.recv_errors += 1
                break
            if not data:
                break
            out.extend(self._parse(bytes(data) if not isinstance(data, str) else data.encode()))
        return out

    def _parse(self, data: bytes) -> list:
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:   # pymavlink raising on some framing is a bad packet, not a crash
            self.stats.bad_data += 1
            self.parser = self._new_parser()
            return []
        if self.datagram and self.parser.buf_len() > 0:
            self.stats.truncated += 1
            self.parser = self._new_parser()
        good = []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.stats.bad_data += 1
            elif isinstance(m, mavlink.MAVLink_unknown) or m.get_msgId() < 0:
                self.stats.unknown_id += 1
            else:
                self.stats.received += 1
                good.append(m)
        return good

    def close(self) -> None:
        try:
            self.transport.close()
        except OSError:
            pass


def gcs_heartbeat(link: MavLink):
    """A GCS heartbeat (MAV_TYPE_GCS, no autopilot, active)."""
    return link.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                     mavlink.MAV_STATE_ACTIVE)


def is_vehicle_heartbeat(msg) -> bool:
    """A heartbeat from an autopilot (not a GCS, gimbal, camera or companion computer)."""
    return (msg.get_type() == "HEARTBEAT" and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID
            and msg.type not in (mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_GIMBAL,
                                 mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_TYPE_CAMERA,
                                 mavlink.MAV_TYPE_ADSB))


class LinkMonitor:
    """Heartbeat timeout: ``state`` is 'waiting' (none heard yet), 'up' or 'lost'.
    ``heartbeat(now)`` returns 'up' on the first one and 'regained' after a loss;
    ``check(now)`` returns 'lost' once, when ``timeout_s`` [s] passed without one."""

    def __init__(self, timeout_s: float):
        if timeout_s <= 0:
            raise ValueError(f"heartbeat_timeout_s = {timeout_s} [s] must be > 0")
        self.timeout_s = timeout_s
        self.state = "waiting"
        self.last: Optional[float] = None   # [s] monotonic time of the last vehicle heartbeat
        self.losses = 0

    def heartbeat(self, now: float) -> Optional[str]:
        self.last = now
        previous, self.state = self.state, "up"
        return {"waiting": "up", "lost": "regained"}.get(previous)

    def check(self, now: float) -> Optional[str]:
        if self.state == "up" and now - self.last > self.timeout_s:
            self.state = "lost"
            self.losses += 1
            return "lost"
        return None
