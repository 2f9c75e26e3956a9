"""Planner names -> factories, so the CLI, the runners and the nodes pick a policy by name.

A factory is a callable returning a ``Planner`` (keyword arguments pass through), or a string
``"package.module:attribute"`` that is imported only when that planner is made, so heavy
dependencies (torch, an LLM SDK) load only for the policy that needs them::

    register("student", "uav_coverage_core.planners.student:StudentPlanner")
"""
from __future__ import annotations

import importlib
from typing import Callable, Union

from .base import Planner
from .greedy import GreedyPlanner
from .random_planner import RandomPlanner

Factory = Union[Callable[..., Planner], str]

PLANNERS: dict[str, Factory] = {}


def register(name: str, factory: Factory, *, replace: bool = False) -> None:
    """Make ``factory`` available as ``name``. Registering a taken name needs ``replace=True``."""
    if not name or not isinstance(name, str):
        raise ValueError(f"planner name must be a non-empty string, got {name!r}")
    if name in PLANNERS and not replace and PLANNERS[name] != factory:
        raise ValueError(f"planner {name!r} is already registered; pass replace=True to override")
    if isinstance(factory, str) and ":" not in factory:
        raise ValueError(f"lazy factory {factory!r} must look like 'package.module:attribute'")
    PLANNERS[name] = factory


def _resolve(name: str, factory: Factory) -> Callable[..., Planner]:
    if not isinstance(factory, str):
        return factory
    module, _, attr = factory.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"planner {name!r} is unavailable: cannot load {factory} ({e})") from e


def make_planner(name: str, **kwargs) -> Planner:
    """A new planner of the registered ``name``; ``kwargs`` go to its factory."""
    if name not in PLANNERS:
        raise ValueError(f"unknown policy {name!r}; choose one of: {', '.join(planner_names())}")
    planner = _resolve(name, PLANNERS[name])(**kwargs)
    if not isinstance(planner, Planner):
        raise TypeError(f"factory of {name!r} returned {type(planner).__name__}, not a Planner")
    return planner


def planner_names() -> list[str]:
    """The registered names, sorted."""
    return sorted(PLANNERS)


register("greedy", GreedyPlanner)
register("random", RandomPlanner)
register("expert", "uav_coverage_core.planners.expert:ExpertPlanner")
register("sweep", "uav_coverage_core.planners.sweep:SweepPlanner")
register("rollout", "uav_coverage_core.planners.rollout:RolloutPlanner")   # offline teacher
register("student", "uav_coverage_core.planners.student:StudentPlanner")
register("onnx", "uav_coverage_core.planners.student:StudentPlanner")   # the policy node name for the student
