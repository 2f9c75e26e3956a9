"""The MAVLink bridge node of one UAV: the simulator's grid moves flown by a real autopilot.

Start one per UAV in the UAV's namespace (``bridge_node --ros-args -r __ns:=/uav0
--params-file <share>/uav_coverage_bringup/params/bridge.yaml -p uav_id:=0 -p
connection:=udpout:127.0.0.1:14550``). All the MAVLink logic is ROS-free (``core``,
``flow``, ``link``, ``mission``, ``geo``, ``setpoints``); this file only wires it to ROS.

Subscribes ``/swarm/state`` (uav_coverage_msgs/AgentStates, absolute: the simulator's) and
takes its UAV's cells from it. Publishes, relative to the namespace:
* ``vehicle_state`` (geometry_msgs/PointStamped, frame ``map``): the vehicle's reported
  position, x and y in grid cells (integer values are cell centres, as in AgentState), z the
  altitude [m above home]; sensor-data QoS (a stream: a lost sample is replaced by the next).
* ``arrived`` (std_msgs/Bool): true while the vehicle is within ``arrival_tolerance_m`` of the
  UAV's latest cell (and altitude) with no cell left to fly; latched (RELIABLE +
  TRANSIENT_LOCAL, depth 1) so a late subscriber gets the current value at once.
* ``arrived_step`` (std_msgs/Int32, latched): the step of the latest /swarm/state whose cell
  the vehicle has reached (-1: none yet). A simulator that waits for the vehicles before its
  next round waits until every flying UAV's ``arrived_step`` equals the step it published (a
  plain ``arrived`` may still be true from the step before when the new state goes out).
* ``link_lost`` (std_msgs/Bool, latched): true once no heartbeat came for
  ``heartbeat_timeout_s``; the bridge then sends nothing more to the vehicle (its own failsafe
  acts), commands a hold if the link comes back, and asks the simulator to fail the UAV
  through ``/swarm/fail_uav`` (uav_coverage_msgs/FailUav) when that service is there.
* ``armed`` (std_msgs/Bool, latched): the vehicle's armed flag from its HEARTBEAT (false on
  the ground before take-off and once it landed and disarmed; the simulator's flight record
  keeps its changes, and the geofence figures count the reports made while armed).
At connect the vehicle's link-loss failsafe parameters are read (``failsafe``); one that would
do nothing stops the node with one line naming it and exit status 2, unless
``allow_unsafe_failsafe``; ``failsafe_set`` writes safe values first.
"""
from __future__ import annotations

import dataclasses
import time

import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from std_msgs.msg import Bool, Int32
from uav_coverage_msgs.msg import AgentStates
from uav_coverage_msgs.srv import FailUav
from uav_coverage_core.world.msg_codec import agent_moves, moves_path
from uav_coverage_ros.params import Param, ParamError, declare_all
from uav_coverage_ros.run import run_node

from .commands import AUTOPILOTS
from .config import MODES, BridgeConfig, ConfigError
from .core import BridgeCore, SwarmView
from .link import ConnectionStringError, MavLink, is_datagram, open_transport
from .mav_params import ACTIONS

TICK_S = 0.02            # [s] how often the link is read and the state machines run (50 Hz)
FAIL_RETRY_S = 1.0       # [s] between tries to reach /swarm/fail_uav
FAIL_TRIES = 10
PARAMS = (
    Param("uav_id", 0, "-", "the UAV of /swarm/state this bridge flies", 0, 1_000_000),
    Param("connection", "udpout:127.0.0.1:14550", "-", "pymavlink connection string: "
          "udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or a serial device "
          "(/dev/ttyUSB0,57600)"),
    Param("system_id", 255, "-", "this bridge's own MAVLink system id (a GCS)", 1, 255),
    Param("component_id", 190, "-", "this bridge's own MAVLink component id", 1, 255),
    Param("target_system", 0, "-", "the vehicle's system id; 0: the first autopilot heard", 0, 255),
    Param("target_component", 1, "-", "the autopilot's component id; 0: the first heard's", 0, 255),
    Param("autopilot", "ardupilot", "-", "the autopilot's firmware (its mode numbers and "
          "position frames)", choices=AUTOPILOTS),
    Param("mode", "guided", "-", "guided: fly each new cell (ArduPilot GUIDED, PX4 OFFBOARD); "
          "mission: upload the UAV's whole path when the mission is over, then fly it",
          choices=MODES),
    Param("origin_lat", 0.0, "deg", "WGS-84 latitude of cell (0, 0)'s centre", -85.0, 85.0),
    Param("origin_lon", 0.0, "deg", "WGS-84 longitude of cell (0, 0)'s centre", -180.0, 180.0),
    Param("cell_size_m", 5.0, "m", "edge of one grid cell on the ground", 0.1, 1000.0),
    Param("heading_deg", 90.0, "deg", "bearing of the grid's x axis, clockwise from north "
          "(90: x east, y north)", -360.0, 360.0),
    Param("altitude_m", 10.0, "m", "flight altitude above home", 1.0, 500.0),
    Param("altitude_layer_m", 0.0, "m", "altitude layers: UAV i flies altitude_m + (i mod "
          "altitude_layers) x this; 0: every UAV at altitude_m", 0.0, 100.0),
    Param("altitude_layers", 2, "-", "with altitude_layer_m: how many layers", 1, 10),
    Param("heartbeat_timeout_s", 3.0, "s", "no vehicle heartbeat for this long: link lost, "
          "hold, UAV failed (heartbeats come at 1 Hz: at least 1.5)", 1.5, 60.0),
    Param("geofence_margin_m", 5.0, "m", "the fence is the grid's box plus this margin; "
          "targets outside are refused", 0.0, 1000.0),
    Param("arm", True, "-", "arm the vehicle (mission mode: and start the mission)"),
    Param("takeoff", True, "-", "take off to altitude_m before the first move"),
    Param("setpoint_rate_hz", 4.0, "Hz", "rate the position target is streamed at; PX4 needs "
          ">= 2; 0: on change only (ArduPilot)", 0.0, 20.0),
    Param("wait_for_arrival", True, "-", "fly every cell in order, the next once arrived; "
          "false: always the latest cell"),
    Param("arrival_tolerance_m", 1.0, "m", "arrived: this close to the cell centre and the "
          "altitude", 0.05, 100.0),
    Param("arrival_from_vehicle", True, "-", "take the vehicle's acceptance radius "
          "(WPNAV_RADIUS / NAV_ACC_RAD, read at connect, at most half a cell) as the arrival "
          "tolerance; arrival_tolerance_m when it does not answer"),
    Param("arrival_window_s", 1.0, "s", "arrival is decided on the mean of this many seconds "
          "of position reports (0: one report)", 0.0, 10.0),
    Param("hold_limit_m", 3.0, "m", "a vehicle this far from its target and carried farther "
          "for hold_window_s cannot hold it: landed (rtl: brought home), UAV failed; 0: off",
          0.0, 1000.0),
    Param("hold_window_s", 3.0, "s", "see hold_limit_m", 0.5, 30.0),
    Param("wind_limit_mps", 11.0, "m/s", "a vehicle off its cell whose last 5 wind reports "
          "average above this is landed as one that cannot hold (hold_limit_m > 0); 0: off", 0.0, 50.0),
    Param("takeoff_check_alt_m", 3.0, "m", "take off to this height first and hover while the "
          "vehicle's wind reports come in; the wind carried up to altitude_m (log profile) above "
          "wind_limit_mps: it stays low and lands; 0: climb at once", 0.0, 20.0),
    Param("command_timeout_s", 1.0, "s", "wait this long for a COMMAND_ACK, then resend", 0.05, 30.0),
    Param("command_retries", 3, "-", "resends of a command before it counts as failed", 0, 20),
    Param("mission_item_timeout_s", 1.5, "s", "mission protocol timeout per packet", 0.05, 30.0),
    Param("mission_retries", 5, "-", "resends in a row of one mission packet", 0, 50),
    Param("position_rate_hz", 5.0, "Hz", "rate asked of the vehicle's position message; 0: "
          "leave it", 0.0, 50.0),
    Param("fail_uav_on_link_loss", True, "-", "call /swarm/fail_uav when the link is lost"),
    Param("failsafe_set", False, "-", "write the vehicle's link-loss failsafe parameters "
          "(PARAM_SET, checked by the PARAM_VALUE echo) to failsafe_action at connect"),
    Param("failsafe_action", "land", "-", "what failsafe_set writes: land, rtl or hold",
          choices=ACTIONS),
    Param("failsafe_timeout_s", 5.0, "s", "the link-loss timeout failsafe_set writes "
          "(FS_GCS_TIMEOUT / COM_DL_LOSS_T)", 2.0, 60.0),
    Param("allow_unsafe_failsafe", False, "-", "fly although the vehicle's failsafe would do "
          "nothing on link loss (else the bridge refuses the mission, naming the parameter)"),
)
# Flags latched (REP-2003 style): a late subscriber gets the current value at once.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The simulator's state: RELIABLE like its publisher, deep enough for a burst of fast steps.
STATES = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


def state_path(msg: AgentStates, me, width: int) -> tuple:
    """The cells UAV ``me`` has flown, oldest first: from its ``moves`` in a packed state
    (``AgentStates.packed``: ``path`` is empty), else from its row-major ``path``."""
    if me is None:
        return ()
    if getattr(msg, "packed", False):
        return moves_path(me.x, me.y, agent_moves(msg, me), width)
    return tuple((int(i) % width, int(i) // width) for i in me.path)


class FailsafeRefused(ParamError):
    """The vehicle's link-loss failsafe would do nothing: the bridge does not fly it."""


def layer_altitude(altitude_m: float, uav_id: int, layer_m: float, layers: int) -> float:
    """UAV ``uav_id``'s altitude [m above home] with altitude layers (``layer_m`` 0: none)."""
    return float(altitude_m) + (int(uav_id) % max(int(layers), 1)) * float(layer_m)


def bridge_config(p: dict) -> BridgeConfig:
    """The ROS-free config from the declared parameters (ParamError naming a bad one)."""
    names = {f.name for f in dataclasses.fields(BridgeConfig)}
    fields = {k: v for k, v in p.items() if k in names}
    if p.get("altitude_layer_m", 0.0) > 0:
        fields["altitude_m"] = layer_altitude(p["altitude_m"], p["uav_id"],
                                              p["altitude_layer_m"], p.get("altitude_layers", 2))
    try:
        return BridgeConfig(**fields).validate()
    except ConfigError as e:
        raise ParamError(str(e)) from None


class BridgeNode(Node):
    def __init__(self):
        super().__init__("mavlink_bridge")
        self.p = declare_all(self, PARAMS)
        cfg = bridge_config(self.p)
        try:
            transport = open_transport(cfg.connection, cfg.system_id, cfg.component_id)
        except ConnectionStringError as e:
            raise ParamError(f"parameter 'connection': {e}") from None
        self.link = MavLink(transport, cfg.system_id, cfg.component_id, is_datagram(cfg.connection))
        self.core = BridgeCore(cfg, self.link, log=self._log)
        self.create_subscription(AgentStates, "/swarm/state", self._on_state, STATES)
        self.pos_pub = self.create_publisher(PointStamped, "vehicle_state", qos_profile_sensor_data)
        self.arrived_pub = self.create_publisher(Bool, "arrived", LATCHED)
        self.lost_pub = self.create_publisher(Bool, "link_lost", LATCHED)
        self.armed_pub = self.create_publisher(Bool, "armed", LATCHED)
        self.step_pub = self.create_publisher(Int32, "arrived_step", LATCHED)
        self.fail_client = self.create_client(FailUav, "/swarm/fail_uav")
        self.fail_tries = 0
        self.fail_timer = None
        self.sent = {"arrived": None, "link_lost": None, "armed": None, "arrived_step": None}
        self.position_seq = 0
        self._flags()
        self.timer = self.create_timer(TICK_S, self._tick)
        self.get_logger().info(
            f"UAV {cfg.uav_id}: {cfg.autopilot} {cfg.mode} on {cfg.connection}, origin "
            f"{cfg.origin_lat:.7f}, {cfg.origin_lon:.7f}, cell {cfg.cell_size_m:g} m, heading "
            f"{cfg.heading_deg:g} deg, altitude {cfg.altitude_m:g} m")

    def _log(self, level: str, text: str) -> None:
        # one call per severity: rclpy refuses a call site whose severity changes
        log = self.get_logger()
        if level == "debug":
            log.debug(text)
        elif level == "info":
            log.info(text)
        elif level == "warn":
            log.warning(text)
        else:
            log.error(text)

    def _on_state(self, msg: AgentStates) -> None:
        me = next((a for a in msg.agents if a.id == self.p["uav_id"]), None)
        w = max(int(msg.width), 1)
        view = SwarmView(
            step=int(msg.step), width=int(msg.width), height=int(msg.height),
            done=len(msg.decision_order) == 0,
            cell=(int(me.x), int(me.y)) if me is not None else None,
            alive=bool(me.alive) if me is not None else False,
            path=state_path(msg, me, w))
        self.core.on_state(view, time.monotonic())

    def _tick(self) -> None:
        core = self.core
        core.tick(time.monotonic())
        if core.position_seq != self.position_seq and core.position is not None:
            self.position_seq = core.position_seq
            m = PointStamped()
            m.header.stamp = self.get_clock().now().to_msg()
            m.header.frame_id = "map"
            m.point.x, m.point.y, m.point.z = core.position.fx, core.position.fy, core.position.alt_m
            self.pos_pub.publish(m)
        self._flags()
        while core.events:
            kind, detail = core.events.pop(0)
            if kind == "cannot_hold":       # landed by its autopilot; the others go on
                self._request_fail()
            elif kind == "link_lost" and self.p["fail_uav_on_link_loss"]:
                self._request_fail()
            elif kind == "refused":      # the one line, then exit 2 (run_node logs it)
                raise FailsafeRefused(detail)

    def _flags(self) -> None:
        for name, pub in (("arrived", self.arrived_pub), ("link_lost", self.lost_pub),
                          ("armed", self.armed_pub)):
            value = bool(getattr(self.core, name))
            if value != self.sent[name]:
                pub.publish(Bool(data=value))
                self.sent[name] = value
        if self.core.arrived_step != self.sent["arrived_step"]:
            self.sent["arrived_step"] = self.core.arrived_step
            self.step_pub.publish(Int32(data=int(self.core.arrived_step)))

    def _request_fail(self) -> None:
        """Ask the simulator to fail this UAV; retried while the service is not there."""
        if self.fail_timer is not None:
            self.destroy_timer(self.fail_timer)
            self.fail_timer = None
        if not self.fail_client.service_is_ready():
            self.fail_tries += 1
            if self.fail_tries >= FAIL_TRIES:
                self.get_logger().warning("/swarm/fail_uav is not there: the simulator was not "
                                          f"told that UAV {self.p['uav_id']} is lost")
                return
            self.fail_timer = self.create_timer(FAIL_RETRY_S, self._request_fail)
            return
        future = self.fail_client.call_async(FailUav.Request(uav_id=self.p["uav_id"]))
        future.add_done_callback(self._on_fail_done)

    def _on_fail_done(self, future) -> None:
        r = future.result()
        if r is not None:
            self.get_logger().info(f"/swarm/fail_uav: {r.message} (success {r.success})")

    def close(self) -> None:
        # after a signal the context is gone and the node's logger cannot reach /rosout
        log = self.get_logger() if self.context.ok() else rclpy.logging.get_logger("mavlink_bridge")
        log.info(f"UAV {self.p['uav_id']} link counters: {self.core.stats()}")
        self.link.close()


def main(args=None):
    run_node(BridgeNode, "mavlink_bridge", args)


if __name__ == "__main__":
    main()
