"""The bridge's logic for one UAV, without ROS: grid cells in, MAVLink out, vehicle state back.

Driven by two calls: ``on_state(SwarmView, now)`` for every ``/swarm/state`` and ``tick(now)``
(``now``: monotonic seconds) some 50 times a second, which reads the link, sends heartbeats
(1 Hz), watches the vehicle's heartbeat, drives commands, mission transfers and the setpoint
stream. Read back: ``position`` (grid cells + altitude), ``arrived``, ``arrived_step``,
``link_lost``, ``phase``, ``stats()``; ``events`` (drained by the caller) says what happened
once: link_lost, link_regained, hold, flying, mission_uploaded, refused, error.

Link loss: once no vehicle heartbeat came for ``heartbeat_timeout_s`` nothing more goes out
(no heartbeat, no command, no setpoint): the vehicle's own failsafe, read and checked at
connect (``failsafe.FailsafeCheck``), acts on the silence; if the link comes back, the
bridge's own hold (BRAKE / AUTO LOITER) is the second line.

Phases: connecting -> checking (the failsafe parameters) -> ready -> (guided) setup -> [climbing] -> flying, PX4 first streaming;
(mission) uploading -> verifying -> starting -> flying, or uploaded when ``arm`` is false;
any -> holding (link lost, or the UAV failed in the simulator) and error (a required command
or the mission failed, or the failsafe check refused the vehicle); both are final.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Callable, Optional

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .arrival import ArrivalWindow, HoldWatch
from .commands import CommandQueue, mode_name
from .config import BridgeConfig
from .flow import WIND_KEPT, FlightPhases
from .geo import GridFrame
from .link import HEARTBEAT_PERIOD_S, LinkMonitor, MavLink, gcs_heartbeat, is_vehicle_heartbeat
from .mission import MissionFlow
from .setpoints import SetpointBuilder

AUTOPILOT_IDS = {"ardupilot": mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": mavlink.MAV_AUTOPILOT_PX4}
ACTIVE = ("streaming", "setup", "climbing", "flying")
TRANSFER_PACKETS = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_COUNT",
                    "MISSION_ITEM_INT")


@dataclass(frozen=True)
class SwarmView:
    """What the bridge needs of one /swarm/state: grid size [cells], the step, whether the
    mission is over, and this UAV's cell, liveness and path (None/empty: not flying yet)."""

    step: int
    width: int
    height: int
    done: bool
    cell: Optional[tuple[int, int]]
    alive: bool = True
    path: tuple = ()


@dataclass
class VehiclePosition:
    """The vehicle's reported position: grid point (fx, fy) [cells], altitude [m above home or
    the EKF origin], when it came [s, monotonic]."""

    fx: float
    fy: float
    alt_m: float
    t: float


@dataclass
class Counters:
    setpoints_sent: int = 0
    cells_queued: int = 0
    mission_uploads: int = 0
    ignored: int = 0          # well-formed packets of kinds the bridge does not use


class BridgeCore(FlightPhases):
    def __init__(self, cfg: BridgeConfig, link: MavLink,
                 log: Optional[Callable[[str, str], None]] = None):
        self.cfg = cfg.validate()
        self.link = link
        self.log = log or (lambda level, text: None)
        self.frame = GridFrame(cfg.origin_lat, cfg.origin_lon, cfg.cell_size_m, cfg.heading_deg)
        self.sp = SetpointBuilder(self.frame, cfg.autopilot, cfg.altitude_m, cfg.geofence_margin_m)
        self.monitor = LinkMonitor(cfg.heartbeat_timeout_s)
        self.target_sys: Optional[int] = cfg.target_system or None
        self.target_comp = cfg.target_component
        self.commands: Optional[CommandQueue] = None
        self.phase = "connecting"
        self.events: list[tuple[str, str]] = []
        self.n = Counters()
        self.queue: deque = deque()            # cells waiting (wait_for_arrival)
        self.target: Optional[tuple[int, int]] = None
        self.target_dirty = False
        self.path_seen = 0
        self.plan: Optional[list] = None       # mission mode: the path to upload
        self.position: Optional[VehiclePosition] = None
        self.position_seq = 0
        self.velocity: Optional[tuple[float, float]] = None   # [cells/s] reported, grid axes
        self.arrived = False
        self.arrived_step = -1                 # the latest /swarm/state step whose cell is reached
        self.latest = (-1, None)               # (step, cell) of the latest /swarm/state
        self.link_lost = False
        self.vehicle_mode = ""
        self.armed = False
        self.t0: Optional[float] = None
        self.last_hb_out = -1e9
        self.last_setpoint = -1e9
        self.stream_start: Optional[float] = None
        self.climb_start = 0.0
        self.last_origin_request = -1e9
        self.transfer: Optional[MissionFlow] = None   # mission mode: upload + read back
        self.climb_needed = False
        self.failsafe = None                   # the FailsafeCheck of the connect
        self.radius = None                     # the RadiusRead of the connect (arrival.py)
        self.tolerance_m = cfg.arrival_tolerance_m   # [m] arrival: the vehicle's radius once read
        self.window = ArrivalWindow(cfg.arrival_window_s, 3 if cfg.arrival_window_s > 0 else 1)
        self.hold_watch = HoldWatch(cfg.hold_limit_m, cfg.hold_window_s)
        self.winds: deque = deque(maxlen=WIND_KEPT)   # the vehicle's wind reports (north, east)
        self.carried_away = ""                 # the line, once the vehicle could not hold
        self.landing_t = 0.0                   # [s] when it began to go down (flow.py)
        self.landing_mode = "LAND"
        self.takeoff_check = None              # the take-off's wind check (takeoff_check.py)
        self.takeoff_alt_m = cfg.altitude_m    # [m] the take-off's first stage
        self.link_down = False                 # between a heartbeat timeout and the next heartbeat

    # ------------------------------------------------------------------ inputs
    def on_state(self, view: SwarmView, now: float) -> None:
        """A /swarm/state: the grid (for the fence) and this UAV's new cells."""
        self.sp.set_grid(view.width, view.height)
        if view.cell is None or self.phase in ("holding", "error") or self.carried_away:
            return
        if not view.alive:
            self._hold(f"UAV {self.cfg.uav_id} failed in the simulator", now)
            return
        path = [tuple(map(int, c)) for c in view.path] or [tuple(view.cell)]
        self.latest = (int(view.step), tuple(view.cell))
        if self.cfg.mode == "mission":
            if view.done and self.plan is None:
                self.plan = path
            return
        if len(path) < self.path_seen:
            self.path_seen = 0                 # a new path (the UAV re-joined): start over
        new, self.path_seen = path[self.path_seen:], len(path)
        for c in new:
            self._offer(c)
        self._arrival_step()

    def _offer(self, cell: tuple[int, int]) -> None:
        if not self.sp.allowed(cell):
            self.log("warn", f"target refused: {self.sp.last_refusal}")
            return
        last = self.queue[-1] if self.queue else self.target
        if cell == last:
            return
        if self.target is None or not self.cfg.wait_for_arrival:
            self.queue.clear()
            self._set_target(cell)
        else:
            self.queue.append(cell)
            self.n.cells_queued += 1
        self.arrived = False

    def _set_target(self, cell) -> None:
        self.target, self.target_dirty = cell, True
        self.hold_watch.reset(self.position.t if self.position is not None else None)

    # -------------------------------------------------------------------- tick
    def tick(self, now: float) -> None:
        if self.t0 is None:
            self.t0 = now
        for msg in self.link.poll():
            try:
                self._dispatch(msg, now)
            except Exception as e:   # a packet with odd fields is counted, never a crash
                self.link.stats.handler_errors += 1
                self.log("debug", f"{msg.get_type()} ignored: {e!r}")
        if self.monitor.check(now) == "lost":
            self.link_lost = self.link_down = True
            self._event("link_lost", f"no heartbeat for {self.cfg.heartbeat_timeout_s:g} s")
            self._hold(f"link lost: no heartbeat for {self.cfg.heartbeat_timeout_s:g} s", now)
        if self.link_down:
            return                             # nothing over a dead link (see the module)
        if now - self.last_hb_out >= HEARTBEAT_PERIOD_S:
            self.link.send(gcs_heartbeat(self.link))
            self.last_hb_out = now
        if self.failsafe is not None and not self.failsafe.finished:
            self.failsafe.poll(now)
        self._radius_step(now)
        if self.commands is not None:
            self.commands.poll(now)
        if self.transfer is not None:
            self.transfer.poll(now)
            self._transfer_step(now)
        self._phase_step(now)
        self._stream(now)

    def _event(self, kind: str, detail: str) -> None:
        self.events.append((kind, detail))

    # ----------------------------------------------------------------- packets
    def _dispatch(self, msg, now: float) -> None:
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.target_sys is None and is_vehicle_heartbeat(msg):
            self.target_sys = src[0]
            self.target_comp = self.cfg.target_component or src[1]
        if self.target_sys is None:
            self.n.ignored += 1               # nothing is used before the vehicle's heartbeat
            return
        if src[0] != self.target_sys or (self.target_comp and src[1] != self.target_comp):
            self.link.stats.foreign += 1
            return
        if kind in TRANSFER_PACKETS:
            self._mission_packet(msg, now)
            return
        handler = {"HEARTBEAT": self._on_heartbeat, "COMMAND_ACK": self._on_command_ack,
                   "GLOBAL_POSITION_INT": self._on_global_position,
                   "LOCAL_POSITION_NED": self._on_local_position,
                   "GPS_GLOBAL_ORIGIN": self._on_origin, "STATUSTEXT": self._on_statustext,
                   "PARAM_VALUE": self._on_param_value, "WIND": self._on_wind,
                   "WIND_COV": self._on_wind_cov}.get(kind)
        if handler is None:
            self.n.ignored += 1
        else:
            handler(msg, now)

    def _on_heartbeat(self, msg, now: float) -> None:
        if not is_vehicle_heartbeat(msg):
            self.n.ignored += 1
            return
        want = AUTOPILOT_IDS[self.cfg.autopilot]
        if msg.autopilot in AUTOPILOT_IDS.values() and msg.autopilot != want:
            if self.phase != "error":
                self._error(f"parameter 'autopilot' is {self.cfg.autopilot} but the vehicle "
                            f"reports autopilot {msg.autopilot}: its modes would be wrong")
            return
        change = self.monitor.heartbeat(now)
        mode = mode_name(self.cfg.autopilot, int(msg.custom_mode))
        if mode != self.vehicle_mode:
            self.log("info", f"vehicle mode {mode}")
            self.vehicle_mode = mode
        self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        if change == "up":
            self._connected(now)
        elif change == "regained":
            self.link_down = False
            self._event("link_regained", "heartbeats again")
            self.log("warn", "link back; the UAV stays in hold (it left the mission)")
            self._push_hold()

    def _on_command_ack(self, msg, now: float) -> None:
        if int(msg.command) == mavlink.MAV_CMD_REQUEST_MESSAGE:
            return   # our GPS_GLOBAL_ORIGIN requests go unqueued (the message is the answer)
        if self.commands is None or not self.commands.on_ack(msg, now):
            self.link.stats.unexpected += 1

    def _mission_packet(self, msg, now: float) -> None:
        if self.transfer is None or not self.transfer.on_message(msg, now):
            self.link.stats.unexpected += 1

    def _on_global_position(self, msg, now: float) -> None:
        if self.cfg.autopilot != "ardupilot":
            self.n.ignored += 1
            return
        if msg.lat == 0 and msg.lon == 0:     # no fix yet
            return
        if abs(msg.lat) > 900000000 or abs(msg.lon) > 1800000000:
            self.link.stats.unexpected += 1   # not a position: ignored
            return
        fx, fy = self.frame.geodetic_to_grid(msg.lat * 1e-7, msg.lon * 1e-7)
        self.velocity = self.frame.local_to_grid(msg.vy * 0.01, msg.vx * 0.01)   # [cells/s]
        self._position(fx, fy, msg.relative_alt * 1e-3, now)

    def _on_local_position(self, msg, now: float) -> None:
        if self.cfg.autopilot != "px4" or self.sp.ned_origin is None:
            self.n.ignored += 1
            return
        if not all(math.isfinite(v) and abs(v) < 1e6 for v in (msg.x, msg.y, msg.z)):
            self.link.stats.unexpected += 1   # not a position: ignored
            return
        fx, fy = self.frame.ned_to_grid(float(msg.x), float(msg.y), self.sp.ned_origin)
        v = (float(msg.vy), float(msg.vx))
        self.velocity = self.frame.local_to_grid(*v) if all(map(math.isfinite, v)) else None
        self._position(fx, fy, -float(msg.z), now)

    def _on_origin(self, msg, now: float) -> None:
        origin = (msg.latitude * 1e-7, msg.longitude * 1e-7)
        if abs(origin[0]) > 85.0 or abs(origin[1]) > 180.0:
            self.link.stats.unexpected += 1
            return
        if origin != self.sp.ned_origin:
            self.log("info", f"vehicle EKF origin {origin[0]:.7f}, {origin[1]:.7f}")
            self.sp.ned_origin = origin

    def _on_param_value(self, msg, now: float) -> None:
        if self.failsafe is not None and self.failsafe.on_message(msg, now):
            return
        if self.radius is None or not self.radius.on_message(msg, now):
            self.n.ignored += 1

    def _on_wind(self, msg, now: float) -> None:
        """ArduPilot's wind estimate: speed [m/s], the direction it comes from [deg]."""
        if math.isfinite(msg.speed) and math.isfinite(msg.direction) and 0 <= msg.speed < 200:
            frm = math.radians(float(msg.direction))
            self._wind_report(-msg.speed * math.cos(frm), -msg.speed * math.sin(frm))

    def _on_wind_cov(self, msg, now: float) -> None:
        """PX4's wind estimate: the air's velocity north, east [m/s]."""
        n, e = float(msg.wind_x), float(msg.wind_y)
        if math.isfinite(n) and math.isfinite(e) and math.hypot(n, e) < 200:
            self._wind_report(n, e)

    def _wind_report(self, north: float, east: float) -> None:
        self.winds.append((north, east))
        if self.takeoff_check is not None:
            self.takeoff_check.wind(north, east)

    def wind_ne(self, last: int = 1) -> Optional[tuple[float, float]]:
        """The mean (north, east) [m/s] of the vehicle's ``last`` wind reports (None: none)."""
        if not self.winds:
            return None
        ws = list(self.winds)[-last:]
        return sum(w[0] for w in ws) / len(ws), sum(w[1] for w in ws) / len(ws)

    def wind(self, mean: bool = False, last: int = 10) -> Optional[tuple[float, float]]:
        """The vehicle's latest wind report (``mean``: the mean of its ``last`` ones): (speed
        [m/s], the direction it comes from [deg]), or None when it sent none."""
        ne = self.wind_ne(last if mean else 1)
        if ne is None:
            return None
        return math.hypot(*ne), math.degrees(math.atan2(-ne[1], -ne[0])) % 360.0

    def _on_statustext(self, msg, now: float) -> None:
        self.log("info", f"vehicle: {msg.text}")

    def _position(self, fx: float, fy: float, alt: float, now: float) -> None:
        """A report: a queued cell is passed on one report within the tolerance; the target
        is arrived at on the window of reports (``arrival.ArrivalWindow``)."""
        self.position = VehiclePosition(fx, fy, alt, now)
        self.position_seq += 1
        self.window.add(now, fx, fy, alt)
        self._takeoff_check_step(now)
        if self.carried_away:                  # going down: no arrival, no next cell
            self.arrived = False
            if self.phase == "flying":
                self._landing_step(now)
            return
        if self.target is None:
            return
        tol, dist = self.tolerance_m, self.frame.horizontal_distance_m
        passed = dist((fx, fy), self.target) <= tol and abs(alt - self.cfg.altitude_m) <= tol
        if passed and self.queue and self.phase == "flying" and self.cfg.mode == "guided":
            self._set_target(self.queue.popleft())
            self.arrived = False
            return
        at = self.window.arrived(lambda m: dist(m, self.target), self.cfg.altitude_m, tol)
        self.arrived = at and not self.queue
        self._arrival_step()
        self._watch_hold(now)

    def _arrival_step(self) -> None:
        """``arrived_step``: the step of the latest state once the vehicle is at its cell (a
        simulator waiting for arrival compares it with the step it published)."""
        if self.arrived and self.target == self.latest[1]:
            self.arrived_step = max(self.arrived_step, self.latest[0])

    # -------------------------------------------------------------- setpoints
    def _stream(self, now: float) -> None:
        if self.cfg.mode != "guided" or self.target is None or self.phase not in ACTIVE:
            return
        if self.cfg.autopilot == "ardupilot" and self.phase != "flying":
            return
        if self.cfg.autopilot == "px4" and self.sp.ned_origin is None:
            return
        rate = self.cfg.setpoint_rate_hz
        due = self.target_dirty or (rate > 0 and now - self.last_setpoint >= 1.0 / rate)
        if not due:
            return
        msg = self.sp.build(self.link.mav, self.target, int((now - self.t0) * 1e3),
                            (self.target_sys, self.target_comp or 1))
        self.target_dirty = False
        self.last_setpoint = now
        if msg is None:
            self.log("warn", f"setpoint refused: {self.sp.last_refusal}")
            return
        self.link.send(msg)
        self.n.setpoints_sent += 1

    def stats(self) -> dict:
        """Link counters plus the bridge's own: setpoints, refusals, retries, phase."""
        s = self.link.stats.as_dict()
        s.update(setpoints_sent=self.n.setpoints_sent, fence_refused=self.sp.refused,
                 cells_queued=self.n.cells_queued, ignored=self.n.ignored,
                 command_resends=self.commands.resends if self.commands else 0,
                 mission_uploads=self.n.mission_uploads, phase=self.phase)
        return s
