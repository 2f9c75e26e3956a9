"""Scenarios: the data model, YAML files with validation, the random generator (Table II) and
the paper's Table III configurations."""
from .generator import TABLE2_RADII, TABLE2_SIDES, TABLE2_THRESHOLD, TABLE2_UAVS, random_scenario
from .loader import ScenarioError, load_scenario, save_scenario, scenario_from_dict
from .model import ON_FAILURE_CHOICES, Cell, DynamicObstacles, Event, Scenario, UavSpec
from .table3 import TABLE3, Table3Row, table3_scenarios

__all__ = ["TABLE2_RADII", "TABLE2_SIDES", "TABLE2_THRESHOLD", "TABLE2_UAVS", "random_scenario",
           "ScenarioError", "load_scenario", "save_scenario", "scenario_from_dict",
           "ON_FAILURE_CHOICES", "Cell", "DynamicObstacles", "Event", "Scenario", "UavSpec",
           "TABLE3", "Table3Row", "table3_scenarios"]
