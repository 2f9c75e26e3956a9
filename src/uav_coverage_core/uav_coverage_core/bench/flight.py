"""``uav-coverage bench --suite flight``: missions flown against the project's vehicle model.

Each mission is ``uav-coverage run --ros --mavlink sim --wait-for-arrival`` (one
``vehicle_sim`` per UAV, 5 m cells, ``speed`` m/s, greedy policy; the world follows the
vehicles, ``world.flown``), as a user runs it. Per mission, from its ``summary.json``: steps
and whether tau was reached, the flight time [s] (first state to the last round's close), the
largest position error [m] (a vehicle's reported position at a round's close from the centre
of its commanded cell), the rounds that waited for vehicles (and how many ran out the arrival
timeout), lagging and drift events, cells credited that no vehicle reached (from the vehicles'
own position reports: must be 0), the executed violations of the independent audit (swap and
separation, all kinds; must be 0) and the closest horizontal approach of two vehicles [m]
(their reported tracks, every UAV at one altitude). Missions: the demo (``scenarios/demo.yaml``, 4
UAVs on 30x30) and 8 UAVs on 50x50 (``--quick``: the demo only).
Writes ``flight.md`` and ``flight.json`` into ``--out`` (default reports/flight).
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from .common import markdown_table

ROOT = Path(__file__).resolve().parents[4]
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
COLUMNS = ("mission", "UAVs", "steps", "reached", "flight [s]", "max pos. error [m]",
           "rounds waited", "timeouts", "lagging", "drifts", "credited unreached",
           "separation viol.", "all viol.", "closest approach [m]", "wall [s]")


def missions(out: Path, quick: bool) -> list[Path]:
    """The scenario files flown: the demo, and (not quick) the 8-UAV 50x50 mission."""
    found = [ROOT / "scenarios" / "demo.yaml"]
    if not quick:
        out.mkdir(parents=True, exist_ok=True)
        (out / "flight50.yaml").write_text(BIG)
        found.append(out / "flight50.yaml")
    return found


def fly(scenario: Path, out: Path, speed: float) -> dict:
    """One mission flown by ``uav-coverage run --ros --mavlink sim --wait-for-arrival``."""
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "uav_coverage_core.cli.main", "run", "--ros",
                        "--scenario", str(scenario), "--policy", "greedy", "--out", str(out),
                        "--quiet", "--mavlink", "sim", "--wait-for-arrival", "--mavlink-linger",
                        "1", "--mavlink-param", f"sim_speed={speed:g}"],
                       capture_output=True, text=True)
    wall = time.monotonic() - t0
    if r.returncode != 0:
        return {"mission": scenario.stem, "error": f"exit {r.returncode}: {r.stderr[-600:]}"}
    s = json.loads((out / "summary.json").read_text())
    f = s.get("flight") or {}
    v = s["violations"]
    return {"mission": s["scenario"], "uavs": s["uavs"], "steps": s["steps_run"],
            "reached": s["reached"], "flight_time_s": f.get("flight_time_s"),
            "max_position_error_m": f.get("max_position_error_m"),
            "rounds_waited": f.get("rounds_waited"), "arrival_timeouts": f.get("arrival_timeouts"),
            "lagging": f.get("lagging"), "drifts": f.get("drifts"),
            "credited_unreached": f.get("credited_unreached"),
            "separation_violations": v.get("swap", 0) + v.get("separation", 0),
            "violations": sum(v.values()), "closest_approach_m": f.get("closest_approach_m"),
            "wall_s": round(wall, 1), "speed_mps": speed,
            "out": str(out)}


def row(m: dict) -> list:
    if "error" in m:
        return [m["mission"], "error"] + [""] * (len(COLUMNS) - 2)
    return [m["mission"], m["uavs"], m["steps"], m["reached"], m["flight_time_s"],
            m["max_position_error_m"], m["rounds_waited"], m["arrival_timeouts"], m["lagging"],
            m["drifts"], m["credited_unreached"], m["separation_violations"], m["violations"],
            m["closest_approach_m"], m["wall_s"]]


def line(m: dict) -> str:
    """One printed line per mission."""
    if "error" in m:
        return f"{m['mission']}: the run failed ({m['error']})"
    return (f"{m['mission']}: {m['uavs']} UAVs, {m['steps']} steps, reached {m['reached']}; "
            f"flight {m['flight_time_s']} s at {m['speed_mps']:g} m/s, largest position error "
            f"{m['max_position_error_m']} m, rounds waiting for vehicles {m['rounds_waited']} "
            f"({m['arrival_timeouts']} timed out), lagging {m['lagging']}, drifts {m['drifts']}; "
            f"cells credited that no vehicle reached {m['credited_unreached']}; separation "
            f"violations {m['separation_violations']} (all {m['violations']}), closest approach "
            f"of two vehicles {m['closest_approach_m']} m; wall {m['wall_s']} s")


def run_flight(out: Path, quick: bool = False, speed: float = 5.0,
               say: Callable[[str], None] = print) -> list[dict]:
    """Fly the missions, print a line each, write flight.md and flight.json into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for sc in missions(out, quick):
        m = fly(sc, out / sc.stem, speed)
        say(line(m))
        results.append(m)
    (out / "flight.json").write_text(json.dumps(results, indent=1) + "\n")
    text = ("# Flight against the vehicle model\n\n"
            f"`uav-coverage run --ros --mavlink sim --wait-for-arrival`, greedy, 5 m cells, "
            f"{speed:g} m/s; the world follows the vehicles.\n\n"
            + markdown_table(COLUMNS, [row(m) for m in results]) + "\n")
    (out / "flight.md").write_text(text)
    return results
