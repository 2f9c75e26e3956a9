"""Benchmark the world step and the greedy team decision: 8 UAVs on a 50x50 grid.

Targets (issue 2): World.apply >= 5,000 swarm steps/s (all 8 UAVs move in one step), with and
without dynamic obstacles; greedy team decision (8 UAVs, one after another) <= 5 ms median.

World steps: the moves are recorded first (a seeded random walk), then replayed on a fresh
World of the same scenario and seed, which repeats the same mission, so only ``World.apply``
is timed. Decisions: greedy missions over a few seeds, timing ``decide_team`` on the snapshot a
policy node would receive.

    PYTHONPATH=src/uav_coverage_core python benchmarks/bench_world.py [--steps 2000] [--json F]
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from uav_coverage_core.planners import GreedyPlanner, RandomPlanner, decide_team
from uav_coverage_core.scenario.model import DynamicObstacles, Scenario, UavSpec
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.world import World

SIDE = 50
UAVS = 8
STEP_TARGET = 5000.0      # swarm steps/s
DECISION_TARGET_MS = 5.0  # median team decision time


def bench_scenario(seed: int, dynamic: bool, threshold: float = 0.99,
                   max_steps: int = 300) -> Scenario:
    """50x50, 8 UAVs with radii 1, 2, 3, 1, ..., 2% static obstacles; optionally 10 moving
    obstacles plus transient ones."""
    rng = np.random.default_rng(1000 + seed)
    cells = rng.choice(SIDE * SIDE, size=SIDE * SIDE // 50, replace=False)
    static = tuple((int(i % SIDE), int(i // SIDE)) for i in sorted(cells))
    dyn = (DynamicObstacles(count=10, move_prob=0.3, appear_rate=0.002, lifetime=10)
           if dynamic else DynamicObstacles())
    return Scenario(name=f"bench-{SIDE}x{SIDE}-{'dyn' if dynamic else 'static'}-s{seed}",
                    seed=seed, width=SIDE, height=SIDE,
                    uavs=tuple(UavSpec(i, 1 + i % 3) for i in range(UAVS)),
                    threshold=threshold, max_steps=max_steps, static_obstacles=static,
                    dynamic=dyn)


def record_moves(scenario: Scenario, steps: int) -> list[dict]:
    """A seeded random walk of ``steps`` joint moves that the world accepts as they are."""
    world, planner = World(scenario), RandomPlanner(scenario.seed)
    moves = []
    for _ in range(steps):
        m = {uid: d.cell for uid, d in decide_team(planner, world.snapshot()).items()}
        world.apply(m)
        moves.append(m)
    return moves


def bench_world_steps(dynamic: bool, steps: int, repeats: int = 3) -> dict:
    """Swarm steps/s of ``World.apply`` replaying recorded moves (best of ``repeats``)."""
    scenario = bench_scenario(0, dynamic, threshold=1.0, max_steps=10 * steps)
    moves = record_moves(scenario, steps)
    rates = []
    for _ in range(repeats):
        world = World(scenario)
        t0 = time.perf_counter()
        for m in moves:
            world.apply(m)
        rates.append(steps / (time.perf_counter() - t0))
        assert sum(world.rejected.values()) == 0, "the replay diverged from the recording"
    return {"steps": steps, "steps_per_s": max(rates), "all_runs": rates}


def bench_greedy(seeds: int) -> dict:
    """Greedy team decision time [ms] over every step of ``seeds`` missions."""
    planner = GreedyPlanner()
    times = []
    for seed in range(seeds):
        world = World(bench_scenario(seed, dynamic=seed % 2 == 1))
        while not world.done:
            snap = snapshot_roundtrip(world.snapshot())
            t0 = time.perf_counter()
            decisions = decide_team(planner, snap)
            times.append(time.perf_counter() - t0)
            world.apply({uid: d.cell for uid, d in decisions.items()})
    ms = np.asarray(times[5:] if len(times) > 20 else times) * 1e3  # skip warm-up steps
    return {"decisions": int(ms.size), "median_ms": float(np.median(ms)),
            "p95_ms": float(np.percentile(ms, 95)), "mean_ms": float(ms.mean())}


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
