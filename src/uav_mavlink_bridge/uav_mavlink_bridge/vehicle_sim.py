"""A MAVLink vehicle of the project's own on UDP (the stand-in for ArduPilot or PX4 SITL, which
cannot be installed here): ``VehicleSim(port, autopilot).start()``, or the console script
``vehicle_sim`` (``vehicle_cli``). pymavlink framing, the MAVLink protocols as both autopilots
speak them, the flight of ``vehicle_flight.Body`` (``model="multicopter"``, what the
console script flies) or the protocol tests' ideal point mass (``vehicle_model.PointMass``,
``model="ideal"``, the class default: no drag, no tilt limit, no GNSS error).

It listens (``udpin``) on ``port``, learns the GCS's address from its first datagram and:
* sends HEARTBEAT at 1 Hz (its custom mode and armed flag), GLOBAL_POSITION_INT (and, as PX4,
  LOCAL_POSITION_NED) at ``position_hz`` (SET_MESSAGE_INTERVAL changes it), GPS_GLOBAL_ORIGIN
  when asked (PX4); STATUSTEXT when a failsafe acts;
* answers COMMAND_LONG with COMMAND_ACK: DO_SET_MODE, ARM, NAV_TAKEOFF, MISSION_START,
  SET_MESSAGE_INTERVAL, REQUEST_MESSAGE; PX4 refuses OFFBOARD (TEMPORARILY_REJECTED) unless
  setpoints came in the last 0.5 s;
* flies toward the latest position target (ArduPilot GUIDED: SET_POSITION_TARGET_GLOBAL_INT,
  PX4 OFFBOARD: SET_POSITION_TARGET_LOCAL_NED) or the mission's items, at most ``speed_mps``
  and ``accel_mps2`` (``vehicle_flight.Body``: the firmware's cascaded controller, its limits
  and gains read from the parameter table, ``vehicle_model.flight_limits``, again after every
  PARAM_SET); hold modes hold the point where they began; LAND descends and disarms; RTL flies
  home and lands; ``wind`` (north, east) [m/s] with ``gust`` [m/s] pushes it, it holds against
  at most ``air_max`` [m/s]; ``gps_noise`` [m] is its GNSS error (it flies and reports its
  estimate); ``displace()`` moves it (a pilot taking over);
* sends its wind estimate at 1 Hz (ArduPilot WIND, PX4 WIND_COV);
* serves the mission protocol both ways (re-requests after ``item_timeout_s``; as ArduPilot
  it keeps its home at seq 0) and the parameter protocol (PARAM_REQUEST_READ by name or index,
  PARAM_REQUEST_LIST, PARAM_SET answered by PARAM_VALUE; PX4 encodes integers bytewise);
* acts on link loss as the firmware would (``vehicle_model.Failsafes``): ArduPilot's GCS
  failsafe (FS_GCS_ENABLE / FS_GCS_TIMEOUT / FS_OPTIONS), PX4's data link loss (NAV_DLL_ACT /
  COM_DL_LOSS_T) and offboard loss (COM_OF_LOSS_T / COM_OBL_RC_ACT);
* drops each datagram in and out with probability ``drop``; ``cut_in`` / ``cut_out`` cut the
  link one way (what arrives while ``cut_in`` is recorded in ``cut_arrivals``, not handled);
  ``ack_drops[command] = n`` withholds the next n acks of a command; ``send_garbage()``.
Everything it receives is recorded (``rx_log``, ``setpoints``, ``commands``, ``modes``,
``param_sets``) with ``clock()`` stamps; ``readonly`` names parameters a PARAM_SET
leaves unchanged (the PARAM_VALUE answer then carries the old value).

Two ways to run it: ``start()``, a thread of its own on ``time.monotonic()`` (what the console
script and the ROS tests do), or lock-step in simulated time, no thread: ``advance(now)``
reads what has arrived, flies the model from the last ``advance`` to ``now`` and sends what is
due, every stamp being ``now`` (a test drives it and the bridge core tick by tick, so that a
loaded machine changes nothing: ``tests/mavlink_harness.py``).
"""
from __future__ import annotations

import math
import random
import select
import socket
import threading
import time
from collections import deque

from pymavlink.dialects.v20 import ardupilotmega as M

from . import mav_params as mp
from .vehicle_model import (COPTER, DRIFTING, PX4, Body, Failsafes, PointMass, default_params,
                            flight_limits, sphere_destination, sphere_offset)
from .vehicle_packets import PacketHandlers

AIR_MODES = ("GUIDED", "AUTO", "OFFBOARD", "MISSION")
MODELS = ("ideal", "multicopter")   # the protocol tests' point mass; the firmware-like flight
TOUCHDOWN_M = -1.0     # [m] a landing aims below the ground (its height estimate may be off)


class VehicleSim(PacketHandlers):
    def __init__(self, port: int, autopilot: str = "ardupilot", sysid: int = 1,
                 home=(47.397742, 8.545594), local_origin=None, speed_mps: float = 5.0,
                 accel_mps2: float = 2.5, gain: float = 1.0, drop: float = 0.0, seed: int = 0,
                 position_hz: float = 10.0, item_timeout_s: float = 0.25, wind=(0.0, 0.0),
                 params: dict | None = None, host: str = "127.0.0.1", gust: float = 0.0,
                 gps_noise: float = 0.0, air_max: float = 13.0, model: str = "ideal"):
        if autopilot not in ("ardupilot", "px4"):
            raise ValueError(f"autopilot {autopilot!r} must be ardupilot or px4")
        self.autopilot, self.sysid, self.home = autopilot, sysid, tuple(home)
        self.origin = tuple(local_origin or home)   # PX4's EKF origin (GPS_GLOBAL_ORIGIN)
        self.drop, self.rng = drop, random.Random(seed)
        self.position_hz, self.item_timeout_s = position_hz, item_timeout_s
        self.params = default_params(autopilot)
        if model not in MODELS:
            raise ValueError(f"model {model!r} must be one of {', '.join(MODELS)}")
        self.model = model
        self.body = (Body(wind=tuple(wind), gust=gust, gps_noise=gps_noise, air_max=air_max,
                          seed=seed + 1000) if model == "multicopter"
                     else PointMass(wind=tuple(wind)))
        ardu = autopilot == "ardupilot"
        flight = ([("WPNAV_SPEED", speed_mps * 100.0), ("WPNAV_ACCEL", accel_mps2 * 100.0),
                   ("PSC_POSXY_P", gain)] if ardu else
                  [("MPC_XY_CRUISE", speed_mps), ("MPC_ACC_HOR", accel_mps2), ("MPC_XY_P", gain)])
        for name, value in (*flight, *(params or {}).items()):
            self.set_param(name, value)
        self.failsafes = Failsafes(autopilot, self.params)
        self.mav = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.parser.robust_parsing = True
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.port = self.sock.getsockname()[1]
        self.gcs = None
        self.heartbeats = True
        self.cut_in = self.cut_out = False
        self.cut_arrivals: list[tuple[float, str]] = []
        self.hb_out_t = None                                    # [s] the last heartbeat sent
        self.ack_drops: dict[int, int] = {}                     # command id -> acks to withhold
        self.lock = threading.Lock()
        self.armed = False
        self.mode = "STABILIZE" if autopilot == "ardupilot" else "POSCTL"
        self.mission, self.rx = [], None                        # stored items; upload state
        self.mission_index = None
        self.rtl_stage = None
        self.last_sp = -1e9
        self.sp_goal = None                                     # the latest OFFBOARD target (n, e, up)
        self.setpoints, self.commands, self.modes, self.heartbeats_in = [], [], [], []
        self.param_sets: list[tuple[float, str, object]] = []
        self.readonly: set[str] = set()                         # PARAM_SET leaves these alone
        self.rx_log: deque = deque(maxlen=50000)                # (t, type) of what was handled
        self.track: list[tuple[float, float, float, float]] = []   # (t, lat, lon, alt) reports
        self.mission_uploads, self.acks_resent, self.requests_sent = 0, 0, 0
        self.dropped_in = self.dropped_out = self.garbage_sent = self.received = 0
        self.clock = time.monotonic                            # what stamps everything
        self.datagrams_in = self.datagrams_out = 0             # read from / written to the socket
        self.t_hb = self.t_pos = 0.0                           # [s] the last heartbeat, position
        self.t_fly = None                                      # [s] the model flown up to
        self.stop_flag = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True, name=f"vehicle{port}")

    # ------------------------------------------------------------ properties
    @property
    def pos(self) -> list:
        """[lat, lon] [deg], altitude [m above home]."""
        n, e, up = self.body.pos
        return [*sphere_destination(self.home, n, e), up]

    @property
    def speed(self) -> float:
        return self.body.speed

    @speed.setter
    def speed(self, mps: float) -> None:
        if self.autopilot == "ardupilot":
            self.set_param("WPNAV_SPEED", float(mps) * 100.0)
        else:
            self.set_param("MPC_XY_CRUISE", float(mps))

    @property
    def wind(self):
        return self.body.wind

    @wind.setter
    def wind(self, ne) -> None:
        self.body.wind = tuple(float(v) for v in ne)

    def local(self, lat: float, lon: float, up: float) -> tuple:
        """(north, east, up) [m] from home of a geodetic point."""
        return (*sphere_offset(self.home, lat, lon), up)

    def displace(self, north_m: float, east_m: float) -> None:
        """Move the vehicle by (north, east) [m] at once (a gust, a pilot taking over); it
        holds the new place (its target is dropped)."""
        with self.lock:
            self.body.pos[0] += north_m
            self.body.pos[1] += east_m
            if self.body.goal is not None:
                self.body.hold_goal()

    def set_param(self, name: str, value) -> None:
        entry = self.params.get(name)
        if entry is None:
            self.params[name] = [value, mp.REAL32 if isinstance(value, float) else mp.INT32]
        else:
            entry[0] = float(value) if entry[1] == mp.REAL32 else int(value)
        body = getattr(self, "body", None)
        if body is not None:
            try:
                limits = flight_limits(self.autopilot, self.params)
            except KeyError:
                return
            for k, v in limits.items():
                if k in ("speed", "accel", "pos_p") or self.model == "multicopter":
                    setattr(body, k, v)

    # ---------------------------------------------------------------- plumbing
    def start(self) -> "VehicleSim":
        self.thread.start()
        return self

    def stop(self) -> None:
        self.stop_flag.set()
        if self.thread.is_alive():
            self.thread.join(timeout=2)
        self.sock.close()

    def _out(self, msg) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        if self.gcs is None or self.cut_out:
            return
        if self.drop and self.rng.random() < self.drop:
            self.dropped_out += 1
            return
        self.sock.sendto(buf, self.gcs)
        self.datagrams_out += 1

    def custom_mode(self) -> int:
        if self.autopilot == "ardupilot":
            return COPTER[self.mode]
        main, sub = PX4[self.mode]
        return (main << 16) | (sub << 24)

    def _set_mode(self, mode: str, now: float | None = None) -> None:
        if mode in ("TERMINATE", "DISARM"):
            self.armed = False
            self.body.pos[2] = 0.0 if mode == "TERMINATE" else self.body.pos[2]
            mode = "LAND" if self.autopilot == "ardupilot" else "HOLD"
        if mode != self.mode:
            self.mode = mode
            self.modes.append((self.clock() if now is None else now, mode))
        b = self.body
        b.climb, b.descend = 0.0, mode == "LAND"
        self.rtl_stage = None
        if mode in DRIFTING:
            b.goal = None
        elif mode == "LAND":
            b.goal = [*b.estimate[:2], TOUCHDOWN_M]     # down until it touches
            b.climb = self._land_speed()
        elif mode == "RTL":
            self.rtl_stage = "return"
            b.goal = [0.0, 0.0, max(b.pos[2], self._rtl_alt())]
        elif mode == "OFFBOARD":
            b.goal = list(self.sp_goal) if self.sp_goal else list(b.estimate)
        elif mode not in ("AUTO", "MISSION"):
            b.hold_goal()                        # hold modes, GUIDED: hold where it is

    def _land_speed(self) -> float:
        if self.autopilot == "ardupilot":
            return float(self.params["LAND_SPEED"][0]) / 100.0
        return float(self.params["MPC_LAND_SPEED"][0])

    def _rtl_alt(self) -> float:
        if self.autopilot == "ardupilot":
            return float(self.params["RTL_ALT"][0]) / 100.0
        return float(self.params["RTL_RETURN_ALT"][0])

    def _run(self) -> None:
        while not self.stop_flag.is_set():
            try:
                r, _, _ = select.select([self.sock], [], [], 0.005)
            except (OSError, ValueError):
                return
            if r:
                self._receive()
            self._cycle(time.monotonic())

    def advance(self, now: float, expect: int | None = None, wait_s: float = 2.0) -> None:
        """Lock-step (no thread): handle every datagram that has arrived, at least ``expect``
        of them in all (waiting up to ``wait_s`` of wall time for the ones on their way, so
        nothing the peer sent before this step is left for the next), then fly the model up
        to ``now`` [s, simulated] and send what is due; every stamp is ``now``."""
        self.clock = lambda: now
        deadline = time.monotonic() + wait_s
        while True:
            short = expect is not None and self.datagrams_in < expect
            wait = max(0.0, deadline - time.monotonic()) if short else 0.0
            r, _, _ = select.select([self.sock], [], [], wait)
            if not r:
                break
            self._receive()
        self._cycle(now)

    def _receive(self) -> None:
        try:
            data, addr = self.sock.recvfrom(65535)
        except OSError:
            return
        self.datagrams_in += 1
        self._datagram(data, addr)

    def _cycle(self, now: float) -> None:
        with self.lock:
            self._fly(0.0 if self.t_fly is None else now - self.t_fly, now)
            self.t_fly = now
            if self.heartbeats and now - self.t_hb >= 1.0:
                self.t_hb = now
                if self.gcs is not None and not self.cut_out:
                    self.hb_out_t = now
                self._send_wind(now)
                armed = M.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
                self._out(self.mav.heartbeat_encode(
                    M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA if self.autopilot ==
                    "ardupilot" else M.MAV_AUTOPILOT_PX4,
                    M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | armed, self.custom_mode(),
                    M.MAV_STATE_ACTIVE))
            if self.position_hz > 0 and now - self.t_pos >= 1.0 / self.position_hz:
                self.t_pos = now
                self._send_position(now)
            if self.rx is not None and now >= self.rx["deadline"]:
                self._rx_timeout(now)

    def _datagram(self, data: bytes, addr) -> None:
        self.gcs = self.gcs or addr
        if self.cut_in:
            msgs = self.parser.parse_buffer(data) or []
            now = self.clock()
            self.cut_arrivals += [(now, m.get_type()) for m in msgs]
            return
        if self.drop and self.rng.random() < self.drop:
            self.dropped_in += 1
            return
        for m in self.parser.parse_buffer(data) or []:
            if m.get_type() != "BAD_DATA":
                self.received += 1
                self.rx_log.append((self.clock(), m.get_type()))
                with self.lock:
                    self._handle(m)

    # ------------------------------------------------------------------ flight
    def _fly(self, dt: float, now: float) -> None:
        act = self.failsafes.check(now, self.mode, self.armed, self.last_sp)
        if act is not None:
            self._set_mode(act, now)
            self._out(self.mav.statustext_encode(M.MAV_SEVERITY_CRITICAL,
                                                 f"Failsafe: {self.failsafes.events[-1][1]}, "
                                                 f"{act}".encode()[:50]))
        if self.mode in ("AUTO", "MISSION") and self.mission_index is not None:
            self._mission_goal()
        b = self.body
        if self.mode == "RTL" and self.rtl_stage == "return" and b.goal is not None:
            if math.hypot(*b.estimate[:2]) < 0.3:
                self.rtl_stage, b.goal, b.climb = "land", [0.0, 0.0, TOUCHDOWN_M], self._land_speed()
                b.descend = True
        airborne = self.armed and (b.pos[2] > 0.0 or (b.goal is not None and b.goal[2] > 0.0))
        b.step(dt, airborne)
        if self.armed and self.mode == "LAND" or self.rtl_stage == "land":
            if b.pos[2] <= 0.02:
                b.pos[2] = 0.0
                self.armed = False               # landed: the autopilot disarms

    def _mission_goal(self) -> None:
        while self.mission_index < len(self.mission):
            it = self.mission[self.mission_index]
            if it.seq == 0 and self.autopilot == "ardupilot":
                self.mission_index += 1
                continue
            if it.command == M.MAV_CMD_NAV_TAKEOFF:
                goal = [*self.body.estimate[:2], it.z]
            else:
                goal = list(self.local(it.x * 1e-7, it.y * 1e-7, it.z))
            self.body.goal = goal
            accept = max(0.05, float(it.param2 or 0.0)) if it.command == M.MAV_CMD_NAV_WAYPOINT else 0.05
            d = math.dist(self.body.estimate, goal)
            if d > accept:
                return
            self.mission_index += 1
        self.mission_index = None

    def _send_wind(self, now: float) -> None:
        """The vehicle's wind estimate (the air it is in): WIND (the direction it comes from)
        as ArduPilot, WIND_COV (the velocity of the air, NED) as PX4."""
        wn, we = self.body.air()
        if self.autopilot == "ardupilot":
            frm = math.degrees(math.atan2(-we, -wn)) % 360.0
            self._out(self.mav.wind_encode(frm, math.hypot(wn, we), 0.0))
        else:
            self._out(self.mav.wind_cov_encode(int(now * 1e6), wn, we, 0.0, 0.5,
                                               0.5, self.body.pos[2], 1.0, 1.0))

    def _send_position(self, now: float) -> None:
        n, e, alt = self.body.report()
        lat, lon = sphere_destination(self.home, n, e)
        vn, ve, vu = self.body.ground_vel()
        ms = int(now * 1e3) & 0xFFFFFFFF
        hdg = int(math.degrees(math.atan2(ve, vn)) % 360 * 100) if math.hypot(vn, ve) > 0.1 else 65535
        self.track.append((now, lat, lon, alt))
        self._out(self.mav.global_position_int_encode(
            ms, int(round(lat * 1e7)), int(round(lon * 1e7)), int((488.0 + alt) * 1e3),
            int(alt * 1e3), int(vn * 100), int(ve * 100), int(-vu * 100), hdg))
        if self.autopilot == "px4":
            n, e = sphere_offset(self.origin, lat, lon)
            self._out(self.mav.local_position_ned_encode(ms, n, e, -alt, vn, ve, -vu))
