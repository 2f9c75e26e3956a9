"""``uav-coverage bench --suite flight``: missions flown against the project's vehicle model in
wind and GNSS noise.

Each mission is ``uav-coverage run --ros --mavlink sim --wait-for-arrival`` (one
``vehicle_sim`` per UAV, the multicopter model, 5 m cells, ``speed`` m/s; the world follows
the vehicles, ``world.flown``), as a user runs it, over a grid of conditions: steady wind
``W`` m/s (from the west, toward east) with gusts of standard deviation ``GUST_FRACTION x W``
(``sim_wind=0,W``, ``sim_gust``), GNSS noise ``N`` m (``sim_gps_noise``), per scenario and
policy (greedy, student). The full grid: wind 0, 2, 5, 8, 12 x noise 0, 1, 2 x the demo and
8 UAVs on 50x50 x greedy and student (60 missions, some 3 to 5 minutes each); ``--quick``:
the demo, greedy and student, at (0, 0), (8, 2) and (12, 2). Per mission, from its
``summary.json``: steps and whether tau was reached (and the steps over the calm-air mission's
of the same scenario and policy), the flight time [s] (first state to the last round's close), the
largest position error [m] (a vehicle's reported position at a round's close from the centre
of its commanded cell), the rounds that waited for vehicles (and how many ran out the arrival
timeout), lagging and drift events, cells credited that no vehicle reached (from the vehicles'
own position reports: must be 0), the executed violations of the independent audit (swap and
separation, all kinds; must be 0) and the closest horizontal approach of two vehicles [m]
(their reported tracks, every UAV at one altitude); from the logs: the vehicles that could
not hold their cell and were landed (the bridge's line, with the wind it met), how each vehicle
ended (``vehicle_sim``'s end line: mode, armed, on the ground), and how far the vehicles'
reported tracks went outside the geofence (the grid's box plus ``geofence_margin_m``, 5 m):
while armed (the bridges' ``armed`` flags in the flight file: an autopilot's fence acts only
then) and in any report (a landed vehicle's reports wander with the GNSS noise).
Writes ``flight.md``, ``flight.json`` and ``flight.png`` into ``--out`` (default reports/flight).
"""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Optional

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
COLUMNS = ("mission", "policy", "wind [m/s]", "GNSS [m]", "UAVs", "steps", "reached",
           "steps / calm", "flight [s]", "max pos. error [m]", "timeouts", "lagging", "drifts",
           "credited unreached", "all viol.", "closest approach [m]", "landed (wind)",
           "ended", "outside fence, armed [m]", "any report outside [m]", "ended outside [m]",
           "wall [s]")
WINDS = (0.0, 2.0, 5.0, 8.0, 12.0)        # [m/s] steady wind at 10 m
NOISES = (0.0, 1.0, 2.0)                  # [m] GNSS error, standard deviation per axis
POLICIES = ("greedy", "student")
QUICK = ((0.0, 0.0), (8.0, 2.0), (12.0, 2.0))   # (wind, noise) of --quick
GUST_FRACTION = 0.2                       # gusts: standard deviation = this x the wind
FENCE_MARGIN_M = 5.0                      # the bridges' geofence_margin_m (bridge.yaml)


def missions(out: Path, quick: bool, names=None) -> list[Path]:
    """The scenario files flown: the demo, and (not quick) the 8-UAV 50x50 mission
    (``names``: those of demo, flight50 instead)."""
    names = names or (["demo"] if quick else ["demo", "flight50"])
    found = [ROOT / "scenarios" / "demo.yaml"] if "demo" in names else []
    if "flight50" in names:
        out.mkdir(parents=True, exist_ok=True)
        (out / "flight50.yaml").write_text(BIG)
        found.append(out / "flight50.yaml")
    return found


def conditions(quick: bool, winds=None, noises=None) -> list[tuple[float, float]]:
    """The (wind [m/s], GNSS noise [m]) pairs flown; calm air (0, 0) always first."""
    if winds is None and noises is None and quick:
        pairs = list(QUICK)
    else:
        pairs = [(float(w), float(n)) for w in (WINDS if winds is None else winds)
                 for n in (NOISES if noises is None else noises)]
    return [(0.0, 0.0)] + [p for p in pairs if p != (0.0, 0.0)]


END = re.compile(r"vehicle_sim: end: mode (\w+), (armed|disarmed), (airborne|on the ground) "
                 r"at (\S+),(\S+),(\S+) m")


def vehicle_ends(logs: Path) -> dict:
    """uav -> (mode, armed, on the ground, distance from home [m]) from each vehicle's log."""
    out = {}
    for f in sorted(logs.glob("vehicle*.log")):
        m = None
        for m in END.finditer(f.read_text(errors="replace")):
            pass
        if m is not None:
            n, e = float(m.group(4)), float(m.group(5))
            out[int(f.stem[len("vehicle"):])] = (m.group(1), m.group(2) == "armed",
                                                 m.group(3) == "on the ground", math.hypot(n, e))
    return out


def landed_lines(logs: Path) -> list[str]:
    """The bridges' 'cannot hold' lines (the vehicles landed in wind, with the wind met)."""
    lines = []
    for f in sorted(logs.glob("bridge*.log")) + sorted(logs.glob("*bridge*.log")):
        lines += [ln.split("]: ", 1)[-1] for ln in f.read_text(errors="replace").splitlines()
                  if "cannot hold cell" in ln]
    return sorted(set(lines))


def outside_fence_m(tracks: dict, width: int, height: int, cell_m: float,
                    armed: Optional[dict] = None) -> float:
    """How far [m] the reported tracks went past the geofence (grid box + margin); 0: never.
    ``armed`` (a flight file's changes of each vehicle's armed flag): only the reports made
    while the vehicle was armed count, as an autopilot's fence acts only then (a landed,
    disarmed vehicle's reports wander with the GNSS noise); a vehicle with no armed record
    counts every report."""
    worst = 0.0
    for uid, tr in tracks.items():
        changes = (armed or {}).get(str(uid))
        for t, fx, fy in tr:
            if changes and not _armed_at(changes, t):
                continue
            dx = max(-0.5 - fx, fx - (width - 0.5), 0.0) * cell_m
            dy = max(-0.5 - fy, fy - (height - 0.5), 0.0) * cell_m
            worst = max(worst, max(dx, dy) - FENCE_MARGIN_M)     # a box, as geo.Geofence
    return round(max(worst, 0.0), 2)


def _armed_at(changes: list, t: float) -> bool:
    """The armed flag at t [s] from its changes ``[[t, armed], ...]`` (before the first:
    not armed)."""
    state = False
    for tc, value in changes:
        if tc > t:
            break
        state = bool(value)
    return state


def run_tracks(run: Path) -> dict:
    """The vehicles' reported tracks of a run folder (its simulator's flight.json)."""
    try:
        return json.loads((run / "flight.json").read_text()).get("tracks") or {}
    except (OSError, ValueError):
        return {}


def fly(scenario: Path, out: Path, speed: float, policy: str = "greedy", wind: float = 0.0,
        noise: float = 0.0) -> dict:
    """One mission flown by ``uav-coverage run --ros --mavlink sim --wait-for-arrival``."""
    t0 = time.monotonic()
    sim = [f"sim_speed={speed:g}", f"sim_wind=0,{wind:g}", f"sim_gust={GUST_FRACTION * wind:g}",
           f"sim_gps_noise={noise:g}"]
    cmd = [sys.executable, "-m", "uav_coverage_tools.cli.main", "run", "--ros", "--scenario",
           str(scenario), "--policy", policy, "--out", str(out), "--quiet", "--mavlink", "sim",
           "--wait-for-arrival", "--mavlink-linger", "1"]
    for p in sim:
        cmd += ["--mavlink-param", p]
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - t0
    base = {"mission": scenario.stem, "policy": policy, "wind_mps": wind, "noise_m": noise}
    if not (out / "summary.json").is_file():
        return {**base, "error": f"exit {r.returncode}: {r.stderr[-600:]}"}
    s = json.loads((out / "summary.json").read_text())
    f = s.get("flight") or {}
    v = s["violations"]
    ends = vehicle_ends(out / "logs")
    grid = s.get("grid") or {}
    width, height = grid.get("width"), grid.get("height")
    tracks, cell_m = run_tracks(out), float(f.get("cell_size_m") or 5.0)
    if width is None:
        from uav_coverage_core.scenario.loader import load_scenario

        sc = load_scenario(scenario)
        width, height = sc.width, sc.height
    return {**base, "uavs": s["uavs"], "steps": s["steps_run"], "reached": s["reached"],
            "exit": r.returncode, "flight_time_s": f.get("flight_time_s"),
            "max_position_error_m": f.get("max_position_error_m"),
            "rounds_waited": f.get("rounds_waited"), "arrival_timeouts": f.get("arrival_timeouts"),
            "lagging": f.get("lagging"), "drifts": f.get("drifts"),
            "credited_unreached": f.get("credited_unreached"),
            "separation_violations": v.get("swap", 0) + v.get("separation", 0),
            "violations": sum(v.values()), "closest_approach_m": f.get("closest_approach_m"),
            "landed_in_wind": landed_lines(out / "logs"),
            "ends": {str(u): list(e) for u, e in sorted(ends.items())},
            "outside_fence_m": outside_fence_m(tracks, width, height, cell_m, f.get("armed")),
            "outside_fence_any_m": outside_fence_m(tracks, width, height, cell_m),
            "ended_outside_m": outside_fence_m({u: tr[-1:] for u, tr in tracks.items()}, width,
                                               height, cell_m),
            "wall_s": round(wall, 1), "speed_mps": speed, "out": str(out)}


def ended(m: dict) -> str:
    """How the vehicles ended: 'N landed, M airborne (modes)'."""
    ends = m.get("ends") or {}
    if not ends:
        return "?"
    ground = sum(1 for e in ends.values() if e[2])
    air = sorted({e[0] for e in ends.values() if not e[2]})
    return f"{ground} landed, {len(ends) - ground} airborne" + (f" ({'/'.join(air)})" if air else "")


def row(m: dict) -> list:
    head = [m["mission"], m["policy"], f"{m['wind_mps']:g}", f"{m['noise_m']:g}"]
    if "error" in m:
        return head + ["error"] + [""] * (len(COLUMNS) - 5)
    return head + [m["uavs"], m["steps"], m["reached"], m.get("steps_over_calm", ""),
                   m["flight_time_s"], m["max_position_error_m"], m["arrival_timeouts"],
                   m["lagging"], m["drifts"], m["credited_unreached"], m["violations"],
                   m["closest_approach_m"], len(m["landed_in_wind"]), ended(m),
                   m["outside_fence_m"], m.get("outside_fence_any_m", ""),
                   m.get("ended_outside_m", ""), m["wall_s"]]


def line(m: dict) -> str:
    """One printed line per mission."""
    what = f"{m['mission']} {m['policy']} wind {m['wind_mps']:g} m/s, GNSS {m['noise_m']:g} m"
    if "error" in m:
        return f"{what}: the run failed ({m['error']})"
    return (f"{what}: {m['uavs']} UAVs, {m['steps']} steps (x{m.get('steps_over_calm', '?')} "
            f"calm), reached {m['reached']}; flight {m['flight_time_s']} s, largest position "
            f"error {m['max_position_error_m']} m, timeouts {m['arrival_timeouts']}, lagging "
            f"{m['lagging']}, drifts {m['drifts']}; credited unreached {m['credited_unreached']}; "
            f"violations {m['violations']}, closest approach {m['closest_approach_m']} m; "
            f"landed in wind {len(m['landed_in_wind'])}, ended {ended(m)}, outside the fence "
            f"{m['outside_fence_m']} m while armed ({m.get('outside_fence_any_m', '?')} m any "
            f"report, at the end {m.get('ended_outside_m', '?')} m); wall {m['wall_s']} s")


def run_flight(out: Path, quick: bool = False, speed: float = 5.0,
               say: Callable[[str], None] = print, winds=None, noises=None, policies=None,
               scenarios=None, names=None) -> list[dict]:
    """Fly the grid, print a line each, write flight.md, flight.json, flight.png into ``out``.
    ``winds`` / ``noises`` / ``policies``: subsets of the grid; ``scenarios``: scenario files,
    ``names``: of the two missions (demo, flight50)."""
    out.mkdir(parents=True, exist_ok=True)
    results, calm = [], {}
    for sc in scenarios or missions(out, quick, names):
        for policy in policies or POLICIES:
            for wind, noise in conditions(quick, winds, noises):
                tag = f"{sc.stem}_{policy}_w{wind:g}_n{noise:g}"
                m = fly(Path(sc), out / tag, speed, policy, wind, noise)
                if "error" not in m:
                    if (wind, noise) == (0.0, 0.0):
                        calm[(sc.stem, policy)] = m["steps"]
                    c = calm.get((sc.stem, policy))
                    m["steps_over_calm"] = round(m["steps"] / c, 3) if c else None
                say(line(m))
                results.append(m)
                (out / "flight.json").write_text(json.dumps(results, indent=1) + "\n")
    text = ("# Flight in wind and GNSS noise\n\n"
            "`uav-coverage run --ros --mavlink sim --wait-for-arrival`, 5 m cells, "
            f"{speed:g} m/s, the multicopter vehicle model; wind from the west with gusts of "
            f"{GUST_FRACTION:g} x the wind (standard deviation); the world follows the "
            "vehicles.\n\n" + markdown_table(COLUMNS, [row(m) for m in results]) + "\n")
    landed = [ln for m in results for ln in m.get("landed_in_wind", [])]
    if landed:
        text += "\nVehicles landed because they could not hold their cell:\n\n"
        text += "".join(f"- {ln}\n" for ln in landed)
    (out / "flight.md").write_text(text)
    try:
        from .flight_plot import plot_flight

        plot_flight(results, out / "flight.png")
    except ImportError as e:        # matplotlib missing: the table is still there
        say(f"no plot: {e}")
    return results
