"""Benchmark a lockstep round over ROS: 1, 2, 4 and 8 greedy policy nodes.

Each size flies one mission through the real nodes (simulator, one policy node per UAV, the
recorder; separate processes, real DDS, a domain of its own, LOCALHOST discovery) and reads
its bag back. Per round: the round time the simulator measured (first state out to next state
out, ``MissionStatus.round_time_ms``) and the sum of the UAVs' own decision times
(``Intent.decision_time_ms``, first attempts). The chaining overhead per UAV is
``(median round - median decision sum) / UAVs``: messaging, (de)serialization and the
simulator's own work, i.e. what the chain adds on top of deciding.

It also prints the marginal overhead between two sizes, i.e. what one more UAV in the chain
adds, without the simulator's fixed per-round work (its state, grids and status out, the world
step), which the per-UAV figure spreads over few UAVs. It grows with the swarm: every intent
reaches every node on the sequencing topic (N policy nodes, the simulator, the recorder).

Targets (issue 3): overhead <= 2 ms per UAV; a round for 8 UAVs <= 50 ms (greedy).

    .venv/bin/python benchmarks/bench_ros_round.py [--sizes 1 2 4 8] [--steps 60] [--json F]

Needs the built workspace (``make setup``). The first rounds (discovery settling) are skipped.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uav_coverage_core.bags.reader import read_mission
from uav_coverage_tools.runner.ros_mission import RosMission, mission_timeout_s
from uav_coverage_core.scenario.loader import save_scenario
from uav_coverage_core.scenario.model import Scenario, UavSpec

OVERHEAD_TARGET_MS = 2.0   # per UAV
ROUND8_TARGET_MS = 50.0
WARMUP_ROUNDS = 3


def bench_scenario(n: int, steps: int) -> Scenario:
    """A square grid without obstacles, big enough that ``n`` UAVs of radius 1 (spread along
    the bottom row) fly all ``steps`` steps before covering it (tau = 1.0)."""
    side = max(30, int(math.sqrt(6.5 * n * steps)) + 1)   # a move covers at most 5 new cells
    uavs = tuple(UavSpec(i, 1, (int(i * (side - 1) / max(n - 1, 1)), 0)) for i in range(n))
    return Scenario(name=f"bench-ros-{n}", seed=1, width=side, height=side, uavs=uavs,
                    threshold=1.0, max_steps=steps)


def run_size(n: int, steps: int, work: Path) -> dict:
    sc = bench_scenario(n, steps)
    path = save_scenario(sc, work / f"{sc.name}.yaml")
    mission = RosMission(Path(path), work / sc.name, uav_ids=tuple(range(n)))
    with mission:
        mission.start()
        mission.wait_done(mission_timeout_s(steps, mission.deadline_s, mission.max_retries, 0.0))
        time.sleep(0.5)   # the recorder takes the final messages
    record = read_mission(mission.bag_dir)
    rounds, sums, missing = [], [], 0
    for s in record.steps[1 + WARMUP_ROUNDS:]:
        if s.status is not None:
            rounds.append(float(s.status.round_time_ms))
            missing += len(s.status.missing)
    for s in record.steps[WARMUP_ROUNDS:-1]:
        firsts = {r.uav_id: r.decision_time_ms for r in s.intents if r.attempt == 0}
        sums.append(sum(firsts.values()))
    rounds_a, sums_a = np.asarray(rounds), np.asarray(sums)
    med_round, med_sum = float(np.median(rounds_a)), float(np.median(sums_a))
    return {"uavs": n, "rounds": len(rounds), "round_median_ms": med_round,
            "round_p95_ms": float(np.percentile(rounds_a, 95)),
            "decision_sum_median_ms": med_sum,
            "decision_sum_p95_ms": float(np.percentile(sums_a, 95)),
            "overhead_per_uav_ms": (med_round - med_sum) / n, "missing": missing}


def marginal(a: dict, b: dict) -> float:
    """What each UAV added between two sizes [ms]: the growth of (round - decisions)."""
    extra = [r["round_median_ms"] - r["decision_sum_median_ms"] for r in (a, b)]
    return (extra[1] - extra[0]) / (b["uavs"] - a["uavs"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8])
    ap.add_argument("--steps", type=int, default=60, help="rounds per size (default 60)")
    ap.add_argument("--json", type=Path, help="also write the figures here")
    args = ap.parse_args(argv)
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_ros_") as tmp:
        for n in args.sizes:
            r = run_size(n, args.steps, Path(tmp))
            results.append(r)
            print(f"{n} UAV(s): round median {r['round_median_ms']:6.2f} ms, p95 "
                  f"{r['round_p95_ms']:6.2f} ms | decisions (sum) median "
                  f"{r['decision_sum_median_ms']:5.2f} ms, p95 {r['decision_sum_p95_ms']:5.2f} "
                  f"ms | chaining overhead {r['overhead_per_uav_ms']:5.2f} ms/UAV "
                  f"({r['rounds']} rounds, {r['missing']} missing)", flush=True)
    steps = [f"{a['uavs']}->{b['uavs']}: {marginal(a, b):.2f}"
             for a, b in zip(results, results[1:])]
    if steps:
        print("marginal chaining overhead [ms per added UAV]: " + ", ".join(steps))
    print(f"load average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())} on "
          f"{os.cpu_count()} CPUs")
    worst = max(r["overhead_per_uav_ms"] for r in results)
    ok = worst <= OVERHEAD_TARGET_MS
    line = f"overhead per UAV: worst {worst:.2f} ms (target <= {OVERHEAD_TARGET_MS:g}) " \
           f"{'OK' if ok else 'MISSED'}"
    eight = [r for r in results if r["uavs"] == 8]
    if eight:
        ok8 = eight[0]["round_median_ms"] <= ROUND8_TARGET_MS
        line += f"; 8-UAV round median {eight[0]['round_median_ms']:.1f} ms (target <= " \
                f"{ROUND8_TARGET_MS:g}) {'OK' if ok8 else 'MISSED'}"
    print(line)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
