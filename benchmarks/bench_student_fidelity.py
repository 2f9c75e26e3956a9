"""How closely a student follows its teacher where the student itself flies.

Along the student's own mission, every decision is also valued by the expert teacher on the
same snapshot, claims and lane plan (the plan the student keeps onboard, ``PlanTracker``, whose
expert gives ``v(c) = gain(c) - rate * J(c)``). Per mission it prints: the steps; the share of
decisions whose best-scored free candidate is one of the teacher's best (``agree``); the share
that picks a move the plan rates cheapest but covers fewer cells than the teacher's choice
(``cheapest, less gain``: a near-tie the paper's ranking margin leaves to the MSE,
``train --rank-margin``); and the mean value the student's choice gives up [cells].

    python benchmarks/bench_student_fidelity.py --model models/student.onnx
    python benchmarks/bench_student_fidelity.py --missions den312d@scattered fam:rooms@3

Missions: ``MAP@LAUNCH`` (a maps-suite map, ``site`` or ``scattered``) or ``fam:FAMILY@SEED``
(a generalisation or map family of ``scenario.generator``).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MISSIONS = ("room-32-32-4@scattered", "maze-32-32-4@scattered", "room-64-64-8@scattered",
                    "den312d@scattered", "den312d@site", "fam:large@3", "fam:team@4",
                    "fam:rooms@5", "fam:aisles@6")


def scenario(name: str):
    from uav_coverage_core.scenario.generator import family_scenario
    from uav_coverage_tools.bench.maps import MAPS, map_scenario

    what, _, at = name.partition("@")
    if what.startswith("fam:"):
        return family_scenario(what[4:], int(at))
    spec = next((m for m in MAPS if m.name == what), None)
    if spec is None or at not in ("site", "scattered"):
        raise SystemExit(f"unknown mission {name!r}: MAP@site|scattered (maps: "
                         f"{', '.join(m.name for m in MAPS)}) or fam:FAMILY@SEED")
    return map_scenario(spec, at, ROOT / "maps" / "movingai")


class Watched:
    """The student planner with each decision valued by its own tracker's expert."""

    def __init__(self, student):
        self.student, self.rows = student, []
        self.name = student.name

    def reset(self, seed: int = 0) -> None:
        self.student.reset(seed)
        self.rows = []

    def prepare(self, snap, uav_id) -> None:
        self.student.prepare(snap, uav_id)

    def score(self, snap, uav_id, claimed):
        from uav_coverage_core.planners.base import blocked_cells

        v = self.student.score(snap, uav_id, claimed)
        cells = list(v.cells)
        _, cost, values = self.student.plan._expert._value_parts(snap, uav_id, claimed, cells)
        blocked = blocked_cells(snap, uav_id, claimed)
        free = [k for k, c in enumerate(cells) if c not in blocked]
        if free:
            k = max(free, key=lambda i: v.scores[i])
            best = float(values[free].max())
            cheapest = cost[k] <= cost[free].min() + 1e-9
            self.rows.append((values[k] >= best - 1e-9, cheapest and values[k] < best - 1e-9,
                              best - float(values[k])))
        return v


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=str(ROOT / "models" / "student.onnx"),
                    help="the student (.onnx; default models/student.onnx)")
    ap.add_argument("--missions", nargs="+", default=list(DEFAULT_MISSIONS),
                    help="MAP@site|scattered or fam:FAMILY@SEED (default: nine of both)")
    a = ap.parse_args(argv)
    from uav_coverage_core.planners.student import StudentPlanner
    from uav_coverage_tools.runner.headless import run_mission

    planner = Watched(StudentPlanner(a.model, watch=False))
    print(f"{'mission':28} {'grid':>8} {'steps':>5} {'agree':>6} {'cheapest, less gain':>20} "
          f"{'value lost':>10} {'decisions':>9}")
    agree = []
    for name in a.missions:
        sc = scenario(name)
        r = run_mission(sc, planner)
        rows = np.array(planner.rows, dtype=float).reshape(-1, 3)
        agree.append(rows[:, 0].mean())
        print(f"{name:28} {sc.width:>4}x{sc.height:<3} {r.world.step:>5} {rows[:, 0].mean():>6.3f} "
              f"{rows[:, 1].mean():>20.3f} {rows[:, 2].mean():>10.2f} {len(rows):>9}")
    print(f"mean agreement {np.mean(agree):.3f} over {len(agree)} missions ({a.model})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
