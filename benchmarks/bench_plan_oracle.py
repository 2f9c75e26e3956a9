"""How much a better choice among the expert's own partition settings could give: every Table
III mission (``--starts`` seeds a row) flown whole by the expert once per setting of
``make_plan``'s partition search (efficiency x cut candidates, and the default), and the best
flight kept (an oracle: it sees the whole mission). Prints the default's and the oracle's
geometric mean over the area lower bound, per row and overall, and which settings alone do
best. The rollout teacher's ``plans`` option makes this choice among six settings at the first
decision (docs/teacher.md).

    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_plan_oracle.py [--starts 20] [--json OUT]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from uav_coverage_core.planners.expert import ExpertPlanner
from uav_coverage_tools.runner.headless import run_mission
from uav_coverage_core.scenario.table3 import TABLE3

SETTINGS = ({},) + tuple({"efficiency": e, "cut_candidates": c}
                         for e in (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.2) for c in (4, 8))


def fly_all(job: tuple[int, int]) -> dict:
    """One mission (row, seed) flown with every setting: steps (the limit when tau was missed)."""
    row, seed = job
    sc = TABLE3[row].scenario(seed)
    steps, bound = [], None
    for s in SETTINGS:
        world = run_mission(sc, ExpertPlanner(plan_search=s)).world
        t = world.steps_to_threshold()
        steps.append(t if t is not None else sc.max_steps)
        bound = world.lower_bound()
    return {"row": row, "seed": seed, "lower_bound": bound, "steps": steps}


def geomean(x) -> float:
    return float(math.exp(np.mean(np.log(x))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--starts", type=int, default=20, help="random starts per Table III row")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", metavar="OUT", help="write every mission's steps to this file")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    jobs = [(r, s) for r in range(len(TABLE3)) for s in range(args.starts)]
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(fly_all, jobs))
    steps = np.array([r["steps"] for r in runs], float)
    bound = np.array([max(r["lower_bound"], 1) for r in runs], float)
    rows = np.array([r["row"] for r in runs])
    for ri in range(len(TABLE3)):
        m = rows == ri
        print(f"row {ri}: default {geomean(steps[m, 0] / bound[m]):.3f}x bound, "
              f"oracle {geomean(steps[m].min(1) / bound[m]):.3f}x")
    alone = [geomean(steps[:, j] / bound) for j in range(len(SETTINGS))]
    for j in np.argsort(alone)[:3]:
        print(f"setting {SETTINGS[j] or 'default'}: {alone[j]:.3f}x bound")
    default, oracle = geomean(steps[:, 0] / bound), geomean(steps.min(1) / bound)
    print(f"Table III x {args.starts}: default {default:.3f}x the bound, oracle over "
          f"{len(SETTINGS)} settings {oracle:.3f}x ({time.perf_counter() - t0:.0f} s)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"settings": SETTINGS, "default": default, "oracle": oracle,
                       "runs": runs}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
