"""The flight phases of the bridge (the state machine behind ``BridgeCore``). No ROS here.

guided, ArduPilot: mode GUIDED -> arm -> NAV_TAKEOFF (each waits for its COMMAND_ACK, bounded
retries) -> climbing until 90 % of altitude_m -> flying (SET_POSITION_TARGET_GLOBAL_INT).
guided, PX4: wait for GPS_GLOBAL_ORIGIN -> stream SET_POSITION_TARGET_LOCAL_NED for 1 s ->
mode OFFBOARD -> arm -> flying, the stream going on throughout.
mission: upload + read back (``MissionFlow``) -> ArduPilot GUIDED, arm, AUTO, MISSION_START;
PX4 MISSION, arm (only when ``arm``; else the phase stays 'uploaded').
Safety: ``_hold`` (link lost, UAV failed) drops everything queued and commands ArduPilot BRAKE
(LOITER if BRAKE is refused) or PX4 HOLD (AUTO LOITER); the phase stays 'holding'.

``FlightPhases`` is a mixin of ``BridgeCore``: it uses the core's attributes (cfg, link,
commands, phase, target, ...), documented there.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .arrival import RadiusRead
from .commands import CommandQueue, CommandResult, mode_params
from .failsafe import FailsafeCheck
from .hold_geometry import LOW_ALT_M, drift_m, past_half_margin, to_fence_m
from .mission import MissionFlow, path_items
from .takeoff_check import TakeoffWindCheck

PX4_PRESTREAM_S = 1.0        # [s] setpoints streamed before asking for OFFBOARD
CLIMB_FRACTION = 0.9         # [-] of altitude_m: the take-off counts as done
CLIMB_TIMEOUT_S = 30.0
LOW_TIMEOUT_S = 30.0         # [s] ... and back over it (or this long after), then LAND / RTL
BACK_M = 2.0                 # [m] back over its cell: this close (or the arrival tolerance)
WIND_REPORTS = 5             # the vehicle's wind reports (1 Hz) averaged, carried off its cell
WIND_SUSTAINED = 20          # ... averaged, on its cell (as PX4's COM_WIND_MAX)
WIND_KEPT = 30               # ... kept
CARRIED_MPS = 0.5            # [m/s] moving away from its cell this fast: carried off
FENCE_ROOM_M = 1.0           # [m] a landing vehicle stays this far inside the geofence
ORIGIN_REQUEST_PERIOD_S = 1.0


class FlightPhases:
    # ------------------------------------------------------------------ phases
    def _connected(self, now: float) -> None:
        self.commands = CommandQueue(self.link.send, self.link.mav,
                                     (self.target_sys, self.target_comp or 1),
                                     self.cfg.command_timeout_s, self.cfg.command_retries)
        self.log("info", f"vehicle {self.target_sys}/{self.target_comp} heard")
        if self.cfg.position_rate_hz > 0:
            msg_id = (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT if self.cfg.autopilot == "ardupilot"
                      else mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
            self.commands.push("message interval", mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                               (msg_id, 1e6 / self.cfg.position_rate_hz))   # failure: harmless
        if self.phase == "connecting":
            self.phase = "checking"
            cfg = self.cfg
            self.failsafe = FailsafeCheck(
                self.link.send, self.link.mav, (self.target_sys, self.target_comp or 1),
                cfg.autopilot, cfg.mode, cfg.command_timeout_s, cfg.command_retries,
                set_action=cfg.failsafe_action if cfg.failsafe_set else None,
                loss_timeout_s=cfg.failsafe_timeout_s, log=self.log)
            self.failsafe.start(now)

    def _check_step(self, now: float) -> None:
        """The failsafe parameters are in: fly, or refuse the vehicle with one line."""
        f = self.failsafe
        if not f.finished:
            return
        if f.unsafe is None:
            self.log("info", f"vehicle failsafe: {f.detail}")
        elif self.cfg.allow_unsafe_failsafe:
            self.log("warn", f"vehicle failsafe unsafe, flying anyway (allow_unsafe_failsafe): "
                             f"{f.unsafe}")
        else:
            line = (f"UAV {self.cfg.uav_id}: mission refused: {f.unsafe}; set failsafe_set:=true "
                    "to write a safe failsafe_action, or allow_unsafe_failsafe:=true to fly anyway")
            self.log("error", line)
            self.phase = "error"
            self._event("refused", line)
            return
        self.phase = "ready"
        if self.cfg.arrival_from_vehicle:
            self.radius = RadiusRead(self.link.send, self.link.mav,
                                     (self.target_sys, self.target_comp or 1), self.cfg.autopilot,
                                     self.cfg.command_timeout_s, self.cfg.command_retries)
            self.radius.start(now)

    def _radius_step(self, now: float) -> None:
        """The acceptance radius read at connect becomes the arrival tolerance (once)."""
        r = self.radius
        if r is None:
            return
        r.poll(now)
        if r.finished:
            tol, line = r.accepted(self.cfg.cell_size_m, self.cfg.arrival_tolerance_m)
            self.tolerance_m = float(tol)
            self.log("info" if r.radius_m == tol else "warn", f"UAV {self.cfg.uav_id}: {line}")
            self.radius = None

    def _away_mps(self, p) -> float:
        """[m/s] the vehicle's reported ground speed away from its target (its velocity along
        target -> vehicle; negative: flying back)."""
        v, t = self.velocity, self.target
        dx, dy = p[0] - t[0], p[1] - t[1]
        n = math.hypot(dx, dy)
        if v is None or n < 1e-9:
            return 0.0
        return (v[0] * dx + v[1] * dy) / n * self.cfg.cell_size_m

    def _watch_hold(self, now: float) -> None:
        """A vehicle that cannot hold its target is landed (or, with failsafe_action rtl,
        brought home) by its autopilot's own mode, the wind it met named in one line; the UAV
        leaves the mission (event ``cannot_hold``). Watched from the climb on (the take-off
        cell is a target too); first rule that holds:
        * the wind: its last WIND_SUSTAINED wind reports average above ``wind_limit_mps`` (as
          PX4's COM_WIND_MAX): it lands on its cell before a gust carries it off;
        * the fence: off its cell (past the arrival tolerance), carried away from it
          (``_away_mps`` above CARRIED_MPS) and the drift it would still make while going
          down (``hold_geometry.drift_m``) takes it within FENCE_ROOM_M of the geofence; or off its target
          by ``hold_limit_m`` and already past half the geofence margin;
        * gusts: off its cell, carried away from it and its last WIND_REPORTS wind reports
          average above ``wind_limit_mps``;
        * carried away: farther than ``hold_limit_m`` and farther all through
          ``hold_window_s`` (``arrival.HoldWatch``)."""
        if (self.cfg.hold_limit_m <= 0 or self.cfg.mode != "guided" or self.target is None
                or self.phase not in ("climbing", "flying") or self.carried_away):
            return
        mean = self.window.mean()
        p = mean[:2] if mean is not None else (self.position.fx, self.position.fy)
        d = self.frame.horizontal_distance_m(p, self.target)
        self.hold_watch.add(now, d)
        limit = self.cfg.wind_limit_mps
        why = "carried farther for {self.cfg.hold_window_s:g} s"
        strong = self.wind(mean=True, last=WIND_REPORTS)
        steady = self.wind(mean=True, last=WIND_SUSTAINED)
        away = self._away_mps(p) if self.hold_watch.watching(now) else 0.0
        off = d > self.tolerance_m and away > CARRIED_MPS
        v = self.velocity or (0.0, 0.0)
        alt = self.position.alt_m if self.position else self.cfg.altitude_m
        if limit > 0 and len(self.winds) >= WIND_SUSTAINED and steady[0] > limit:
            why = (f"its last {WIND_SUSTAINED} wind reports average {steady[0]:.1f} m/s, above "
                   f"wind_limit_mps = {limit:g}")
        elif off and to_fence_m(self.sp.fence, p, v) < drift_m(alt, away) + FENCE_ROOM_M:
            why = (f"carried off at {away:.1f} m/s toward the geofence "
                   f"{to_fence_m(self.sp.fence, p, v):.1f} m away (another "
                   f"{drift_m(alt, away):.1f} m while going down)")
        elif past_half_margin(self.sp.fence, p) and d > self.cfg.hold_limit_m:
            why = "past half the geofence margin"
        elif off and limit > 0 and len(self.winds) >= WIND_REPORTS and strong[0] > limit:
            why = (f"its last {WIND_REPORTS} wind reports average {strong[0]:.1f} m/s, above "
                   f"wind_limit_mps = {limit:g}")
        elif not self.hold_watch.carried_away():
            return
        why = why.format(self=self)
        wind, mean = self.wind(), self.wind(mean=True)
        w = (f"wind {wind[0]:.1f} m/s from {wind[1]:03.0f} deg (the vehicle's estimate; mean "
             f"of its last {min(len(self.winds), 10)} reports {mean[0]:.1f} m/s)" if wind
             else "no wind estimate from the vehicle")
        self._cannot_hold(f"{d:.1f} m off and {why}, {w}", now)

    def _cannot_hold(self, why: str, now: float) -> None:
        """Land the vehicle (``why`` in the line): first down to LOW_ALT_M over its cell, then
        the autopilot's LAND (RTL); the UAV leaves the mission (event ``cannot_hold``)."""
        action = "RTL" if self.cfg.failsafe_action == "rtl" else "LAND"
        line = (f"UAV {self.cfg.uav_id}: cannot hold cell {tuple(self.target)}: {why}; down to "
                f"{LOW_ALT_M:g} m over its cell, then mode {action}")
        self.carried_away = line
        self.takeoff_check = None
        self.log("error", line)
        self._event("cannot_hold", line)
        self.queue.clear()
        self.transfer = None
        # first down to LOW_ALT_M over its cell (out of the strongest wind), then the mode
        self.phase, self.landing_t = "flying", now
        self.sp.altitude_m = min(self.sp.altitude_m, LOW_ALT_M)
        self.target_dirty = True
        self.landing_mode = action

    def _takeoff_check_step(self, now: float) -> None:
        """The take-off's wind check (``takeoff_check``): hovering low over its cell until the
        vehicle's wind reports say whether it can hold at altitude_m; then the climb, or it
        stays low and lands (``_cannot_hold``)."""
        check = self.takeoff_check
        if check is None or self.phase != "flying" or self.position is None:
            return
        check.position(self.position.alt_m, now)
        verdict = check.verdict(now)
        if verdict == "climb":
            self.takeoff_check = None
            self.sp.altitude_m = self.cfg.altitude_m
            self.target_dirty = True
            self.log("info", f"UAV {self.cfg.uav_id}: take-off check: {check.line}")
        elif verdict == "stay":           # said once, in the cannot-hold line
            self._cannot_hold(f"the take-off check: {check.line}", now)

    def _takeoff_alt(self, airborne: bool) -> float:
        """[m] the height of the take-off's first stage: ``takeoff_check_alt_m`` when the
        wind check is on (a wind limit, a hold watch, a vehicle on the ground and a mission
        altitude at least 1 m above it), else ``altitude_m``; sets ``takeoff_check``."""
        cfg = self.cfg
        low = cfg.takeoff_check_alt_m
        if (airborne or low <= 0 or cfg.wind_limit_mps <= 0 or cfg.hold_limit_m <= 0
                or cfg.altitude_m < low + 1.0):
            return cfg.altitude_m
        self.takeoff_check = TakeoffWindCheck(low, cfg.altitude_m, cfg.wind_limit_mps)
        self.sp.altitude_m = low
        return low

    def _landing_step(self, now: float) -> None:
        """After ``cannot_hold``: once low (or after LOW_TIMEOUT_S) the autopilot's mode."""
        low = self.position is not None and self.position.alt_m <= LOW_ALT_M + 1.0
        mean = self.window.mean()
        back = mean is not None and self.frame.horizontal_distance_m(
            mean[:2], self.target) <= max(self.tolerance_m, BACK_M)
        if not (low and back) and now - self.landing_t < LOW_TIMEOUT_S:
            return
        self.phase = "holding"
        self.arrived = False
        action = self.landing_mode
        self.log("warn", f"UAV {self.cfg.uav_id}: at {self.position.alt_m:.1f} m: mode {action}"
                 if self.position else f"UAV {self.cfg.uav_id}: mode {action}")
        if self.commands is not None:
            self.commands.clear()
            self.commands.push(f"mode {action}", mavlink.MAV_CMD_DO_SET_MODE,
                               mode_params(self.cfg.autopilot, action),
                               on_done=self._on_hold_done)

    def _phase_step(self, now: float) -> None:
        cfg, ph = self.cfg, self.phase
        if ph in ("connecting", "holding", "error", "uploaded"):
            return
        if ph == "checking":
            self._check_step(now)
            return
        if cfg.autopilot == "px4" and self.sp.ned_origin is None:
            if now - self.last_origin_request >= ORIGIN_REQUEST_PERIOD_S:
                self.last_origin_request = now
                self.link.send(self.link.mav.command_long_encode(
                    self.target_sys, self.target_comp or 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                    mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, 0, 0, 0, 0, 0, 0))
            return
        if ph == "ready":
            if cfg.mode == "mission":
                if self.plan is not None:
                    self._start_upload(now)
            elif self.target is not None:
                self._start_guided(now)
        elif ph == "streaming" and now - self.stream_start >= PX4_PRESTREAM_S:
            self._push_mode("OFFBOARD")
            if cfg.arm and not self.armed:
                self._push("arm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
            self.phase = "setup"
        elif ph in ("setup", "starting") and self.commands.idle:
            # a failed required command has moved the phase to error already
            if ph == "starting" or not self.climb_needed:
                self._enter_flying()
            else:
                self.phase, self.climb_start = "climbing", now
        elif ph == "climbing":
            alt = self.position.alt_m if self.position else 0.0
            if alt >= CLIMB_FRACTION * self.takeoff_alt_m or now - self.climb_start > CLIMB_TIMEOUT_S:
                self._enter_flying()

    def _enter_flying(self) -> None:
        self.phase = "flying"
        self.target_dirty = True
        self._event("flying", f"{self.cfg.autopilot} {self.cfg.mode}")

    def _push(self, name: str, command: int, params=()) -> None:
        self.commands.push(name, command, params, on_done=self._on_command_done)

    def _push_mode(self, mode: str) -> None:
        self._push(f"mode {mode}", mavlink.MAV_CMD_DO_SET_MODE, mode_params(self.cfg.autopilot, mode))

    def _on_command_done(self, r: CommandResult) -> None:
        if r.ok:
            self.log("info", f"{r.name}: {r.detail} ({r.attempts} sent)")
        elif self.phase not in ("holding", "error"):
            self._error(f"{r.name} failed: {r.detail} ({r.attempts} sent)")

    def _start_guided(self, now: float) -> None:
        airborne = (self.armed and self.position is not None
                    and self.position.alt_m > 0.5 * self.cfg.altitude_m)
        if self.cfg.autopilot == "px4":    # PX4 climbs to the first target in OFFBOARD
            self.phase, self.stream_start, self.climb_needed = "streaming", now, False
            if self.cfg.takeoff:
                self.takeoff_alt_m = self._takeoff_alt(airborne)
            return
        self._push_mode("GUIDED")
        if self.cfg.arm and not self.armed:
            self._push("arm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
        self.climb_needed = self.cfg.takeoff and not airborne
        if self.climb_needed:
            self.takeoff_alt_m = self._takeoff_alt(airborne)
            self._push("takeoff", mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, self.takeoff_alt_m))
        self.phase = "setup"

    def _start_upload(self, now: float) -> None:
        cells = [c for c in self.plan if self.sp.allowed(c)]
        if len(cells) < len(self.plan):
            self.log("warn", f"{len(self.plan) - len(cells)} cells outside the fence left out")
        if cells:
            self._set_target(cells[-1])
        self.transfer = MissionFlow(self.link.send, self.link.mav,
                                    (self.target_sys, self.target_comp or 1), self.cfg.autopilot,
                                    self.cfg.mission_item_timeout_s, self.cfg.mission_retries,
                                    log=self.log)
        self.transfer.start(path_items(self.frame, cells, self.cfg.altitude_m, self.cfg.autopilot,
                                       self.cfg.takeoff, self.cfg.arrival_tolerance_m), now)
        self.phase = "uploading"

    def _transfer_step(self, now: float) -> None:
        t = self.transfer
        if t is None or not t.finished:
            return
        self.transfer = None
        if t.state == "failed":
            self._error(f"mission: {t.detail}")
            return
        self.n.mission_uploads += 1
        self._event("mission_uploaded", t.detail)
        if not self.cfg.arm:
            self.phase = "uploaded"
            return
        if self.cfg.autopilot == "ardupilot":
            self._push_mode("GUIDED")
            if not self.armed:
                self._push("arm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
            self._push_mode("AUTO")
            self._push("mission start", mavlink.MAV_CMD_MISSION_START, (0, 0))
        else:
            self._push_mode("MISSION")
            if not self.armed:
                self._push("arm", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,))
        self.phase = "starting"

    # ----------------------------------------------------------------- safety
    def _hold(self, reason: str, now: float) -> None:
        if self.phase == "holding":
            return
        self.log("warn", f"hold: {reason}; no more moves")
        self.phase = "holding"
        self.queue.clear()
        self.transfer = None
        self._event("hold", reason)
        if self.link_down:
            if self.commands is not None:
                self.commands.clear()          # the hold goes out if the link comes back
        else:
            self._push_hold()

    def _push_hold(self) -> None:
        if self.commands is None:
            return
        self.commands.clear()
        if self.cfg.autopilot == "px4":
            self.commands.push("mode HOLD", mavlink.MAV_CMD_DO_SET_MODE, mode_params("px4", "HOLD"),
                               on_done=self._on_hold_done)
        else:
            self.commands.push("mode BRAKE", mavlink.MAV_CMD_DO_SET_MODE,
                               mode_params("ardupilot", "BRAKE"), on_done=self._on_hold_done)

    def _on_hold_done(self, r: CommandResult) -> None:
        self.log("info" if r.ok else "warn", f"{r.name}: {r.detail} ({r.attempts} sent)")
        if not r.ok and r.result is not None and r.name == "mode BRAKE":
            self.commands.push("mode LOITER", mavlink.MAV_CMD_DO_SET_MODE,
                               mode_params("ardupilot", "LOITER"), on_done=self._on_hold_done)

    def _error(self, detail: str) -> None:
        """The flow cannot go on: stop; an armed vehicle is told to hold where it is."""
        self.log("error", detail)
        self.phase = "error"
        self.queue.clear()
        self.transfer = None
        self._event("error", detail)
        if self.armed:
            self._push_hold()

