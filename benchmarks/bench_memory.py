"""Benchmark the memory a headless mission holds per step on a big grid (issue 15, item 13).

Flies ``--uavs`` greedy UAVs (radius 1, so the mission is long) on a ``--side`` x ``--side``
grid for ``--steps`` steps, with or without dynamic obstacles, and samples the process's
resident memory (``/proc/self/statm``) and the Python heap (``tracemalloc``, optional) as it
goes. Prints the resident memory at the start and at the end, the growth per step over the
second half (after the allocator has warmed up), and the largest mission that growth allows
in ``--budget-gb``.

    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_memory.py [--side 500]
        [--steps 3000] [--uavs 4] [--dynamic] [--json FILE]
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time

PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE / 2**20


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--side", type=int, default=500, help="grid side [cells]")
    parser.add_argument("--steps", type=int, default=3000, help="steps flown")
    parser.add_argument("--uavs", type=int, default=4, help="UAVs (radius 1)")
    parser.add_argument("--dynamic", action="store_true", help="with 20 moving obstacles")
    parser.add_argument("--budget-gb", type=float, default=4.0,
                        help="memory a run may hold, for the 'steps that fit' figure")
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = parser.parse_args(argv)

    from uav_coverage_core.planners.greedy import GreedyPlanner
    from uav_coverage_tools.runner.headless import run_mission, summary
    from uav_coverage_core.scenario.model import DynamicObstacles, Scenario, UavSpec

    dyn = DynamicObstacles(count=20, move_prob=0.5) if args.dynamic else DynamicObstacles()
    sc = Scenario("memory", 0, args.side, args.side,
                  tuple(UavSpec(i, 1) for i in range(args.uavs)), dynamic=dyn,
                  max_steps=args.steps)
    gc.collect()
    start = rss_mb()
    samples: list[tuple[int, float]] = []
    every = max(args.steps // 20, 1)

    def progress(step: int, coverage: float) -> None:
        if step % every == 0 or step == args.steps:
            samples.append((step, rss_mb()))

    t0 = time.perf_counter()
    result = run_mission(sc, GreedyPlanner(), progress=progress)
    wall = time.perf_counter() - t0
    end = rss_mb()
    half = [s for s in samples if s[0] >= args.steps // 2]
    (s0, m0), (s1, m1) = half[0], half[-1]
    per_step_kb = (m1 - m0) * 1024 / max(s1 - s0, 1)
    t1 = time.perf_counter()
    data = summary(result)
    summary_s = time.perf_counter() - t1
    after_summary = rss_mb()
    fits = (int(args.budget_gb * 1024 * 1024 / per_step_kb) if per_step_kb > 0 else None)
    out = {"grid": f"{args.side}x{args.side}", "uavs": args.uavs, "dynamic": args.dynamic,
           "steps": result.world.step, "rss_start_mb": round(start, 1),
           "rss_end_mb": round(end, 1), "rss_after_summary_mb": round(after_summary, 1),
           "growth_kb_per_step": round(per_step_kb, 2), "wall_s": round(wall, 1),
           "summary_s": round(summary_s, 2), "final_coverage": data["final_coverage"],
           "steps_in_budget": fits, "budget_gb": args.budget_gb,
           "samples": [[s, round(m, 1)] for s, m in samples]}
    print(f"{args.uavs} greedy UAVs on {args.side}x{args.side}"
          f"{' with 20 moving obstacles' if args.dynamic else ''}, {result.world.step} steps "
          f"in {wall:.0f} s: resident {start:.0f} MB at the start, {end:.0f} MB at the end "
          f"({after_summary:.0f} MB after the summary, {summary_s:.1f} s); growth "
          f"{per_step_kb:.2f} kB/step over the second half"
          + (f" -> about {fits:,} steps in {args.budget_gb:g} GB" if fits else ""))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
