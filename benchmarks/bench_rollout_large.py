#!/usr/bin/env python3
"""The rollout teacher on a large mission: the maps suite's warehouse (161 x 63, 10 UAVs from
one site) by default.

Two parts, in one run:
- ``--steps S``: the first S team steps flown side by side (the same states) by the rollout
  teacher with every rollout flown here one by one (workers 1, no flight of the step reused:
  the teacher as it was), with the step's flights reused (workers 1), and with both (workers:
  one per core); wall time per team step and the ratios. The decisions must be the same: the
  script stops with an error if they are not.
- ``--whole``: the whole mission with the default teacher: steps to tau, wall time [s], the
  expert's steps beside it, the lower bound and the violations (``runner.headless.audit``).

    .venv/bin/python benchmarks/bench_rollout_large.py --steps 6 --whole
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _planner(workers, reuse: bool):
    from uav_coverage_core.planners.rollout import RolloutPlanner

    return RolloutPlanner(workers=workers, reuse=reuse)


def side_by_side(sc, steps: int) -> None:
    from uav_coverage_core.planners.base import decide_team
    from uav_coverage_core.world.world import World

    variants = {"one by one": _planner(1, False), "flights reused": _planner(1, True),
                "reused + workers": _planner(None, True)}
    for p in variants.values():
        p.reset(sc.seed)
    world = World(sc)
    wall = {name: 0.0 for name in variants}
    for step in range(steps):
        picks = {}
        for name, p in variants.items():
            snap = world.snapshot()      # each its own: a snapshot keeps the fields it searched
            t = time.perf_counter()
            picks[name] = {i: d.cell for i, d in decide_team(p, snap).items()}
            wall[name] += time.perf_counter() - t
        if len({tuple(sorted(m.items())) for m in picks.values()}) != 1:
            sys.exit(f"step {step}: the variants decided differently: {picks}")
        world.apply(picks["one by one"])
        print(f"step {step}: " + ", ".join(f"{n} {wall[n]:.1f} s" for n in variants), flush=True)
    base = wall["one by one"]
    for name, p in variants.items():
        print(f"{name:>18}: {wall[name] / steps:6.2f} s a team step, x{wall[name] / base:.3f} "
              f"the one-by-one time; {p.rollouts} rollouts flown, {p.reused} reused, "
              f"{p.pool.workers} worker(s)")
        p.close()


def whole(sc, budget=None) -> None:
    from uav_coverage_core.planners.expert import ExpertPlanner
    from uav_coverage_core.planners.rollout import BASE_KIND, RolloutPlanner
    from uav_coverage_tools.runner.headless import audit, run_mission

    t = time.perf_counter()
    expert = run_mission(sc, ExpertPlanner(plan_kind=BASE_KIND))
    t_expert = time.perf_counter() - t
    p = RolloutPlanner(budget=budget)
    t = time.perf_counter()
    r = run_mission(sc, p)
    wall = time.perf_counter() - t
    p.close()
    what = "the default" if budget is None else f"budget {budget}"
    print(f"whole mission ({what}): rollout {r.world.steps_to_threshold()} steps to tau in {wall:.0f} s "
          f"({wall / 60:.1f} min; {p.rollouts} rollouts, {p.reused} reused, {p.pool.workers} "
          f"worker(s)); its base expert {expert.world.steps_to_threshold()} steps in "
          f"{t_expert:.1f} s; lower bound {r.world.lower_bound()}; violations "
          f"{sum(audit(r).values())}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("--map", default="warehouse-10-20-10-2-1", help="a map of the maps suite")
    ap.add_argument("--launch", default="site", choices=("site", "scattered"))
    ap.add_argument("--steps", type=int, default=0, help="team steps flown side by side")
    ap.add_argument("--whole", action="store_true", help="fly the whole mission, timed")
    ap.add_argument("--budget", type=int, default=None,
                    help="--whole: the rollout's budget (UAV decisions a rollout; default none)")
    args = ap.parse_args(argv)
    from uav_coverage_tools.bench.maps import MAPS, map_scenario

    spec = next((m for m in MAPS if m.name == args.map), None)
    if spec is None:
        ap.error(f"--map {args.map!r}: not a map of the suite; choose from "
                 f"{', '.join(m.name for m in MAPS)}")
    if args.steps < 0 or (args.steps == 0 and not args.whole):
        ap.error("give --steps S (S >= 1) and/or --whole")
    sc = map_scenario(spec, args.launch, ROOT / "maps" / "movingai")
    print(f"{spec.name}, {args.launch}: {sc.width} x {sc.height}, {len(sc.uavs)} UAVs", flush=True)
    if args.steps:
        side_by_side(sc, args.steps)
    if args.whole:
        whole(sc, args.budget)
    return 0


if __name__ == "__main__":
    sys.exit(main())
