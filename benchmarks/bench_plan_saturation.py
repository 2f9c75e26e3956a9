"""Where the student's ``plan_steps`` input saturates, and a scale-free alternative tried.

1. ``--probe``: fly the expert on Table III (``--starts`` starts a row) and on the general
   suite's first ``--missions`` missions of every family, and print per suite/family the share of
   decisions whose every candidate is >= 10 steps (``PLAN_NORM``) from the plan, i.e. reads
   ``plan_steps = 1.0`` (no plan seen), the share with no candidate on the plan, and the share
   whose candidates' costs spread over more than 10 steps.
2. ``--relative FAMILY,..``: fly the student (``--model``) on the first ``--missions`` general
   missions of those families with ``plan_steps`` taken relative to the UAV's cheapest
   candidate (J - min J, the same value whenever a candidate is on the plan; not the shipped
   encoding) and print, with ``reports/general/results.json``'s teacher and shipped-student
   steps on the same missions, the geometric means over the teacher.

    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_plan_saturation.py --probe
    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_plan_saturation.py \
        --relative large,blocks,team,thin --missions 3
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from uav_coverage_tools.bench.general import GENERAL_SEED
from uav_coverage_core.features.batch import collate
from uav_coverage_core.features.encoder import PLAN_NORM, encode
from uav_coverage_core.planners.expert import ExpertPlanner
from uav_coverage_core.planners.plan_tracker import PlanTracker
from uav_coverage_tools.runner.headless import run_mission
from uav_coverage_core.scenario.generator import FAMILIES, family_scenario
from uav_coverage_core.scenario.table3 import TABLE3


def general(family: str, i: int):
    return family_scenario(family, GENERAL_SEED + 1000 * list(FAMILIES).index(family) + i)


class Probe(ExpertPlanner):
    """The expert, recording each decision's plan costs (a ``PlanTracker`` beside it)."""

    def reset(self, seed: int = 0) -> None:
        super().reset(seed)
        self.tracker = PlanTracker()

    def score(self, snap, uav_id, claimed):
        j = self.tracker.costs(snap, uav_id)
        if len(j):
            self.stats.append((float(j.min()), float(j.max() - j.min())))
        return super().score(snap, uav_id, claimed)


def probe(scenarios) -> dict:
    p = Probe()
    p.stats = []
    for sc in scenarios:
        run_mission(sc, p)
    a = np.asarray(p.stats)
    return {"decisions": len(a), "all_saturated": float((a[:, 0] >= PLAN_NORM).mean()),
            "none_on_plan": float((a[:, 0] > 0).mean()),
            "spread_over_10": float((a[:, 1] > PLAN_NORM).mean())}


def relative_student(model: str):
    from uav_coverage_core.planners.student import StudentPlanner

    class Relative(StudentPlanner):
        def encode_inputs(self, snap, uav_id, claimed, plan=None):
            steps = plan.costs(snap, uav_id) if plan is not None else None
            if steps is not None and len(steps):
                steps = steps - steps.min()
            batch = collate([encode(snap, uav_id, claimed, steps)])
            return batch.inputs(), batch.cells[0]

    return Relative(model, watch=False)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--probe", action="store_true")
    ap.add_argument("--relative", metavar="FAMILY,..")
    ap.add_argument("--starts", type=int, default=2)
    ap.add_argument("--missions", type=int, default=2)
    ap.add_argument("--model", default="models/student.onnx")
    ap.add_argument("--results", default="reports/general/results.json")
    args = ap.parse_args(argv)
    if args.probe:
        out = {"table3": probe([r.scenario(s) for r in TABLE3 for s in range(args.starts)])}
        for f in FAMILIES:
            out[f] = probe([general(f, i) for i in range(args.missions)])
        print(json.dumps(out, indent=1))
    if args.relative:
        runs = json.loads(Path(args.results).read_text())["runs"]
        by = {(r["family"], r["index"], r["method"]): r["steps_counted"] for r in runs}
        student = relative_student(args.model)
        rel, shipped = [], []
        for f in args.relative.split(","):
            for i in range(args.missions):
                sc = general(f, i)
                steps = run_mission(sc, student).world.steps_to_threshold() or sc.max_steps
                t = by[(f, i, "teacher")]
                rel.append(steps / t)
                shipped.append(by[(f, i, "student")] / t)
                print(f"{sc.name}: relative {steps}, shipped {by[(f, i, 'student')]}, "
                      f"teacher {t}", flush=True)
        g = lambda v: math.exp(float(np.mean(np.log(v))))  # noqa: E731
        print(f"geomean / teacher: relative plan_steps {g(rel):.3f}, shipped {g(shipped):.3f}")
    if not (args.probe or args.relative):
        ap.error("give --probe and/or --relative FAMILY,..")
    return 0


if __name__ == "__main__":
    sys.exit(main())
