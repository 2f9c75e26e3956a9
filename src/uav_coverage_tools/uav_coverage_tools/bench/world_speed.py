"""World step and greedy team decision speed: 8 UAVs on a 50x50 grid.

Targets (issue 2): ``World.apply`` >= 5,000 swarm steps/s (all 8 UAVs move in one step), with
and without dynamic obstacles; greedy team decision (8 UAVs, one after another) <= 5 ms median.

World steps: the moves are recorded first (a seeded random walk), then replayed on a fresh
World of the same scenario and seed, which repeats the same mission, so only ``World.apply``
is timed. Decisions: greedy missions over a few seeds, timing ``decide_team`` on the snapshot a
policy node would receive. ``world_speed`` runs both (``benchmarks/bench_world.py`` and
``uav-coverage bench --suite perf`` print it).
"""
from __future__ import annotations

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




def world_speed(steps: int = 2000, seeds: int = 4) -> dict:
    """Both measurements with their targets: ``world_static`` and ``world_dynamic``
    (``steps_per_s``), ``greedy_decision`` (``median_ms``) and ``met`` per target."""
    out: dict = {"grid": f"{SIDE}x{SIDE}", "uavs": UAVS,
                 "targets": {"steps_per_s_min": STEP_TARGET,
                             "greedy_median_ms_max": DECISION_TARGET_MS}}
    for dynamic in (False, True):
        out["world_dynamic" if dynamic else "world_static"] = bench_world_steps(dynamic, steps)
    out["greedy_decision"] = bench_greedy(seeds)
    out["met"] = {
        "world_static": out["world_static"]["steps_per_s"] >= STEP_TARGET,
        "world_dynamic": out["world_dynamic"]["steps_per_s"] >= STEP_TARGET,
        "greedy_decision": out["greedy_decision"]["median_ms"] <= DECISION_TARGET_MS,
    }
    return out
