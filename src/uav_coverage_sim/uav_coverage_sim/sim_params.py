"""The simulator node's parameters (declared, described and ranged) and the world they load.

``PARAMS`` is what ``ros2 param describe /sim_node ...`` shows; ``load_world`` builds the
``World`` of parameter ``scenario`` with the ``seed`` / ``max_steps`` / ``min_separation``
overrides, or raises ``ParamError`` naming the parameter and what to fix.
"""
from __future__ import annotations


from uav_coverage_core.planners.waves import RULES
from uav_coverage_core.swarm_rules import DEADLINE_RANGE_S, SIM_DEADLINE_S
from uav_coverage_core.world.world import World
from uav_coverage_ros.params import Param, ParamError
from uav_coverage_ros.world_params import FIRST_ROUND_DEADLINE, scenario_world

PARAMS = (
    Param("scenario", "", "path", "scenario YAML file to fly (required)"),
    Param("seed", -1, "-", "seed for starts and dynamic obstacles; -1: the scenario's",
          -1, 2**31 - 1),
    Param("max_steps", -1, "steps", "stop after this many steps; -1: the scenario's", -1, 10**6),
    Param("intent_deadline_s", SIM_DEADLINE_S, "s", "how long a round waits for the next intent (from "
          "the state, or the last intent accepted; likewise for each re-decision after a "
          "rejection) before the UAVs without one stay", *DEADLINE_RANGE_S),
    Param("max_retries", 2, "-", "re-decisions asked of a UAV whose intent broke a rule, per "
          "round; then it stays", 0, 10),
    Param("step_period_s", 0.0, "s", "least time between two states; 0: as fast as rounds "
          "complete (may be set while flying)", 0.0, 60.0, dynamic=True),
    Param("publish_markers", True, "-", "publish /swarm/markers (footprints and paths)"),
    Param("marker_period_s", 0.2, "s", "least time between two marker arrays (the final step "
          "is always sent); 0: every step (may be set while flying)", 0.0, 60.0, dynamic=True),
    Param("cell_size_m", 1.0, "m", "edge of one grid cell in the map frame", 0.01, 1000.0),
    Param("wait_for_subscribers", 0, "-", "start once /swarm/state has this many matched "
          "subscriptions; 0: one per UAV flying at step 0", 0, 1000),
    Param("wait_for_publishers", 0, "-", "and /swarm/intents this many matched publishers; "
          "0: one per UAV flying at step 0", 0, 1000),
    Param("start_timeout_s", 30.0, "s", "start anyway after this long without them", 0.0, 600.0),
    Param("start_settle_s", 0.5, "s", "extra wait once they are matched, so every policy node "
          "also hears the others", 0.0, 10.0),
    Param("linger_s", -1.0, "s", "after the mission: exit after this long; -1: serve until "
          "shut down", -1.0, 3600.0),
    Param("status_file", "", "path", "if set, a JSON file rewritten every step (step, coverage, "
          "done, ...) for supervisors without ROS"),
    Param("wait_for_arrival", False, "-", "a round also waits until every alive UAV's vehicle "
          "reached its cell (/uavN/arrived_step of its MAVLink bridge)"),
    Param("arrival_timeout_s", 30.0, "s", "with wait_for_arrival: go on without the vehicles "
          "not there this long after the state went out", 0.1, 3600.0),
    Param("min_separation", -1.0, "cells", "closest two UAVs may pass in the air when their "
          "moves are flown at the same time (world.separation); -1: the scenario's", -1.0, 3.0),
    Param("arrival_max_timeouts", 3, "-", "with wait_for_arrival: a UAV whose vehicle missed "
          "this many arrival timeouts in a row is failed (as /swarm/fail_uav); 0: never", 0, 1000),
    Param("follow_vehicles", False, "-", "with wait_for_arrival: the world follows the "
          "vehicles (/uavN/vehicle_state): coverage only from cells a vehicle reached, a "
          "lagging UAV kept at the last cell it reached, a drifting one followed "
          "(world.flown)"),
    Param("flight_file", "", "path", "with follow_vehicles: a JSON file of the flight's "
          "figures and the vehicles' tracks, rewritten every second and at the end"),
    Param("chaining", "waves", "-", "strict: every UAV waits for all before it; waves: only "
          "for those whose claims can change its decision (the same decisions)",
          choices=("strict", "waves")),
    Param("wave_rule", "greedy", "-", "with waves, the reach rule: greedy (safe for every "
          "policy-node backend), local (expert, onnx/student, random only), strict",
          choices=RULES),
    Param("pack_state", True, "-", "send /swarm/state with bit grids and paths as moves "
          "(false: a byte per cell and index paths, as older versions)"),
    Param("decision_order", "", "-", "who decides first each step: id (ascending ids) or "
          "waves (world.order); empty: the scenario's", choices=("", "id", "waves")),
    Param("coordination", "ground", "-", "ground: this node runs every round (the drones wait "
          "for its state); onboard: every drone applies the rounds itself and this node only "
          "observes (publishes the state, maps and status from its own replica, sends "
          "failures and joins as /swarm/events)", choices=("ground", "onboard")),
    FIRST_ROUND_DEADLINE,
    Param("compress_state", True, "-", "with pack_state: the bit grids and the moves go out "
          "deflated (a third of the bytes on the radio); false: as they are"),
)


def load_world(p: dict) -> World:
    """The world of parameter ``scenario`` with the ``seed`` / ``max_steps`` /
    ``decision_order`` / ``min_separation`` overrides (``world_params.scenario_world``)."""
    if p["follow_vehicles"] and not p["wait_for_arrival"]:
        raise ParamError("parameter 'follow_vehicles' needs wait_for_arrival: true (the world "
                         "follows the vehicles at the close of the rounds that wait for them)")
    return scenario_world(p["scenario"], p["seed"], p["max_steps"], p["decision_order"],
                          p["min_separation"])
