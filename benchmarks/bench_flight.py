"""Missions flown against the project's vehicle model: the script form of ``uav-coverage bench
--suite flight`` (``uav_coverage_core.bench.flight``: the demo and 8 UAVs on 50x50, run --ros
--mavlink sim --wait-for-arrival, 5 m cells; flight time, largest position error, rounds
waiting for vehicles, cells credited that no vehicle reached, separation violations).

    .venv/bin/python benchmarks/bench_flight.py [--quick] [--speed 5] [--out reports/flight]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_coverage_core.bench.flight import run_flight


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the demo mission only")
    ap.add_argument("--speed", type=float, default=5.0, help="vehicle speed [m/s] (5)")
    ap.add_argument("--out", default="reports/flight", help="where the runs and flight.md go")
    args = ap.parse_args()
    results = run_flight(Path(args.out), quick=args.quick, speed=args.speed)
    return 1 if any("error" in m for m in results) else 0


if __name__ == "__main__":
    sys.exit(main())
