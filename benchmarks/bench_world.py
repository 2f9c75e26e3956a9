"""Benchmark the world step and the greedy team decision: 8 UAVs on a 50x50 grid.

Targets (issue 2): World.apply >= 5,000 swarm steps/s (all 8 UAVs move in one step), with and
without dynamic obstacles; greedy team decision (8 UAVs, one after another) <= 5 ms median.
A thin wrapper of ``uav_coverage_tools.bench.world_speed`` (also in ``uav-coverage bench
--suite perf``).

    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_world.py [--steps 2000] [--json F]
"""
from __future__ import annotations

import argparse
import json
import sys

from uav_coverage_tools.bench.world_speed import (DECISION_TARGET_MS, SIDE, STEP_TARGET, UAVS,
                                                  bench_greedy, bench_world_steps)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000, help="world steps timed per run")
    parser.add_argument("--seeds", type=int, default=4, help="greedy missions timed")
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    parser.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    args = parser.parse_args(argv)

    out = {"grid": f"{SIDE}x{SIDE}", "uavs": UAVS}
    ok = True
    for dynamic in (False, True):
        key = "world_dynamic" if dynamic else "world_static"
        r = bench_world_steps(dynamic, args.steps)
        out[key] = r
        hit = r["steps_per_s"] >= STEP_TARGET
        ok &= hit
        print(f"World.apply, {UAVS} UAVs on {SIDE}x{SIDE}, "
              f"{'with' if dynamic else 'without'} dynamic obstacles: "
              f"{r['steps_per_s']:,.0f} swarm steps/s (target >= {STEP_TARGET:,.0f}: "
              f"{'ok' if hit else 'MISSED'}; runs {', '.join(f'{x:,.0f}' for x in r['all_runs'])})")
    g = bench_greedy(args.seeds)
    out["greedy_decision"] = g
    hit = g["median_ms"] <= DECISION_TARGET_MS
    ok &= hit
    print(f"greedy team decision, {UAVS} UAVs on {SIDE}x{SIDE}: median {g['median_ms']:.2f} ms, "
          f"p95 {g['p95_ms']:.2f} ms, mean {g['mean_ms']:.2f} ms over {g['decisions']} decisions "
          f"(target median <= {DECISION_TARGET_MS:g} ms: {'ok' if hit else 'MISSED'})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 1 if (args.check and not ok) else 0


if __name__ == "__main__":
    sys.exit(main())
