"""The decision backend of a policy node: a core planner made by name through
``planners.registry.make_planner``, handed only the options its factory takes."""
from __future__ import annotations

import importlib
import inspect
import os

from uav_coverage_core.planners import registry
from uav_coverage_core.planners.base import Planner
from uav_coverage_core.planners.progress_guard import STALL_STEPS
from uav_coverage_core.swarm_rules import MODEL_FILE, choose_model

# node parameter -> the factory keyword it is offered as (to a factory that takes that keyword)
OPTIONAL_KWARGS = {"model_path": "model_path", "ort_threads": "intra_op_threads",
                   "seed": "seed", "progress_guard_steps": "progress_guard_steps"}


def _factory(name: str):
    factory = registry.PLANNERS.get(name)
    if isinstance(factory, str):
        module, _, attr = factory.partition(":")
        factory = getattr(importlib.import_module(module), attr)
    return factory




def installed_model() -> str:
    """The student installed with this package (``share/uav_policy_node/models/student.onnx``,
    found through the ament index, whatever the working directory); "" when not installed."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        path = os.path.join(get_package_share_directory("uav_policy_node"), MODEL_FILE)
    except PackageNotFoundError:
        return ""
    return path if os.path.isfile(path) else ""


def make_backend(name: str, *, model_path: str = "", ort_threads: int = 1,
                 seed: int = 0, progress_guard_steps: int = STALL_STEPS) -> Planner:
    """A planner for backend ``name``; ValueError naming the parameter (``backend``, or
    ``model_path`` for a model file that is missing, corrupt or of another version) when it
    is unknown or cannot load, or when a learned model's first decision is not finite or out
    of range (``runner.student_probe``): the node logs that one line and exits 2. ``model_path`` and
    ``ort_threads`` (ONNX Runtime intra-op threads, spinning off; the student's keyword is
    ``intra_op_threads``) and ``progress_guard_steps`` (``planners.progress_guard``) go to
    factories that take them; the file is
    ``swarm_rules.choose_model(model_path, installed_model())``: an empty ``model_path`` is
    ``$UAV_COVERAGE_STUDENT_MODEL`` if set, else the installed student, else the checkout's;
    ``reset(seed)`` starts seeded planners."""
    if name not in registry.PLANNERS:
        raise ValueError(f"parameter 'backend' = {name!r} is unknown; choose one of: "
                         f"{', '.join(registry.planner_names())}")
    offered = {OPTIONAL_KWARGS["model_path"]: model_path,
               OPTIONAL_KWARGS["ort_threads"]: ort_threads, OPTIONAL_KWARGS["seed"]: seed,
               OPTIONAL_KWARGS["progress_guard_steps"]: progress_guard_steps}
    try:
        params = inspect.signature(_factory(name)).parameters
    except (TypeError, ValueError, ImportError, AttributeError):
        params = {}
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    if "model_path" in params or takes_any:
        model_path = offered["model_path"] = str(choose_model(model_path, installed_model()))
    kwargs = {k: v for k, v in offered.items()
              if (k in params or takes_any) and not (k == "model_path" and not v)}
    try:
        planner = registry.make_planner(name, **kwargs)
    except (ValueError, TypeError, OSError, ImportError, RuntimeError) as e:
        # RuntimeError: StudentModelError (a missing, corrupt or wrong-version model file)
        text = (str(e).strip().splitlines() or [repr(e)])[0]
        if isinstance(e, RuntimeError) and model_path:
            raise ValueError(f"parameter 'model_path' = {model_path!r}: {text}") from None
        raise ValueError(f"parameter 'backend' = {name!r} cannot start: {text}") from None
    if hasattr(planner, "q_values"):     # a learned backend: its first decision, tried now
        from uav_coverage_core.planners.student_probe import first_decision_problem

        problem = first_decision_problem(planner)
        if problem:
            raise ValueError(f"parameter 'model_path' = "
                             f"{str(getattr(planner, 'model_path', model_path))!r}: {problem}")
    planner.reset(seed)
    return planner
