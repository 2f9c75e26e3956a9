"""Benchmark the resident memory of the ROS node processes of a mission (issue 15, item 9):
how many UAVs one host can carry over ROS (`uav-coverage run --ros` starts one policy node
per UAV, plus the simulator and the recorder).

Flies ``--uavs`` UAVs on a 20 x 20 grid with each ``--backend`` (greedy, expert, student) through
``runner.ros_mission.RosMission`` (real processes, a ROS domain of its own, LOCALHOST
discovery), samples every node's ``VmRSS`` (``/proc/PID/status``) while the mission runs and
prints the largest per node kind (and its Pss, shared pages split), and the UAVs that ``--host-gb`` of memory carries.

    make test PYTEST_ARGS=...   # (sets the ROS environment), or with it sourced:
    python benchmarks/bench_node_memory.py [--uavs 4] [--backend greedy student] [--json F]
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path


def rss_mb(pid: int) -> float:
    """VmRSS [MB] of process ``pid`` (0 once it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def pss_mb(pid: int) -> float:
    """Pss [MB] of process ``pid`` (shared pages split between their users; 0 once gone)."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def measure(backend: str, uavs: int, folder: Path) -> dict:
    from uav_coverage_tools.runner.ros_mission import RosMission, pick_domain

    side = 20
    lines = [f"name: memory-{backend}", "seed: 1", f"grid: {{width: {side}, height: {side}}}",
             "threshold: 0.99", "max_steps: 40", "uavs:"]
    lines += [f"  - {{id: {u}, radius: 1, start: [{u}, 0]}}" for u in range(uavs)]
    sc = folder / f"{backend}.yaml"
    sc.write_text("\n".join(lines) + "\n")
    domain = pick_domain({}, ids=range(150, 200))
    peak: dict[str, float] = {}
    peak_pss: dict[str, float] = {}
    mission = RosMission(sc.resolve(), (folder / backend).resolve(), policy=backend,
                         uav_ids=tuple(range(uavs)), step_period_s=0.1, domain=domain)
    with mission:
        mission.start()
        end = time.monotonic() + 90
        while time.monotonic() < end:
            for name, p in mission.procs.items():
                if p.popen is not None:
                    kind = "policy" if name.startswith("uav") else name
                    peak[kind] = max(peak.get(kind, 0.0), rss_mb(p.popen.pid))
                    peak_pss[kind] = max(peak_pss.get(kind, 0.0), pss_mb(p.popen.pid))
            st = mission.status()
            if st is not None and st.get("done"):
                break
            time.sleep(0.2)
    return ({k: round(v, 1) for k, v in sorted(peak.items())},
            {k: round(v, 1) for k, v in sorted(peak_pss.items())})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--uavs", type=int, default=4, help="policy nodes per mission")
    parser.add_argument("--backend", nargs="+", default=["greedy", "expert", "student"])
    parser.add_argument("--host-gb", type=float, default=16.0,
                        help="host memory for the 'UAVs carried' figure")
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = parser.parse_args(argv)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for backend in args.backend:
            peak, pss = measure(backend, args.uavs, Path(tmp))
            fixed = peak.get("sim", 0.0) + peak.get("recorder", 0.0)
            per_uav = peak.get("policy", 0.0)
            carried = int((args.host_gb * 1024 - fixed) // per_uav) if per_uav else None
            out[backend] = {"peak_rss_mb": peak, "peak_pss_mb": pss, "uavs_in_host": carried}
            print(f"{backend}: policy node {per_uav:.0f} MB (Pss {pss.get('policy', 0):.0f}), "
                  f"simulator {peak.get('sim', 0):.0f} MB, recorder "
                  f"{peak.get('recorder', 0):.0f} MB (peak VmRSS, {args.uavs} UAVs) -> about "
                  f"{carried} UAVs in {args.host_gb:g} GB by VmRSS")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
