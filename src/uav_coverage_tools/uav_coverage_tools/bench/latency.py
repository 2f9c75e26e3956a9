"""Decision latency of the student: ONNX Runtime (1 thread) against the same network in torch
eager (1 thread), in one run, on a real encoded decision at G = 35, N = 8, K = 49, and the
whole decision again at G = 64, N = 12 (``large``). Every timed call decides on a fresh copy of
its snapshot, as a drone gets one each step: the move-graph distance field of that step
(``Snapshot.cover_steps``) is computed inside the time.

``run_latency`` returns one dict:
  onnx_ms         median run of the exported model by the planner (``q_values``: its two
                  parts when split, ``features.onnx_split``) [ms]
  torch_ms        median forward of the same network (same architecture), torch eager [ms]
  speedup         torch_ms / onnx_ms
  encode_ms       median feature encoding + batching of the decision (numpy, lane plan kept
                  and already advanced to the step) [ms]
  plan_update_ms  median advance of the kept lane plan to the next step's snapshot and the
                  candidates' plan costs (no new plan) [ms]
  plan_ms         median time to make a fresh lane plan (once a mission, and per replan) [ms]
  decision_ms     median ``StudentPlanner.score`` on the next step's snapshot with the plan of
                  the step before: file check, plan update, encode, run, map to Q [ms]
  replanned       True if that next step made a new plan (then decision_ms holds a plan_ms)
  prepare_ms      median ``StudentPlanner.prepare`` on that snapshot: the claim-free part a
                  chained policy node does while it waits for the UAVs ahead (plan update,
                  spatial maps, the network's conv part when it is split) [ms]
  after_prepare_ms  median ``score`` after that ``prepare``: what is left once the claims are
                  in (encoding, the network's head, map to Q) [ms]
  large           the same figures but torch's at G = 64, N = 12 (``grid``, ``agents``,
                  ``actions``, onnx_ms, encode_ms, plan_update_ms, plan_ms, decision_ms,
                  prepare_ms, after_prepare_ms)
  model           the file timed, or ``"untrained"`` (a fresh export of the default config)
  model_bytes, params, grid, agents, actions, runs, targets (ONNX <= 1.5 ms, >= 2x; the
  whole decision <= 1.5 ms at G = 35 and <= 1.0 ms at G = 64) and versions.

With a model file the torch side is its architecture (``model_config`` metadata) with fresh
weights: latency does not depend on the weights' values. ``latency_suite`` picks the shipped
``models/student.onnx`` when it exists (``uav-coverage bench --suite latency``).
"""
from __future__ import annotations

import copy
import dataclasses
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

DECISION_MS_MAX = 1.5        # the whole decision at G = 35, N = 8 (issue 14)
LARGE_DECISION_MS_MAX = 1.0  # the whole decision at G = 64, N = 12 (issue 21)
LARGE = (64, 12)


def _set_threads() -> None:
    import torch

    torch.set_num_threads(1)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:     # already set once in this process
        pass


def _decision(grid: int = 35, agents: int = 8, next_step: bool = False):
    """A mid-mission state on a G x G grid with ``agents`` UAVs; UAV 0 (r = 3, 49 candidates)
    decides after two claims. ``next_step``: also the snapshot one step later, every UAV
    that can reach its lane plan's next waypoint in one move having moved there, the others
    stayed (a plan follower: the plan is kept)."""
    from uav_coverage_core.planners.plan_tracker import PlanTracker
    from uav_coverage_core.scenario.model import Scenario, UavSpec
    from uav_coverage_core.world.world import World

    starts = [(grid // 2, grid // 2)] + [(4 + 4 * i, 4 + (7 * i) % (grid - 8))
                                         for i in range(agents - 1)]
    uavs = tuple(UavSpec(i, 3 if i == 0 else 1 + i % 3, starts[i]) for i in range(agents))
    world = World(Scenario("latency", 0, grid, grid, uavs, max_steps=50))
    rng = np.random.default_rng(0)
    for _ in range(6):
        world.apply({i: world.actions(i)[int(rng.integers(len(world.actions(i))))]
                     for i in world.decision_order() if i != 0})
    snap = world.snapshot()
    claimed = {i: snap.agent(i).cell for i in snap.order[1:3]}
    if not next_step:
        return snap, 0, claimed
    plan = PlanTracker()
    moves = {}
    for i in snap.order:
        cells, costs = snap.actions(i), plan.costs(snap, i)
        moves[i] = cells[int(np.argmin(costs))] if costs.min() == 0 else snap.agent(i).cell
    world.apply(moves)
    later = world.snapshot()
    return snap, 0, claimed, later, {i: later.agent(i).cell for i in later.order[1:3]}


def _median_ms(fn: Callable[[], object], runs: int, warmup: int,
               setup: Optional[Callable[[], object]] = None) -> float:
    """Median wall time [ms] of ``fn``; ``setup`` (untimed) runs before each call."""
    for _ in range(warmup):
        if setup is not None:
            setup()
        fn()
    times = []
    for _ in range(runs):
        if setup is not None:
            setup()
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * statistics.median(times)


def _whole_decision(planner, grid: int, agents: int, runs: int, warmup: int) -> dict:
    """encode_ms, plan_update_ms, plan_ms, decision_ms and replanned of ``planner`` at G x G
    with N UAVs (see the module docstring)."""
    from uav_coverage_core.planners.plan_tracker import PlanTracker
    from uav_coverage_core.planners.student import StudentPlanner

    snap, uav, claimed, later, later_claimed = _decision(grid, agents, next_step=True)
    planner.reset()
    planner.score(snap, uav, claimed)         # the plan of the step before, kept
    kept = copy.deepcopy(planner.plan)
    made = kept.plans_made
    box = {}

    def fresh_snaps():                        # no distance field kept from the run before
        box["snap"], box["later"] = dataclasses.replace(snap), dataclasses.replace(later)

    encode_ms = _median_ms(lambda: StudentPlanner.encode_inputs(box["snap"], uav, claimed,
                                                                planner.plan), runs, warmup,
                           fresh_snaps)

    def fresh_plan():
        box["plan"] = copy.deepcopy(kept)
        fresh_snaps()

    plan_update_ms = _median_ms(lambda: box["plan"].costs(box["later"], uav), runs, warmup,
                                fresh_plan)
    replanned = box["plan"].plans_made != made

    def fresh_planner():
        planner.plan = copy.deepcopy(kept)
        fresh_snaps()

    decision_ms = _median_ms(lambda: planner.score(box["later"], uav, later_claimed), runs,
                             warmup, fresh_planner)
    prepare_ms = _median_ms(lambda: planner.prepare(box["later"], uav), runs, warmup,
                            fresh_planner)

    def prepared_planner():
        fresh_planner()
        planner.prepare(box["later"], uav)

    after_ms = _median_ms(lambda: planner.score(box["later"], uav, later_claimed), runs,
                          warmup, prepared_planner)
    # a fresh lane plan: once per mission and per replan (a join, a failure, ...)
    kind = kept.plan_kind                     # the model's own lane plan
    plan_ms = _median_ms(lambda: PlanTracker(kind).costs(dataclasses.replace(snap), uav),
                         max(runs // 20, 3), 1)
    return {"encode_ms": round(encode_ms, 4), "plan_update_ms": round(plan_update_ms, 4),
            "plan_ms": round(plan_ms, 4), "decision_ms": round(decision_ms, 4),
            "prepare_ms": round(prepare_ms, 4), "after_prepare_ms": round(after_ms, 4),
            "replanned": bool(replanned), "actions": len(snap.actions(uav))}


def run_latency(onnx_path: Optional[str] = None, d: int = 64, runs: int = 300,
                warmup: int = 30, grid: int = 35, agents: int = 8,
                large: Optional[tuple[int, int]] = LARGE) -> dict:
    """The benchmark as a dict (see the module docstring). ``onnx_path`` None: a fresh,
    untrained export of ``ModelConfig`` with embedding width ``d`` (64: the default config).
    ``large``: (G, N) of the second case, None to skip it."""
    _set_threads()
    import onnxruntime
    import torch

    from uav_coverage_core.features.onnx_io import INPUT_NAMES, META_MODEL_CONFIG
    from uav_coverage_tools.learning.export import export_onnx
    from uav_coverage_tools.learning.model import ModelConfig, StudentNet, count_parameters
    from uav_coverage_core.planners.student import StudentPlanner

    snap, uav, claimed = _decision(grid, agents)
    with tempfile.TemporaryDirectory() as tmp:
        torch.manual_seed(0)
        if onnx_path is None:
            net = StudentNet(ModelConfig(d=d, head_hidden=(2 * d, d, d // 2))).eval()
            path = export_onnx(net, Path(tmp) / "student.onnx", {"benchmark": True})
            planner = StudentPlanner(path)
        else:
            planner = StudentPlanner(onnx_path)
            path = Path(onnx_path)
            cfg = ModelConfig.from_dict(json.loads(planner.metadata[META_MODEL_CONFIG]))
            net = StudentNet(cfg).eval()
        inputs, cells = StudentPlanner.encode_inputs(snap, uav, claimed)
        tensors = [torch.from_numpy(inputs[n]) for n in INPUT_NAMES]

        def torch_call():
            with torch.inference_mode():
                return net(*tensors)

        def onnx_call():
            return planner.q_values(inputs)

        # interleave the two in blocks so drift on a shared machine hits both alike
        blocks = 5
        t_ms, o_ms = [], []
        for _ in range(blocks):
            t_ms.append(_median_ms(torch_call, max(runs // blocks, 1), warmup))
            o_ms.append(_median_ms(onnx_call, max(runs // blocks, 1), warmup))
        whole = _whole_decision(planner, grid, agents, runs, warmup)
        onnx_ms, torch_ms = statistics.median(o_ms), statistics.median(t_ms)
        big = None
        if large is not None:
            bsnap, buav, bclaimed = _decision(*large)
            binputs, _ = StudentPlanner.encode_inputs(bsnap, buav, bclaimed)
            big_runs = max(runs // 3, 5)
            big = {"grid": binputs["spatial"].shape[-1], "agents": binputs["agents"].shape[1],
                   "onnx_ms": round(_median_ms(lambda: planner.q_values(binputs), big_runs,
                                               max(warmup // 3, 2)), 4),
                   **_whole_decision(planner, *large, big_runs, max(warmup // 3, 2))}
        met = bool(onnx_ms <= 1.5 and torch_ms >= 2 * onnx_ms)
        out = {
            "onnx_ms": round(onnx_ms, 4),
            "model": str(onnx_path) if onnx_path is not None else "untrained",
            "torch_ms": round(torch_ms, 4),
            "speedup": round(torch_ms / onnx_ms, 2),
            **{k: v for k, v in whole.items() if k != "actions"},
            "model_bytes": os.path.getsize(path),
            "params": count_parameters(net),
            "d": net.config.d,
            "grid": inputs["spatial"].shape[-1],
            "agents": inputs["agents"].shape[1],
            "actions": len(cells),
            "runs": runs,
            "threads": 1,
            "targets": {"onnx_ms_max": 1.5, "speedup_min": 2.0, "met": met,
                        "decision_ms_max": DECISION_MS_MAX,
                        "decision_met": bool(whole["decision_ms"] <= DECISION_MS_MAX)},
            "versions": {"onnxruntime": onnxruntime.__version__, "torch": torch.__version__,
                         "python": platform.python_version()},
            "cpu": platform.processor() or platform.machine(),
        }
        if big is not None:
            out["large"] = big
            out["targets"].update({"large_decision_ms_max": LARGE_DECISION_MS_MAX,
                                   "large_decision_met": bool(
                                       big["decision_ms"] <= LARGE_DECISION_MS_MAX)})
        return out


def latency_suite(model: Optional[str | os.PathLike] = None, runs: int = 300,
                  warmup: int = 30) -> dict:
    """``run_latency`` at G = 35, N = 8, K = 49 and G = 60, N = 12 on ``model`` if given (it
    must exist), else on the shipped ``models/student.onnx`` if present, else on an untrained
    export of the default config (``"model": "untrained"``)."""
    from .common import default_model

    if model is not None:
        path = Path(model)
        if not path.is_file():
            raise FileNotFoundError(f"student model {path} not found (--model needs an "
                                    "existing .onnx file)")
    else:
        path = default_model()
        path = path if path.is_file() else None
    out = run_latency(str(path) if path is not None else None, runs=runs, warmup=warmup)
    if path is None:
        out["note"] = (f"no shipped model at {default_model()}: timed an untrained export of "
                       "the default config (latency does not depend on the weights)")
    return out
