"""The decision backend of a policy node: a core planner made by name through
``planners.registry.make_planner``, handed only the options its factory takes."""
from __future__ import annotations

import importlib
import inspect

from uav_coverage_core.planners import registry
from uav_coverage_core.planners.base import Planner

# parameter name -> value, offered to a factory that accepts a keyword of that name
OPTIONAL_KWARGS = ("model_path", "ort_threads", "seed")


def _factory(name: str):
    factory = registry.PLANNERS.get(name)
    if isinstance(factory, str):
        module, _, attr = factory.partition(":")
        factory = getattr(importlib.import_module(module), attr)
    return factory


def make_backend(name: str, *, model_path: str = "", ort_threads: int = 1,
                 seed: int = 0) -> Planner:
    """A planner for backend ``name``; ValueError naming the backend when it is unknown or
    cannot load. ``model_path`` and ``ort_threads`` (ONNX Runtime intra-op threads, spinning
    off) go to factories that take them; ``reset(seed)`` starts seeded planners."""
    if name not in registry.PLANNERS:
        raise ValueError(f"parameter 'backend' = {name!r} is unknown; choose one of: "
                         f"{', '.join(registry.planner_names())}")
    offered = {"model_path": model_path, "ort_threads": ort_threads, "seed": seed}
    try:
        params = inspect.signature(_factory(name)).parameters
    except (TypeError, ValueError, ImportError, AttributeError):
        params = {}
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    kwargs = {k: v for k, v in offered.items()
              if (k in params or takes_any) and not (k == "model_path" and not v)}
    try:
        planner = registry.make_planner(name, **kwargs)
    except (ValueError, TypeError, OSError, ImportError) as e:
        raise ValueError(f"backend {name!r} cannot start: {e}") from None
    planner.reset(seed)
    return planner
