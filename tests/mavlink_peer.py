"""A test autopilot on UDP 127.0.0.1, written with pymavlink to the MAVLink protocols (the
stand-in for ArduPilot or PX4 SITL, which cannot be installed here). Test helper, not a test.

It listens (``udpin``) on ``port``, learns the bridge's address from its first datagram and:
* sends HEARTBEAT at 1 Hz (``heartbeats = False`` stops them: a link loss), its custom mode
  and armed flag in it; GLOBAL_POSITION_INT (and, as PX4, LOCAL_POSITION_NED) at
  ``position_hz``; GPS_GLOBAL_ORIGIN when asked (PX4);
* answers COMMAND_LONG with COMMAND_ACK: DO_SET_MODE, ARM, NAV_TAKEOFF, MISSION_START,
  SET_MESSAGE_INTERVAL, REQUEST_MESSAGE; PX4 refuses OFFBOARD (TEMPORARILY_REJECTED) unless
  setpoints came in the last 0.5 s, and drops to HOLD when they stop for 1 s;
* flies (armed, in GUIDED/AUTO or OFFBOARD/MISSION) toward the latest position target, or
  the mission's items, at ``speed_mps``; a hold mode stops it where it is;
* serves the mission protocol both ways (MISSION_COUNT / MISSION_REQUEST_INT /
  MISSION_ITEM_INT / MISSION_ACK, re-requests after ``item_timeout_s``); as ArduPilot it keeps
  its home at seq 0;
* drops every datagram in and out with probability ``drop``; ``ack_drops[command] = n``
  withholds the next n acks of a command; ``send_garbage()`` sends malformed datagrams of
  every kind.
Everything it receives is recorded (``setpoints``, ``commands``, ``modes``, ``mission``) with
``time.monotonic()`` stamps. Geodesy here is its own (great-circle formulas on PX4's sphere).
"""
from __future__ import annotations

import math
import random
import select
import socket
import threading
import time

from pymavlink.dialects.v20 import ardupilotmega as M

R_PX4 = 6371000.0
COPTER = {"GUIDED": 4, "AUTO": 3, "LOITER": 5, "BRAKE": 17, "STABILIZE": 0}
PX4 = {"OFFBOARD": (6, 0), "HOLD": (4, 3), "MISSION": (4, 4), "POSCTL": (3, 0)}


def sphere_destination(origin, north, east):
    """(lat, lon) [deg] at (north, east) [m] of ``origin`` on PX4's sphere (great circle)."""
    lat1, lon1 = map(math.radians, origin)
    c, az = math.hypot(north, east) / R_PX4, math.atan2(east, north)
    lat2 = math.asin(math.sin(lat1) * math.cos(c) + math.cos(lat1) * math.sin(c) * math.cos(az))
    lon2 = lon1 + math.atan2(math.sin(az) * math.sin(c) * math.cos(lat1),
                             math.cos(c) - math.sin(lat1) * math.sin(lat2))
    return math.degrees(lat2), math.degrees(lon2)


def sphere_offset(origin, lat, lon):
    """(north, east) [m] of (lat, lon) from ``origin`` on PX4's sphere (distance, bearing)."""
    p1, p2 = math.radians(origin[0]), math.radians(lat)
    dl = math.radians(lon - origin[1])
    a = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    c = 2 * math.atan2(math.sqrt(a), math.sqrt(1 - a))
    az = math.atan2(math.sin(dl) * math.cos(p2),
                    math.cos(p1) * math.sin(p2) - math.sin(p1) * math.cos(p2) * math.cos(dl))
    return R_PX4 * c * math.cos(az), R_PX4 * c * math.sin(az)


class AutopilotPeer:
    def __init__(self, port: int, autopilot: str = "ardupilot", sysid: int = 1,
                 home=(47.397742, 8.545594), local_origin=None, speed_mps: float = 40.0,
                 drop: float = 0.0, seed: int = 0, position_hz: float = 20.0,
                 item_timeout_s: float = 0.25):
        self.autopilot, self.sysid, self.home = autopilot, sysid, tuple(home)
        self.origin = tuple(local_origin or home)   # PX4's EKF origin (GPS_GLOBAL_ORIGIN)
        self.speed, self.drop, self.rng = speed_mps, drop, random.Random(seed)
        self.position_hz, self.item_timeout_s = position_hz, item_timeout_s
        self.mav = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser.robust_parsing = True
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.port = self.sock.getsockname()[1]
        self.gcs = None
        self.heartbeats = True
        self.hb_out_t = None                                    # [s] the last heartbeat sent
        self.ack_drops: dict[int, int] = {}                     # command id -> acks to withhold
        self.lock = threading.Lock()
        self.pos = [self.home[0], self.home[1], 0.0]          # lat, lon [deg], rel alt [m]
        self.goal = None                                        # (lat, lon, alt)
        self.armed = False
        self.mode = "STABILIZE" if autopilot == "ardupilot" else "POSCTL"
        self.mission, self.rx = [], None                        # stored items; upload state
        self.mission_index = None
        self.last_sp = -1e9
        self.setpoints, self.commands, self.modes, self.heartbeats_in = [], [], [], []
        self.mission_uploads, self.acks_resent, self.requests_sent = 0, 0, 0
        self.dropped_in = self.dropped_out = self.garbage_sent = self.received = 0
        self.stop_flag = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True, name=f"peer{port}")

    # ---------------------------------------------------------------- plumbing
    def start(self) -> "AutopilotPeer":
        self.thread.start()
        return self

    def stop(self) -> None:
        self.stop_flag.set()
        self.thread.join(timeout=2)
        self.sock.close()

    def _out(self, msg) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        if self.gcs is None:
            return
        if self.drop and self.rng.random() < self.drop:
            self.dropped_out += 1
            return
        self.sock.sendto(buf, self.gcs)

    def custom_mode(self) -> int:
        if self.autopilot == "ardupilot":
            return COPTER[self.mode]
        main, sub = PX4[self.mode]
        return (main << 16) | (sub << 24)

    def _set_mode(self, mode: str) -> None:
        if mode != self.mode:
            self.mode = mode
            self.modes.append((time.monotonic(), mode))
        if mode in ("BRAKE", "LOITER", "HOLD"):
            self.goal = None

    def _run(self) -> None:
        t_hb = t_pos = 0.0
        last = time.monotonic()
        while not self.stop_flag.is_set():
            r, _, _ = select.select([self.sock], [], [], 0.005)
            if r:
                try:
                    data, addr = self.sock.recvfrom(65535)
                except OSError:
                    continue
                self.gcs = self.gcs or addr
                if self.drop and self.rng.random() < self.drop:
                    self.dropped_in += 1
                else:
                    for m in self.parser.parse_buffer(data) or []:
                        if m.get_type() != "BAD_DATA":
                            self.received += 1
                            with self.lock:
                                self._handle(m)
            now = time.monotonic()
            with self.lock:
                self._fly(now - last, now)
                last = now
                if self.heartbeats and now - t_hb >= 1.0:
                    t_hb = now
                    if self.gcs is not None:
                        self.hb_out_t = now
                    armed = M.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
                    self._out(self.mav.heartbeat_encode(
                        M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA if self.autopilot ==
                        "ardupilot" else M.MAV_AUTOPILOT_PX4,
                        M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | armed, self.custom_mode(),
                        M.MAV_STATE_ACTIVE))
                if self.position_hz > 0 and now - t_pos >= 1.0 / self.position_hz:
                    t_pos = now
                    self._send_position(now)
                if self.rx is not None and now >= self.rx["deadline"]:
                    self._rx_timeout(now)

    # ------------------------------------------------------------------ flight
    def _fly(self, dt: float, now: float) -> None:
        if self.autopilot == "px4" and self.mode == "OFFBOARD" and now - self.last_sp > 1.0:
            self._set_mode("HOLD")                 # PX4's offboard loss failsafe
        flying = self.armed and self.mode in ("GUIDED", "AUTO", "OFFBOARD", "MISSION")
        if self.mode in ("AUTO", "MISSION") and self.mission_index is not None:
            self._mission_goal()
        if not flying or self.goal is None:
            return
        lat, lon, alt = self.pos
        glat, glon, galt = self.goal
        n, e = sphere_offset((lat, lon), glat, glon)
        d = math.sqrt(n * n + e * e + (galt - alt) ** 2)
        step = self.speed * dt
        if d <= step:
            self.pos = [glat, glon, galt]
        else:
            f = step / d
            self.pos = [*sphere_destination((lat, lon), n * f, e * f), alt + (galt - alt) * f]

    def _mission_goal(self) -> None:
        while self.mission_index < len(self.mission):
            it = self.mission[self.mission_index]
            if it.seq == 0 and self.autopilot == "ardupilot":
                self.mission_index += 1
                continue
            lat, lon = (self.pos[0], self.pos[1]) if it.command == M.MAV_CMD_NAV_TAKEOFF else (
                it.x * 1e-7, it.y * 1e-7)
            self.goal = (lat, lon, it.z)
            n, e = sphere_offset((self.pos[0], self.pos[1]), lat, lon)
            if math.hypot(n, e) > 0.05 or abs(self.pos[2] - it.z) > 0.05:
                return
            self.mission_index += 1
        self.mission_index = None

    def _send_position(self, now: float) -> None:
        lat, lon, alt = self.pos
        ms = int(now * 1e3) & 0xFFFFFFFF
        self._out(self.mav.global_position_int_encode(ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                      int((488.0 + alt) * 1e3), int(alt * 1e3), 0, 0, 0, 65535))
        if self.autopilot == "px4":
            n, e = sphere_offset(self.origin, lat, lon)
            self._out(self.mav.local_position_ned_encode(ms, n, e, -alt, 0, 0, 0))

    # ---------------------------------------------------------------- packets
    def _handle(self, m) -> None:
        kind, now = m.get_type(), time.monotonic()
        if kind == "HEARTBEAT":
            self.heartbeats_in.append(now)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self.setpoints.append({"t": now, "kind": kind, "lat": m.lat_int * 1e-7,
                                   "lon": m.lon_int * 1e-7, "alt": m.alt, "mode": self.mode,
                                   "frame": m.coordinate_frame, "type_mask": m.type_mask})
            if self.autopilot == "ardupilot" and self.mode == "GUIDED":
                self.goal = (m.lat_int * 1e-7, m.lon_int * 1e-7, m.alt)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            lat, lon = sphere_destination(self.origin, m.x, m.y)
            self.setpoints.append({"t": now, "kind": kind, "lat": lat, "lon": lon, "alt": -m.z,
                                   "mode": self.mode, "frame": m.coordinate_frame,
                                   "type_mask": m.type_mask, "ned": (m.x, m.y, m.z)})
            self.last_sp = now
            if self.mode == "OFFBOARD":
                self.goal = (lat, lon, -m.z)
        elif kind == "COMMAND_LONG":
            self._command(m, now)
        elif kind == "MISSION_COUNT":
            self.rx = {"count": m.count, "items": [], "retries": 0, "deadline": 0.0}
            if m.count == 0:
                self._finish_upload()
            else:
                self._request(now)
        elif kind == "MISSION_ITEM_INT":
            self._item(m, now)
        elif kind == "MISSION_REQUEST_LIST":
            self._out(self.mav.mission_count_encode(m.get_srcSystem(), m.get_srcComponent(),
                                                    len(self.mission), 0))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and m.seq < len(self.mission):
            it = self.mission[m.seq]
            self._out(self.mav.mission_item_int_encode(
                m.get_srcSystem(), m.get_srcComponent(), it.seq, it.frame, it.command, 0,
                it.autocontinue, it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, 0))

    def _ack(self, m, result: int) -> None:
        if self.ack_drops.get(m.command, 0) > 0:
            self.ack_drops[m.command] -= 1
            return
        self._out(self.mav.command_ack_encode(m.command, result, 0, 0, m.get_srcSystem(),
                                              m.get_srcComponent()))

    def _command(self, m, now: float) -> None:
        c, ok, result = m.command, M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_ACCEPTED
        if c == M.MAV_CMD_DO_SET_MODE:
            if self.autopilot == "ardupilot":
                names = {v: k for k, v in COPTER.items()}
                mode = names.get(int(m.param2))
            else:
                names = {v: k for k, v in PX4.items()}
                mode = names.get((int(m.param2), int(m.param3)))
            if mode is None:
                result = M.MAV_RESULT_UNSUPPORTED
            elif mode == "OFFBOARD" and now - self.last_sp > 0.5:
                result = M.MAV_RESULT_TEMPORARILY_REJECTED
            else:
                self._set_mode(mode)
                if mode in ("AUTO", "MISSION"):
                    self.mission_index = 0 if self.autopilot == "px4" else None
        elif c == M.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = m.param1 == 1
        elif c == M.MAV_CMD_NAV_TAKEOFF:
            if not (self.armed and self.mode == "GUIDED"):
                result = M.MAV_RESULT_FAILED
            else:
                self.goal = (self.pos[0], self.pos[1], m.param7)
        elif c == M.MAV_CMD_MISSION_START:
            if not (self.armed and self.mode == "AUTO"):
                result = M.MAV_RESULT_DENIED
            else:
                self.mission_index = 0
        elif c == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.position_hz = 1e6 / m.param2 if m.param2 > 0 else self.position_hz
        elif c == M.MAV_CMD_REQUEST_MESSAGE and int(m.param1) == M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
            self._ack(m, result)
            self._out(self.mav.gps_global_origin_encode(int(round(self.origin[0] * 1e7)),
                                                        int(round(self.origin[1] * 1e7)), 488000,
                                                        int(now * 1e6)))
            ok = None
        else:
            result = M.MAV_RESULT_UNSUPPORTED
        self.commands.append({"t": now, "command": c, "params": (m.param1, m.param2, m.param3,
                              m.param7), "confirmation": m.confirmation, "result": result,
                              "mode": self.mode})
        if ok is not None:
            self._ack(m, result)

    # ------------------------------------------------------- mission (receiving)
    def _request(self, now: float) -> None:
        self.rx["deadline"] = now + self.item_timeout_s
        self.requests_sent += 1
        self._out(self.mav.mission_request_int_encode(255, 190, len(self.rx["items"]), 0))

    def _item(self, m, now: float) -> None:
        rx = self.rx
        if rx is None:
            if self.mission and m.seq == len(self.mission) - 1:   # our final ack was lost
                self.acks_resent += 1
                self._out(self.mav.mission_ack_encode(255, 190, M.MAV_MISSION_ACCEPTED, 0))
            return
        if m.seq == len(rx["items"]):
            rx["items"].append(m)
            rx["retries"] = 0
            if len(rx["items"]) == rx["count"]:
                self._finish_upload()
                return
        self._request(now)

    def _finish_upload(self) -> None:
        items = self.rx["items"]
        if self.autopilot == "ardupilot" and items:   # ArduPilot keeps its home at seq 0
            h = items[0]
            h.x, h.y, h.z = int(round(self.home[0] * 1e7)), int(round(self.home[1] * 1e7)), 0.0
        self.mission, self.rx = items, None
        self.mission_uploads += 1
        self._out(self.mav.mission_ack_encode(255, 190, M.MAV_MISSION_ACCEPTED, 0))

    def _rx_timeout(self, now: float) -> None:
        self.rx["retries"] += 1
        if self.rx["retries"] > 20:
            self.rx = None
            self._out(self.mav.mission_ack_encode(255, 190, M.MAV_MISSION_OPERATION_CANCELLED, 0))
        else:
            self._request(now)

    # -------------------------------------------------------------- garbage
    def send_garbage(self) -> int:
        """One datagram of each kind of trouble; returns how many were sent."""
        hb = self.mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0)
        good = bytearray(hb.pack(self.mav))
        bad_crc = bytearray(good)
        bad_crc[-1] ^= 0x5A
        unknown = bytearray(good)
        unknown[7:10] = b"\xee\xee\x00"                      # message id 61166: not in any dialect
        foreign = M.MAVLink(None, srcSystem=77, srcComponent=1)
        pos = self.mav.global_position_int_encode(0, 2**31 - 1, -2**31, 0, 0, 0, 0, 0, 0)
        grams = [bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(1, 300))),
                 bytes(bad_crc), bytes(unknown), bytes(good[: len(good) // 2]),
                 hb.pack(foreign), pos.pack(self.mav),
                 self.mav.mission_request_int_encode(255, 190, 7, 0).pack(self.mav),
                 self.mav.command_ack_encode(M.MAV_CMD_DO_SET_MODE, 0, 0, 0, 255, 190).pack(self.mav),
                 b"\xfd" + bytes(self.rng.randrange(256) for _ in range(40))]
        if self.gcs is None:
            return 0
        for g in grams:
            self.sock.sendto(g, self.gcs)
        self.garbage_sent += len(grams)
        return len(grams)
