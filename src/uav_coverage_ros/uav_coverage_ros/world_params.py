"""The parameters of onboard coordination that a world replica is built from, and the world
they load: a policy node (and the ground observer) starts its replica from the same scenario
file and overrides as the simulator's ``World`` (``uav_coverage_sim.sim_params``)."""
from __future__ import annotations

from pathlib import Path

from uav_coverage_core.planners.waves import RULES
from uav_coverage_core.swarm_rules import DEADLINE_RANGE_S, FIRST_ROUND_DEADLINE_S, SIM_DEADLINE_S
from uav_coverage_core.world.world import World

from .params import Param, ParamError

COORDINATION = ("ground", "onboard")
# the simulator's, the observer's and every onboard drone's: one parameter, one meaning
FIRST_ROUND_DEADLINE = Param(
    "first_round_deadline_s", FIRST_ROUND_DEADLINE_S, "s", "the mission's first round waits "
    "this long for an intent instead of the round's deadline (cold first decisions, a first "
    "state or intent resent on a lossy link); the simulator's later rounds too while no intent "
    "at all came", *DEADLINE_RANGE_S)

PARAMS = (
    Param("coordination", "ground", "-", "ground: the simulator node runs every round and "
          "the node decides on its /swarm/state; onboard: the node keeps a replica of the "
          "world (scenario, world_seed) and applies every round itself from the swarm's "
          "intents (uav_coverage_core.consensus)", choices=COORDINATION),
    Param("scenario", "", "path", "onboard: the scenario YAML file the swarm flies"),
    Param("world_seed", -1, "-", "onboard: seed of starts and dynamic obstacles; -1: the "
          "scenario's (the simulator's seed)", -1, 2**31 - 1),
    Param("max_steps", -1, "steps", "onboard: stop after this many steps; -1: the "
          "scenario's", -1, 10**6),
    Param("round_deadline_s", SIM_DEADLINE_S, "s", "onboard: how long a round waits for the "
          "next intent before the UAVs without one stay (the simulator's intent_deadline_s)",
          *DEADLINE_RANGE_S),
    FIRST_ROUND_DEADLINE,
    Param("max_retries", 2, "-", "onboard: re-decisions of a UAV whose intent broke a rule, "
          "per round; then it stays", 0, 10),
    Param("chaining", "waves", "-", "onboard: strict or waves (the simulator's chaining)",
          choices=("strict", "waves")),
    Param("wave_rule", "greedy", "-", "onboard: the waves' reach rule (the simulator's)",
          choices=RULES),
)


def scenario_world(path: str, seed: int = -1, max_steps: int = -1, decision_order: str = "",
                   min_separation: float = -1.0, needed_for: str = "") -> World:
    """The world of scenario file ``path`` with a node's overrides (negative or empty: the
    scenario's; ``Scenario.with_overrides``): the simulator's world and every onboard replica
    are made here. ParamError naming parameter ``scenario``."""
    from uav_coverage_core.scenario.loader import load_scenario

    if not path:
        raise ParamError(f"parameter 'scenario' is required{needed_for}: the path of a "
                         "scenario YAML file")
    if not Path(path).is_file():
        raise ParamError(f"parameter 'scenario': no such file {path}")
    try:
        scenario = load_scenario(path)
    except ValueError as e:
        raise ParamError(f"parameter 'scenario' ({path}) does not validate: {e}") from None
    return World(scenario.with_overrides(
        seed=seed if seed >= 0 else None, max_steps=max_steps if max_steps > 0 else None,
        decision_order=decision_order or None,
        min_separation=min_separation if min_separation >= 0 else None))


def load_world(p: dict, min_separation: float = -1.0) -> World:
    """The replica's world: parameter ``scenario`` with the ``world_seed`` / ``max_steps`` /
    ``min_separation`` overrides; ParamError naming the parameter."""
    return scenario_world(p["scenario"], p["world_seed"], p["max_steps"],
                          min_separation=min_separation,
                          needed_for=" with coordination:=onboard (the world every drone flies)")
