"""Decision-makers behind one interface: planners score candidate moves, ``decide_team`` chains
the UAVs' decisions, and the registry makes a planner by name."""
from .base import ActionValues, Decision, Planner, blocked_cells, choose, decide_one, decide_team
from .greedy import GreedyPlanner
from .random_planner import RandomPlanner
from .registry import PLANNERS, make_planner, planner_names, register

__all__ = ["ActionValues", "Decision", "Planner", "blocked_cells", "choose", "decide_one",
           "decide_team", "GreedyPlanner", "RandomPlanner", "PLANNERS", "make_planner",
           "planner_names", "register"]
