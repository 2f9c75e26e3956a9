"""Expert against the frontier greedy and the area lower bound on the paper's Table III.

Every row of Table III is flown headless (``runner.headless.run_mission``) from ``--starts``
random starts (seeds 0..starts-1, no obstacles) by the greedy and by the expert planner. Per
row it prints the mean steps to the threshold of the lower bound (``World.lower_bound``), of
greedy and of the expert, the missions that missed the threshold (counted at ``max_steps``),
and at the end the geometric means over all missions of expert/greedy and expert/lower bound
with their targets (<= 0.85 and <= 1.6), and the team decision time [ms] of each planner.

``--model PATH`` also flies a student (ONNX) and ``--feature-bound`` a scorer that ranks every
move by the expert's own formula on the student's encoded features (``gain_unclaimed * A -
rate * plan_steps * 10``: what a one-step network with these inputs could reach if it learned
that formula exactly); for each, the geometric means against the lower bound, the expert and
greedy (the student targets: <= 1.05x the expert, <= 0.85x greedy, <= 1.8x the bound).
``--zero NAME [NAME ...]`` (with ``--model``) also flies, per action feature NAME (e.g.
``plan_steps``, ``compactness``), the same student with that input set to 0 for every
candidate: what the network makes of the rest (the ablation table of ``models/README.md``).
``--min-separation CELLS`` flies every mission with that separation rule instead of the
scenario's (default 1 cell; 0 turns the close-pass rule off, a swap is always refused): run it
at 1 and at 0 to see what the rule costs each planner.

    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_expert.py --starts 20 \
        [--model models/student.onnx [--zero plan_steps compactness]] [--feature-bound] \
        [--min-separation CELLS] [--json OUT]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time

import numpy as np

from uav_coverage_core.features.encoder import ACTION_NAMES, PLAN_NORM, encode
from uav_coverage_core.planners.base import ActionValues, Planner
from uav_coverage_core.planners.expert import ExpertPlanner, step_rate
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_core.planners.greedy import GreedyPlanner
from uav_coverage_tools.runner.headless import run_mission
from uav_coverage_core.scenario.table3 import TABLE3

TARGET_VS_GREEDY = 0.85
TARGET_VS_BOUND = 1.6


class FeatureBound(Planner):
    """Scores each candidate by ``gain_unclaimed * A - rate * plan_steps * 10`` read back from
    ``features.encode`` (with its own ``PlanTracker``): the expert's value on the encoding."""

    name = "feature_bound"

    def reset(self, seed: int = 0) -> None:
        self.plan = PlanTracker()

    def score(self, snap, uav_id, claimed):
        f = encode(snap, uav_id, claimed, self.plan.costs(snap, uav_id))
        r = snap.agent(uav_id).radius
        a = f.actions
        v = (a[:, ACTION_NAMES.index("gain_unclaimed")] * (2 * r + 1) ** 2
             - step_rate(r) * a[:, ACTION_NAMES.index("plan_steps")] * PLAN_NORM)
        return ActionValues(uav_id, f.cells, tuple(v.tolist()), ("",) * len(f.cells), self.name)


def zeroed_student(model: str, feature: str) -> Planner:
    """The student of ``model`` with action feature ``feature`` zeroed for every candidate."""
    from uav_coverage_core.features.batch import collate
    from uav_coverage_core.planners.student import StudentPlanner

    col = ACTION_NAMES.index(feature)

    class Zeroed(StudentPlanner):
        name = f"student_no_{feature}"

        def encode_inputs(self, snap, uav_id, claimed, plan=None):
            steps = plan.costs(snap, uav_id) if plan is not None else None
            f = encode(snap, uav_id, claimed, steps)
            f.actions[:, col] = 0.0
            batch = collate([f])
            return batch.inputs(), batch.cells[0]

    return Zeroed(model, watch=False)


def fly(planner, scenario) -> dict:
    """One mission: steps (max_steps when tau was missed), reached, decision times [s]."""
    result = run_mission(scenario, planner)
    steps = result.world.steps_to_threshold()
    return {"steps": steps if steps is not None else scenario.max_steps,
            "reached": steps is not None, "lower_bound": result.world.lower_bound(),
            "decision_s": [r.decision_s for r in result.records]}


def geomean(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(math.exp(np.mean(np.log(values)))) if len(values) else float("nan")


def run(starts: int, rows: list[int] | None = None, max_steps: int = 300, quiet: bool = False,
        extra: dict[str, Planner] | None = None, min_separation: float | None = None) -> dict:
    if starts < 1:
        raise ValueError(f"--starts must be >= 1, got {starts}")
    planners = {"greedy": GreedyPlanner(), "expert": ExpertPlanner(), **(extra or {})}
    table, runs = [], []
    times = {k: [] for k in planners}
    t0 = time.perf_counter()
    for ri, row in enumerate(TABLE3):
        if rows is not None and ri not in rows:
            continue
        per = {k: [] for k in planners}
        bounds = []
        for seed in range(starts):
            sc = row.scenario(seed, max_steps=max_steps)
            if min_separation is not None:
                sc = dataclasses.replace(sc, min_separation=float(min_separation))
            for name, planner in planners.items():
                out = fly(planner, sc)
                per[name].append(out)
                times[name] += out["decision_s"]
            bounds.append(per["expert"][-1]["lower_bound"])
            runs.append({"row": ri, "seed": seed, "lower_bound": bounds[-1],
                         **{f"{k}_steps": per[k][-1]["steps"] for k in planners}})
        line = {"row": ri, "grid": f"{row.width}x{row.height}", "radii": list(row.radii),
                "lower_bound": float(np.mean(bounds)),
                **{f"{k}_mean": float(np.mean([o["steps"] for o in v])) for k, v in per.items()},
                **{f"{k}_missed": sum(not o["reached"] for o in v) for k, v in per.items()},
                "paper_llm": row.paper_llm_steps, "paper_model": row.paper_model_steps}
        table.append(line)
        if not quiet:
            print(f"{ri} {line['grid']:>6} r={','.join(map(str, row.radii)):<12} "
                  f"lb {line['lower_bound']:5.1f}  greedy {line['greedy_mean']:6.2f} "
                  f"(missed {line['greedy_missed']})  expert {line['expert_mean']:6.2f} "
                  f"(missed {line['expert_missed']})  paper LLM {row.paper_llm_steps}", flush=True)
    vs_greedy = geomean([r["expert_steps"] / r["greedy_steps"] for r in runs])
    vs_bound = geomean([r["expert_steps"] / max(r["lower_bound"], 1) for r in runs])
    greedy_bound = geomean([r["greedy_steps"] / max(r["lower_bound"], 1) for r in runs])
    dec = {k: {"median_ms": float(np.median(v) * 1e3), "p95_ms": float(np.percentile(v, 95) * 1e3),
               "max_ms": float(np.max(v) * 1e3)} for k, v in times.items() if v}
    summary = {"starts": starts, "missions": len(runs), "rows": table, "runs": runs,
               "min_separation": min_separation,
               "expert_vs_greedy_geomean": vs_greedy, "expert_vs_lower_bound_geomean": vs_bound,
               "greedy_vs_lower_bound_geomean": greedy_bound,
               "targets": {"vs_greedy": TARGET_VS_GREEDY, "vs_lower_bound": TARGET_VS_BOUND},
               "met": {"vs_greedy": vs_greedy <= TARGET_VS_GREEDY, "vs_lower_bound": vs_bound <= TARGET_VS_BOUND},
               "decision_time": dec, "wall_s": time.perf_counter() - t0}
    for k in extra or {}:
        summary[k] = {f"vs_{b}": geomean([r[f"{k}_steps"] / max(r[key], 1) for r in runs])
                      for b, key in (("lower_bound", "lower_bound"), ("expert", "expert_steps"),
                                     ("greedy", "greedy_steps"))}
        if not quiet:
            print(f"geomean {k}: {summary[k]['vs_lower_bound']:.3f}x lower bound, "
                  f"{summary[k]['vs_expert']:.3f}x expert, {summary[k]['vs_greedy']:.3f}x greedy")
    if not quiet:
        print(f"geomean expert/greedy {vs_greedy:.3f} (target <= {TARGET_VS_GREEDY}: "
              f"{'met' if summary['met']['vs_greedy'] else 'MISSED'})")
        print(f"geomean expert/lower bound {vs_bound:.3f} (target <= {TARGET_VS_BOUND}: "
              f"{'met' if summary['met']['vs_lower_bound'] else 'MISSED'}); greedy/lower bound {greedy_bound:.3f}")
        for k, v in dec.items():
            print(f"team decision {k}: median {v['median_ms']:.2f} ms, p95 {v['p95_ms']:.2f} ms, max {v['max_ms']:.1f} ms")
        print(f"{len(runs)} missions per planner in {summary['wall_s']:.1f} s")
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=20, help="random starts (seeds) per row")
    ap.add_argument("--rows", type=int, nargs="*", help="only these Table III rows (0..6)")
    ap.add_argument("--max-steps", type=int, default=300)
    ap.add_argument("--model", metavar="PATH", help="also fly this student (.onnx)")
    ap.add_argument("--zero", nargs="+", default=[], metavar="NAME", choices=ACTION_NAMES,
                    help="with --model: also fly the student with this action feature zeroed")
    ap.add_argument("--feature-bound", action="store_true",
                    help="also fly the expert's formula on the student's encoded features")
    ap.add_argument("--min-separation", type=float, metavar="CELLS",
                    help="fly every mission with this separation rule [cells] (0: close passes "
                         "allowed, swaps still refused); default: the scenario's (1)")
    ap.add_argument("--json", metavar="OUT", help="also write the figures to this JSON file ('-': stdout)")
    args = ap.parse_args(argv)
    if args.min_separation is not None and not 0 <= args.min_separation <= 3:
        ap.error(f"--min-separation must be in 0..3 cells, got {args.min_separation:g}")
    if args.rows and any(not 0 <= r < len(TABLE3) for r in args.rows):
        ap.error(f"--rows must be in 0..{len(TABLE3) - 1}")
    extra: dict[str, Planner] = {}
    if args.model:
        from uav_coverage_core.planners.student import StudentPlanner

        extra["student"] = StudentPlanner(args.model, watch=False)
        for name in args.zero:
            extra[f"student_no_{name}"] = zeroed_student(args.model, name)
    elif args.zero:
        ap.error("--zero needs --model")
    if args.feature_bound:
        extra["feature_bound"] = FeatureBound()
    summary = run(args.starts, args.rows, args.max_steps, quiet=args.json == "-", extra=extra,
                  min_separation=args.min_separation)
    if args.json == "-":
        json.dump(summary, sys.stdout, indent=1)
    elif args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
