"""Decision latency of the student: ONNX Runtime (1 thread) against the same network in torch
eager (1 thread), in one run, on a real encoded decision at G = 35, N = 8, K = 49.

``run_latency`` returns one dict:
  onnx_ms      median ``session.run`` of the exported model (the planner's session) [ms]
  torch_ms     median forward of the same network (same architecture), torch eager [ms]
  speedup      torch_ms / onnx_ms
  encode_ms    median feature encoding + batching of the decision (numpy, lane plan kept) [ms]
  plan_ms      median time to make a fresh lane plan (once a mission, and per replan) [ms]
  decision_ms  median ``StudentPlanner.score`` (file check, encode, run, map to Q) [ms]
  model        the file timed, or ``"untrained"`` (a fresh export of the default config)
  model_bytes, params, grid, agents, actions, runs, targets (ONNX <= 1.5 ms, >= 2x) and
  versions.

With a model file the torch side is its architecture (``model_config`` metadata) with fresh
weights: latency does not depend on the weights' values. ``latency_suite`` picks the shipped
``models/student.onnx`` when it exists (``uav-coverage bench --suite latency``).
"""
from __future__ import annotations

import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np


def _set_threads() -> None:
    import torch

    torch.set_num_threads(1)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:     # already set once in this process
        pass


def _decision(grid: int = 35, agents: int = 8):
    """A mid-mission state on a G x G grid with ``agents`` UAVs; UAV 0 (r = 3, 49 candidates)
    decides after two claims."""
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
    return snap, 0, claimed


def _median_ms(fn: Callable[[], object], runs: int, warmup: int) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * statistics.median(times)


def run_latency(onnx_path: Optional[str] = None, d: int = 64, runs: int = 300,
                warmup: int = 30, grid: int = 35, agents: int = 8) -> dict:
    """The benchmark as a dict (see the module docstring). ``onnx_path`` None: a fresh,
    untrained export of ``ModelConfig`` with embedding width ``d`` (64: the default config)."""
    _set_threads()
    import onnxruntime
    import torch

    from uav_coverage_core.features.onnx_io import INPUT_NAMES, META_MODEL_CONFIG
    from uav_coverage_core.learning.export import export_onnx
    from uav_coverage_core.learning.model import ModelConfig, StudentNet, count_parameters
    from uav_coverage_core.planners.plan_tracker import PlanTracker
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
        encode_ms = _median_ms(lambda: StudentPlanner.encode_inputs(snap, uav, claimed,
                                                                    planner.plan),
                               runs, warmup)
        # a fresh lane plan: once per mission and per replan (a join, a failure, ...)
        plan_ms = _median_ms(lambda: PlanTracker().costs(snap, uav),
                             max(runs // 20, 3), 1)
        decision_ms = _median_ms(lambda: planner.score(snap, uav, claimed), runs, warmup)
        onnx_ms, torch_ms = statistics.median(o_ms), statistics.median(t_ms)
        return {
            "onnx_ms": round(onnx_ms, 4),
            "model": str(onnx_path) if onnx_path is not None else "untrained",
            "plan_ms": round(plan_ms, 4),
            "torch_ms": round(torch_ms, 4),
            "speedup": round(torch_ms / onnx_ms, 2),
            "encode_ms": round(encode_ms, 4),
            "decision_ms": round(decision_ms, 4),
            "model_bytes": os.path.getsize(path),
            "params": count_parameters(net),
            "d": net.config.d,
            "grid": inputs["spatial"].shape[-1],
            "agents": inputs["agents"].shape[1],
            "actions": len(cells),
            "runs": runs,
            "threads": 1,
            "targets": {"onnx_ms_max": 1.5, "speedup_min": 2.0,
                        "met": bool(onnx_ms <= 1.5 and torch_ms >= 2 * onnx_ms)},
            "versions": {"onnxruntime": onnxruntime.__version__, "torch": torch.__version__,
                         "python": platform.python_version()},
            "cpu": platform.processor() or platform.machine(),
        }




def latency_suite(model: Optional[str | os.PathLike] = None, runs: int = 300,
                  warmup: int = 30) -> dict:
    """``run_latency`` at G = 35, N = 8, K = 49 on ``model`` if given (it must exist), else on
    the shipped ``models/student.onnx`` if present, else on an untrained export of the default
    config (``"model": "untrained"``)."""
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
