"""``uav-coverage bench --suite perf``: how fast the parts are, as one table in REPORT.md.

- World steps per second [swarm steps/s] for 8 UAVs on 50x50, with and without dynamic
  obstacles, and the greedy team decision [ms] (``bench.world_speed``).
- The student's decision time [ms]: ONNX Runtime against torch eager in the same run, one
  thread each, at G = 35, N = 8, K = 49 (``bench.latency``; an untrained export of the default
  config when no model is shipped: latency does not depend on the weights).
- The ROS round time [ms] for 1, 2, 4 and 8 greedy policy nodes: ``run_size`` of
  ``benchmarks/bench_ros_round.py`` (real nodes in separate processes, LOCALHOST discovery),
  run only when that script exists and the colcon workspace is built; otherwise the rows say
  "not run" and why.
"""
from __future__ import annotations

import importlib.util
import json
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional

from .common import fmt, markdown_table, repo_root
from .latency import LARGE_DECISION_MS_MAX

ROS_SIZES = (1, 2, 4, 8)


def _ros_round_module():
    """``(module, None)`` for benchmarks/bench_ros_round.py, or ``(None, reason)``."""
    script = repo_root() / "benchmarks" / "bench_ros_round.py"
    if not script.is_file():
        return None, f"{script} not found"
    try:
        from uav_coverage_core.workspace import find_workspace_root, installed_packages

        root = find_workspace_root(repo_root())
        have = set(installed_packages(root))
    except Exception as e:  # WorkspaceError, or an unreadable install tree
        return None, f"the colcon workspace is not built ({e}); run `make setup`"
    need = {"uav_coverage_msgs", "uav_coverage_ros", "uav_coverage_sim", "uav_policy_node"}
    if not need <= have:
        return None, (f"the workspace lacks {', '.join(sorted(need - have))} in install/; "
                      "run `make setup`")
    try:
        spec = importlib.util.spec_from_file_location("bench_ros_round", script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except Exception as e:
        return None, f"cannot load {script.name}: {type(e).__name__}: {e}"
    if not hasattr(module, "run_size"):
        return None, f"{script.name} has no run_size()"
    return module, None


def ros_rounds(sizes=ROS_SIZES, steps: int = 60, say: Callable[[str], None] = print) -> dict:
    """{size: result dict | {"not_run": reason}} for every size."""
    module, reason = _ros_round_module()
    if module is None:
        return {n: {"not_run": reason} for n in sizes}
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench_ros_") as tmp:
        for n in sizes:
            say(f"ROS round: {n} policy node(s), {steps} rounds ...")
            try:
                out[n] = module.run_size(n, steps, Path(tmp))
            except Exception as e:   # a node that does not start: say so, keep going
                out[n] = {"not_run": f"failed: {type(e).__name__}: {str(e)[:200]}"}
    return out


def run_perf(out_dir: str | Path, *, model: Optional[str] = None, quick: bool = False,
             ros: bool = True, ros_steps: int = 60,
             say: Callable[[str], None] = print) -> dict:
    """Run the perf suite, write ``out_dir/REPORT.md`` and ``perf.json``; returns the data."""
    from .latency import latency_suite
    from .world_speed import world_speed

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    say("world steps and greedy decisions ...")
    world = world_speed(steps=300 if quick else 2000, seeds=1 if quick else 4)
    say("student decision time, ONNX Runtime vs torch ...")
    latency = latency_suite(model, runs=60 if quick else 300, warmup=10 if quick else 30)
    if ros:
        rounds = ros_rounds(ROS_SIZES, 20 if quick else ros_steps, say)
    else:
        rounds = {n: {"not_run": "--no-ros given"} for n in ROS_SIZES}
    data = {"world": world, "latency": latency, "ros_round": {str(k): v for k, v in rounds.items()},
            "quick": quick, "wall_s": time.perf_counter() - t0}
    (out / "perf.json").write_text(json.dumps(data, indent=1) + "\n")
    text = perf_report(data)
    (out / "REPORT.md").write_text(text)
    say(text)
    return data


def perf_report(data: dict) -> str:
    """REPORT.md of the perf suite: one table, then notes."""
    w, lat = data["world"], data["latency"]
    ok = {True: "met", False: "MISSED"}
    rows = [
        ["world step, 8 UAVs on 50x50, static",
         f"{w['world_static']['steps_per_s']:,.0f} swarm steps/s",
         f">= {w['targets']['steps_per_s_min']:,.0f}", ok[w["met"]["world_static"]], ""],
        ["world step, 8 UAVs on 50x50, dynamic obstacles",
         f"{w['world_dynamic']['steps_per_s']:,.0f} swarm steps/s",
         f">= {w['targets']['steps_per_s_min']:,.0f}", ok[w["met"]["world_dynamic"]], ""],
        ["greedy team decision, 8 UAVs on 50x50 (median)",
         f"{w['greedy_decision']['median_ms']:.2f} ms",
         f"<= {w['targets']['greedy_median_ms_max']:g} ms", ok[w["met"]["greedy_decision"]],
         f"p95 {w['greedy_decision']['p95_ms']:.2f} ms"],
        [f"student network, ONNX Runtime 1 thread (median; G={lat['grid']}, N={lat['agents']}, "
         f"K={lat['actions']})", f"{lat['onnx_ms']:.3f} ms", "<= 1.5 ms",
         ok[lat["onnx_ms"] <= 1.5], f"model: {lat.get('model', '?')}"],
        ["same network, torch eager 1 thread (median)", f"{lat['torch_ms']:.3f} ms",
         ">= 2x ONNX", ok[lat["torch_ms"] >= 2 * lat["onnx_ms"]],
         f"{fmt(lat['speedup'], 2)}x the ONNX time"],
        ["student decision: plan update, encoding, network (median)",
         f"{lat['decision_ms']:.3f} ms", "<= 1.5 ms", ok[lat["decision_ms"] <= 1.5],
         f"encoding {lat['encode_ms']:.3f} ms, plan update "
         f"{lat.get('plan_update_ms', float('nan')):.3f} ms"],
    ]
    big = lat.get("large")
    if big:
        rows.append([f"student decision at G={big['grid']}, N={big['agents']} (median)",
                     f"{big['decision_ms']:.3f} ms", f"<= {LARGE_DECISION_MS_MAX:g} ms",
                     ok[big["decision_ms"] <= LARGE_DECISION_MS_MAX],
                     f"network {big['onnx_ms']:.3f} ms, encoding {big['encode_ms']:.3f} ms, "
                     f"a fresh lane plan {big['plan_ms']:.1f} ms"])
    for n, r in data["ros_round"].items():
        name = f"ROS round, {n} greedy policy node(s) (median)"
        if "not_run" in r:
            rows.append([name, "not run", "-", "-", r["not_run"]])
            continue
        eight = str(n) == "8"
        rows.append([name, f"{r['round_median_ms']:.2f} ms",
                     "<= 50 ms" if eight else "-",
                     ok[r["round_median_ms"] <= 50.0] if eight else "-",
                     f"p95 {r['round_p95_ms']:.2f} ms; chaining overhead "
                     f"{r['overhead_per_uav_ms']:.2f} ms/UAV (target <= 2: "
                     f"{ok[r['overhead_per_uav_ms'] <= 2.0]}); {r['rounds']} rounds"])
    model = lat.get("model", "?")
    notes = [f"- student model timed: `{model}`" + (f" ({lat['note']})" if lat.get("note") else ""),
             f"- model file {lat['model_bytes'] / 1e6:.2f} MB, {lat['params']:,} parameters; "
             f"speed-up of ONNX over torch: {fmt(lat['speedup'], 2)}x",
             f"- versions: {json.dumps(lat.get('versions', {}))}",
             f"- {'quick run (fewer steps and calls); ' if data.get('quick') else ''}"
             f"suite wall time {data['wall_s']:.0f} s"]
    return ("# Performance\n\n"
            + markdown_table(["measurement", "value", "target", "status", "notes"], rows)
            + "\n\n" + "\n".join(notes) + "\n")
