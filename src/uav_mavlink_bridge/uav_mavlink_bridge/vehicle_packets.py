"""The packets the vehicle model (``vehicle_sim.VehicleSim``) answers: setpoints, commands,
the mission protocol (both ways), the parameter protocol; and ``send_garbage()``.
``PacketHandlers`` is a mixin of ``VehicleSim`` and uses its attributes (documented there).
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as M

from . import mav_params as mp
from .vehicle_model import COPTER, PX4, sphere_destination


class PacketHandlers:
    def _handle(self, m) -> None:
        kind, now = m.get_type(), self.clock()
        if kind == "HEARTBEAT":
            self.heartbeats_in.append(now)
            mygcs = int(self.params.get("SYSID_MYGCS", [255])[0])
            if m.type == M.MAV_TYPE_GCS and (self.autopilot == "px4" or m.get_srcSystem() == mygcs):
                self.failsafes.gcs_heartbeat(now)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self.setpoints.append({"t": now, "kind": kind, "lat": m.lat_int * 1e-7,
                                   "lon": m.lon_int * 1e-7, "alt": m.alt, "mode": self.mode,
                                   "frame": m.coordinate_frame, "type_mask": m.type_mask})
            if self.autopilot == "ardupilot" and self.mode == "GUIDED":
                self.body.goal = list(self.local(m.lat_int * 1e-7, m.lon_int * 1e-7, m.alt))
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            lat, lon = sphere_destination(self.origin, m.x, m.y)
            self.setpoints.append({"t": now, "kind": kind, "lat": lat, "lon": lon, "alt": -m.z,
                                   "mode": self.mode, "frame": m.coordinate_frame,
                                   "type_mask": m.type_mask, "ned": (m.x, m.y, m.z)})
            self.last_sp = now
            self.sp_goal = list(self.local(lat, lon, -m.z))
            if self.mode == "OFFBOARD":
                self.body.goal = list(self.sp_goal)
        elif kind == "COMMAND_LONG":
            self._command(m, now)
        elif kind in ("PARAM_REQUEST_READ", "PARAM_REQUEST_LIST", "PARAM_SET"):
            self._param_packet(kind, m, now)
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

    # -------------------------------------------------------------- parameters
    def _param_value(self, name: str) -> None:
        names = list(self.params)
        value, ptype = self.params[name]
        wire = mp.encode(value, ptype, mp.bytewise(self.autopilot))
        self._out(self.mav.param_value_encode(name.encode(), wire, ptype, len(names),
                                              names.index(name)))

    def _param_packet(self, kind: str, m, now: float) -> None:
        names = list(self.params)
        if kind == "PARAM_REQUEST_LIST":
            for name in names:
                self._param_value(name)
            return
        name = mp.name_of(m)
        if kind == "PARAM_REQUEST_READ" and m.param_index >= 0:
            name = names[m.param_index] if m.param_index < len(names) else ""
        if name not in self.params:
            return                              # as the firmware: an unknown name is not answered
        if kind == "PARAM_SET":
            ptype = self.params[name][1]
            value = mp.decode(m.param_value, ptype, mp.bytewise(self.autopilot))
            if name not in self.readonly:
                self.set_param(name, value)
            self.param_sets.append((now, name, self.params[name][0]))
        self._param_value(name)

    # ---------------------------------------------------------------- commands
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
                mode = {v: k for k, v in COPTER.items()}.get(int(m.param2))
            else:
                mode = {v: k for k, v in PX4.items()}.get((int(m.param2), int(m.param3)))
            if mode is None:
                result = M.MAV_RESULT_UNSUPPORTED
            elif mode == "OFFBOARD" and now - self.last_sp > 0.5:
                result = M.MAV_RESULT_TEMPORARILY_REJECTED
            else:
                self._set_mode(mode, now)
                if mode in ("AUTO", "MISSION"):
                    self.mission_index = 0 if self.autopilot == "px4" else None
        elif c == M.MAV_CMD_COMPONENT_ARM_DISARM:
            self.armed = m.param1 == 1
        elif c == M.MAV_CMD_NAV_TAKEOFF:
            if not (self.armed and self.mode == "GUIDED"):
                result = M.MAV_RESULT_FAILED
            else:
                est = self.body.estimate
                self.body.goal = [est[0], est[1], m.param7]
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
