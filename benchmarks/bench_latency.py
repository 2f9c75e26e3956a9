"""Decision latency of the student: ONNX Runtime (1 thread) vs the same network in torch eager
(1 thread), in one run, on a real encoded decision at G = 35, N = 8, K = 49, and the whole
decision (plan update, encoding, network) at G = 35, N = 8 and G = 60, N = 12 ("large").

A thin wrapper of ``uav_coverage_tools.bench.latency`` (also ``uav-coverage bench --suite
latency --json``). Prints one JSON object: onnx_ms, torch_ms, speedup, encode_ms,
plan_update_ms, plan_ms, decision_ms, replanned, large, model, model_bytes, params, grid, agents, actions, runs, targets, versions.

  python benchmarks/bench_latency.py [--onnx models/student.onnx] [--d 64] [--runs 300]

With ``--onnx`` the file is timed and the torch side is its architecture (``model_config``
metadata) with fresh weights: latency does not depend on the weights' values.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Optional

from uav_coverage_tools.bench.latency import run_latency


def main(argv: Optional[list[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--onnx", help="time this exported model instead of a fresh export")
    p.add_argument("--d", type=int, default=64, help="embedding width of a fresh network")
    p.add_argument("--runs", type=int, default=300, help="timed calls per measurement")
    p.add_argument("--warmup", type=int, default=30, help="untimed calls first")
    a = p.parse_args(argv)
    print(json.dumps(run_latency(a.onnx, a.d, a.runs, a.warmup)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
