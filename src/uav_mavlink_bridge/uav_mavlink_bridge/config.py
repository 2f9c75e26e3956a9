"""The bridge's settings as one plain dataclass (the ROS node fills it from its parameters),
with the checks that span several settings. No ROS here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .commands import AUTOPILOTS
from .link import ConnectionStringError, parse_connection
from .mav_params import ACTIONS

MODES = ("guided", "mission")
MIN_HEARTBEAT_TIMEOUT_S = 1.5    # [s] heartbeats come at 1 Hz: one late one must not be a loss
PX4_MIN_SETPOINT_RATE_HZ = 2.0   # [Hz] PX4 leaves OFFBOARD when setpoints come slower


class ConfigError(ValueError):
    """A setting the bridge cannot run with; the message names the parameter."""


@dataclass(frozen=True)
class BridgeConfig:
    """Units in brackets; see config/bridge.yaml for what each does."""

    uav_id: int = 0                      # [-] the UAV of /swarm/state this bridge flies
    connection: str = "udpout:127.0.0.1:14550"   # [-] pymavlink connection string
    system_id: int = 255                 # [-] this bridge's MAVLink system id (a GCS)
    component_id: int = 190              # [-] this bridge's component id (MAV_COMP_ID_MISSIONPLANNER)
    target_system: int = 0               # [-] the vehicle's system id; 0: the first heard
    target_component: int = 1            # [-] the autopilot's component id
    autopilot: str = "ardupilot"         # [-] ardupilot or px4
    mode: str = "guided"                 # [-] guided (GUIDED / OFFBOARD) or mission (upload)
    origin_lat: float = 0.0              # [deg] WGS-84 latitude of cell (0, 0)'s centre
    origin_lon: float = 0.0              # [deg] WGS-84 longitude of cell (0, 0)'s centre
    cell_size_m: float = 5.0             # [m] edge of one cell on the ground
    heading_deg: float = 90.0            # [deg] bearing of the grid's x axis, clockwise from north
    altitude_m: float = 10.0             # [m] flight altitude above home
    heartbeat_timeout_s: float = 3.0     # [s] no vehicle heartbeat this long: link lost
    geofence_margin_m: float = 5.0       # [m] the fence: the grid's box plus this margin
    arm: bool = True                     # [-] arm the vehicle (and start an uploaded mission)
    takeoff: bool = True                 # [-] take off to altitude_m first
    setpoint_rate_hz: float = 4.0        # [Hz] setpoint stream rate; 0: on change only (ArduPilot)
    wait_for_arrival: bool = True        # [-] fly every cell in order, the next once arrived
    arrival_tolerance_m: float = 1.0     # [m] arrived: this close to the cell centre (and altitude)
    arrival_from_vehicle: bool = True    # [-] the tolerance: WPNAV_RADIUS / NAV_ACC_RAD, read at connect
    arrival_window_s: float = 1.0        # [s] arrival: the mean of this many seconds of reports
    hold_limit_m: float = 3.0            # [m] farther from its target and carried away: land; 0: off
    hold_window_s: float = 3.0           # [s] carried away: farther all through this long
    wind_limit_mps: float = 11.0         # [m/s] the vehicle's mean wind above this: land; 0: off
    takeoff_check_alt_m: float = 3.0     # [m] hover here for the wind check before the climb; 0: off
    command_timeout_s: float = 1.0       # [s] wait for a COMMAND_ACK before resending
    command_retries: int = 3             # [-] resends of a command without its ack
    mission_item_timeout_s: float = 1.5  # [s] mission protocol timeout per packet
    mission_retries: int = 5             # [-] resends in a row of a mission packet
    position_rate_hz: float = 5.0        # [Hz] rate asked of the position message; 0: do not ask
    failsafe_set: bool = False           # [-] write the vehicle's link-loss failsafe (failsafe_action)
    failsafe_action: str = "land"        # [-] land, rtl or hold: what failsafe_set writes
    failsafe_timeout_s: float = 5.0      # [s] the link-loss timeout failsafe_set writes
    allow_unsafe_failsafe: bool = False  # [-] fly although a lost link would make the vehicle do nothing

    def validate(self) -> "BridgeConfig":
        """Raise ConfigError naming the parameter; return self."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ConfigError(f"parameter '{f.name}' = {v} must be a finite number")
        if self.autopilot not in AUTOPILOTS:
            raise ConfigError(f"parameter 'autopilot' = {self.autopilot!r} must be one of "
                              f"{', '.join(AUTOPILOTS)}")
        if self.failsafe_action not in ACTIONS:
            raise ConfigError(f"parameter 'failsafe_action' = {self.failsafe_action!r} must be "
                              f"one of {', '.join(ACTIONS)}")
        if not 2.0 <= self.failsafe_timeout_s <= 60.0:
            raise ConfigError(f"parameter 'failsafe_timeout_s' = {self.failsafe_timeout_s:g} [s] "
                              "must be in 2..60 (FS_GCS_TIMEOUT / COM_DL_LOSS_T)")
        if self.mode not in MODES:
            raise ConfigError(f"parameter 'mode' = {self.mode!r} must be one of {', '.join(MODES)}")
        try:
            parse_connection(self.connection)
        except ConnectionStringError as e:
            raise ConfigError(f"parameter 'connection': {e}") from None
        if (self.autopilot == "px4" and self.mode == "guided"
                and self.setpoint_rate_hz < PX4_MIN_SETPOINT_RATE_HZ):
            raise ConfigError(f"parameter 'setpoint_rate_hz' = {self.setpoint_rate_hz:g} [Hz]: "
                              f"PX4 OFFBOARD needs at least {PX4_MIN_SETPOINT_RATE_HZ:g} Hz")
        if self.heartbeat_timeout_s < MIN_HEARTBEAT_TIMEOUT_S:
            raise ConfigError(f"parameter 'heartbeat_timeout_s' = {self.heartbeat_timeout_s:g} "
                              f"[s] must be at least {MIN_HEARTBEAT_TIMEOUT_S:g} (heartbeats "
                              "come at 1 Hz)")
        if self.system_id == self.target_system:
            raise ConfigError(f"parameter 'system_id' = {self.system_id} must differ from "
                              "'target_system' (the bridge is a GCS, not the vehicle)")
        if not 0.0 <= self.arrival_window_s <= 10.0:
            raise ConfigError(f"parameter 'arrival_window_s' = {self.arrival_window_s:g} [s] "
                              "must be in 0..10 (0: one report decides)")
        if self.hold_limit_m < 0 or not 0.5 <= self.hold_window_s <= 30.0:
            raise ConfigError(f"parameters 'hold_limit_m' = {self.hold_limit_m:g} [m] (>= 0, 0: "
                              f"off) and 'hold_window_s' = {self.hold_window_s:g} [s] (0.5..30)")
        if not 0.0 <= self.wind_limit_mps <= 50.0:
            raise ConfigError(f"parameter 'wind_limit_mps' = {self.wind_limit_mps:g} [m/s] must "
                              "be in 0..50 (0: off)")
        if not 0.0 <= self.takeoff_check_alt_m <= 20.0:
            raise ConfigError(f"parameter 'takeoff_check_alt_m' = {self.takeoff_check_alt_m:g} "
                              "[m] must be in 0..20 (0: off)")
        if self.arrival_tolerance_m >= self.cell_size_m:
            raise ConfigError(f"parameter 'arrival_tolerance_m' = {self.arrival_tolerance_m:g} "
                              f"[m] must be below 'cell_size_m' = {self.cell_size_m:g} [m]")
        return self
