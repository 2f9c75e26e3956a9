"""What the benchmark suites share: the methods, one mission flown as a picklable job, a
process pool with a progress bar, and the statistics.

A *method* is a name the report uses (``teacher``, ``student``, ``leave_out_4``, ``greedy``,
``sweep``, ...) mapped to a planner: registry planners by name, students by their ONNX file.
Jobs are plain dicts, so a pool of worker processes can fly them; every worker keeps one
planner per method (a student's ONNX session is loaded once per process).

Steps [steps] are the first t with C(t) >= tau; a mission that missed tau counts as its
``max_steps`` in means (``steps_counted``) and is also counted as missed.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Optional

import numpy as np

from uav_coverage_core.scenario.model import Scenario
from uav_coverage_core.swarm_rules import checkout_model

TEACHER = "teacher"


@dataclass(frozen=True)
class Method:
    """A decision-maker in the report: ``planner`` is a registry name (``expert``, ``greedy``,
    ``sweep``, ...) or ``onnx`` with ``model`` the student's file."""

    name: str
    planner: str
    model: Optional[str] = None
    label: str = ""

    @property
    def title(self) -> str:
        return self.label or self.name


def baseline_methods() -> list[Method]:
    """The teacher (the built-in expert) and the two baselines."""
    return [Method(TEACHER, "expert", label="teacher (expert)"),
            Method("greedy", "greedy", label="frontier greedy"),
            Method("sweep", "sweep", label="partition + sweep")]


def repo_root() -> Path:
    """The source checkout holding this package (``.../src/uav_coverage_core/...``)."""
    return Path(__file__).resolve().parents[4]


def default_model() -> Path:
    """``models/student.onnx``: in the working directory if there, else in the checkout."""
    return checkout_model()


# ------------------------------------------------------------------- flying one job
_PLANNERS: dict = {}


def make_method_planner(method: Method):
    """A planner for ``method``, cached per process."""
    key = (method.planner, method.model)
    planner = _PLANNERS.get(key)
    if planner is None:
        if method.planner == "onnx":
            from uav_coverage_core.planners.student import StudentPlanner

            planner = StudentPlanner(method.model, intra_op_threads=1, watch=False)
        else:
            from uav_coverage_core.planners.registry import make_planner

            planner = make_planner(method.planner)
        _PLANNERS[key] = planner
    return planner


def job(method: Method, scenario: Scenario, group: str, *, keep_paths: bool = False,
        keep_maps: bool = False, **tags) -> dict:
    """A mission to fly: ``group`` names the experiment, ``tags`` are copied to the result;
    ``keep_paths`` returns the trajectories and final map, ``keep_maps`` also the covered
    mask at every step (for figures)."""
    return {"method": method, "scenario": scenario, "group": group, "keep_paths": keep_paths,
            "keep_maps": keep_maps, "tags": tags}


def fly(spec: dict) -> dict:
    """Fly one job headless; returns plain data (see ``job``)."""
    from ..runner.headless import audit, decision_stats, run_mission, trajectories

    method: Method = spec["method"]
    scenario: Scenario = spec["scenario"]
    planner = make_method_planner(method)
    maps: list[np.ndarray] = []
    on_decide = None
    if spec["keep_maps"]:
        def on_decide(world, snap, decisions):
            maps.append(snap.covered.copy())
    result = run_mission(scenario, planner, on_decide=on_decide)
    world = result.world
    steps = world.steps_to_threshold()
    out = {
        "group": spec["group"], "method": method.name, "scenario": scenario.name,
        "seed": scenario.seed, **spec["tags"],
        "steps": steps, "reached": steps is not None,
        "steps_counted": steps if steps is not None else scenario.max_steps,
        "max_steps": scenario.max_steps, "steps_run": world.step,
        "lower_bound": world.lower_bound(),
        "area_bound": world.area_bound(),
        "final_coverage": float(world.coverage_history[-1]),
        "coverage": [float(c) for c in world.coverage_history],
        "violations": int(sum(audit(result).values())),
        "decision_ms": decision_stats([r.decision_s for r in result.records])["median_ms"],
        "events_log": [dict(e) for e in world.events_log],
    }
    if spec["keep_paths"] or spec["keep_maps"]:
        out["trajectories"] = trajectories(result.positions, result.records)
        out["grid"] = (scenario.width, scenario.height)
        out["static"] = world.static.copy()
        out["obstacles"] = world.obstacles.copy()
        out["covered_final"] = world.covered.copy()
        out["radii"] = {str(u.id): u.radius for u in world.uavs.values()}
    if spec["keep_maps"]:
        maps.append(world.covered.copy())
        out["covered_at"] = maps            # covered_at[t]: the covered mask at step t
    return out


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def run_jobs(jobs: list[dict], workers: int = 2, desc: str = "missions",
             progress: bool = True) -> list[dict]:
    """Fly every job on ``workers`` processes (1: in this process) with a tqdm bar on
    stderr; results come back in the order of ``jobs``."""
    if not jobs:
        return []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc=desc, unit="mission", file=sys.stderr,
                   dynamic_ncols=True, leave=True)
    results: list[Optional[dict]] = [None] * len(jobs)
    try:
        if workers <= 1:
            for i, spec in enumerate(jobs):
                results[i] = fly(spec)
                if bar:
                    bar.update(1)
        else:
            ctx = multiprocessing.get_context("fork" if sys.platform != "win32" else "spawn")
            with ctx.Pool(workers, initializer=_worker_init) as pool:
                for i, res in pool.imap_unordered(_indexed, list(enumerate(jobs)), chunksize=1):
                    results[i] = res
                    if bar:
                        bar.update(1)
    finally:
        if bar:
            bar.close()
    return results  # type: ignore[return-value]


def _indexed(item: tuple[int, dict]) -> tuple[int, dict]:
    spec = item[1]
    try:
        return item[0], fly(spec)
    except Exception as e:   # name the mission: a worker's traceback alone does not
        raise RuntimeError(f"mission {spec['scenario'].name} flown by {spec['method'].name} "
                           f"failed: {type(e).__name__}: {e}") from None


# ------------------------------------------------------------------------ statistics
def geomean(values: Iterable[float]) -> float:
    """Geometric mean of positive values (nan for none)."""
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return float("nan")
    return float(math.exp(np.mean(np.log(np.maximum(v, 1e-12)))))


def select(results: list[dict], **where) -> list[dict]:
    """The results whose fields equal every ``where`` item."""
    return [r for r in results if all(r.get(k) == v for k, v in where.items())]


def mean_steps(results: list[dict]) -> float:
    """Mean of ``steps_counted`` (missed runs at their max_steps); nan for none."""
    return float(np.mean([r["steps_counted"] for r in results])) if results else float("nan")


def fmt(value: Optional[float], digits: int = 1) -> str:
    """A number for a Markdown table ('-' for None or nan)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.{digits}f}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


Printer = Callable[[str], None]
