"""Missions flown against the project's vehicle model in wind and GNSS noise: the script form
of ``uav-coverage bench --suite flight`` (``uav_coverage_tools.bench.flight``: the demo and 8
UAVs on 50x50, greedy and student, run --ros --mavlink sim --wait-for-arrival, 5 m cells, wind
0, 2, 5, 8, 12 m/s with gusts x GNSS noise 0, 1, 2 m; steps to tau against calm air, flight
time, position error, timeouts, lagging, drifts, cells credited that no vehicle reached,
violations, closest approach, vehicles landed in wind, how they ended, the geofence).

    .venv/bin/python benchmarks/bench_flight.py [--quick] [--wind 0,8] [--gps-noise 2]
        [--policies greedy] [--scenarios flight50] [--speed 5] [--out reports/flight]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_coverage_tools.bench.flight import run_flight


def _floats(text):
    return None if text is None else [float(v) for v in text.split(",") if v.strip()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="the demo, greedy and student, calm, 8 m/s + 2 m, 12 m/s + 2 m")
    ap.add_argument("--wind", help="steady winds [m/s], comma-separated (0,2,5,8,12)")
    ap.add_argument("--gps-noise", help="GNSS noise [m], comma-separated (0,1,2)")
    ap.add_argument("--policies", help="greedy, student or both (both)")
    ap.add_argument("--scenarios", help="demo, flight50 or both (both; --quick: demo)")
    ap.add_argument("--speed", type=float, default=5.0, help="vehicle speed [m/s] (5)")
    ap.add_argument("--out", default="reports/flight", help="where the runs and flight.md go")
    args = ap.parse_args()
    policies = args.policies.split(",") if args.policies else None
    results = run_flight(Path(args.out), quick=args.quick, speed=args.speed,
                         winds=_floats(args.wind), noises=_floats(args.gps_noise),
                         policies=policies,
                         names=args.scenarios.split(",") if args.scenarios else None)
    print((Path(args.out) / "flight.md").read_text())
    return 1 if any("error" in m for m in results) else 0


if __name__ == "__main__":
    sys.exit(main())
