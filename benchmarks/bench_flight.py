"""Missions flown against the project's vehicle model: ``uav-coverage run --ros --mavlink sim
--wait-for-arrival`` (one vehicle_sim per UAV, 5 m cells, ``--speed`` m/s), greedy policy.

Per mission it prints the wall time of the mission (the simulator waits for the vehicles every
round, so this is the flight time plus the decision rounds), the steps, the rounds whose
vehicles missed the arrival timeout, the UAVs failed for lagging, and the executed violations
of the independent audit (swap and separation included; must be 0). Missions: the demo
(``scenarios/demo.yaml``, 4 UAVs on 30x30) and, with ``--big``, 8 UAVs on 50x50.
Not measured yet (the world does not follow the flown positions): the largest position error
and cells credited that no vehicle reached.

    .venv/bin/python benchmarks/bench_flight.py [--big] [--speed 5] [--out runs/flight]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIG = """\
name: flight50
seed: 5
grid: {width: 50, height: 50}
threshold: 0.99
max_steps: 300
uavs:
""" + "".join(f"  - {{id: {i}, radius: {r}, start: [{x}, {y}]}}\n" for i, (r, x, y) in enumerate(
    [(2, 0, 0), (2, 49, 0), (2, 0, 49), (2, 49, 49), (3, 25, 0), (3, 25, 49), (1, 0, 25),
     (1, 49, 25)]))


def fly(scenario: Path, out: Path, speed: float) -> dict:
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "uav_coverage_core.cli.main", "run", "--ros",
                        "--scenario", str(scenario), "--policy", "greedy", "--out", str(out),
                        "--quiet", "--mavlink", "sim", "--wait-for-arrival", "--mavlink-linger",
                        "1", "--mavlink-param", f"sim_speed={speed}"],
                       capture_output=True, text=True)
    wall = time.monotonic() - t0
    if r.returncode != 0:
        raise SystemExit(f"{scenario.name}: the run failed ({r.returncode}):\n{r.stderr[-2000:]}")
    s = json.loads((out / "summary.json").read_text())
    log = (out / "logs" / "sim.log").read_text()
    return {"mission": s.get("scenario"), "uavs": s.get("uavs"), "steps": s["steps_run"],
            "reached": s["reached"], "wall_s": round(wall, 1),
            "arrival_timeouts": log.count("did not reach their cells"),
            "failed_lagging": log.count("arrival timeouts in a row; failing it"),
            "violations": s["violations"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--big", action="store_true", help="also the 8-UAV 50x50 mission")
    ap.add_argument("--speed", type=float, default=5.0, help="vehicle speed [m/s] (5)")
    ap.add_argument("--out", default="runs/flight", help="where the runs go")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    missions = [ROOT / "scenarios" / "demo.yaml"]
    if args.big:
        (out / "flight50.yaml").write_text(BIG)
        missions.append(out / "flight50.yaml")
    for sc in missions:
        m = fly(sc, out / sc.stem, args.speed)
        bad = sum(m["violations"].values())
        print(f"{m['mission']}: {m['uavs']} UAVs, {m['steps']} steps, reached {m['reached']}, "
              f"{m['wall_s']} s wall at {args.speed:g} m/s; arrival timeouts "
              f"{m['arrival_timeouts']}, failed for lagging {m['failed_lagging']}; violations "
              f"{bad} (swap {m['violations'].get('swap', 0)}, separation "
              f"{m['violations'].get('separation', 0)})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
