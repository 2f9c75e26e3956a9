"""``uav-coverage bench --suite swarm --coordination``: onboard and ground coordination side by
side (issue 23), over network namespaces, 8 greedy drones of radius 2 on 50x50, decision waves
with the coloured order (``world.order``):

- the plain rows: 0 ms, 20 +- 5 ms, 20 ms with 5 % loss, each flown with ``--coordination
  ground`` and ``onboard`` (round median and p95 from the ground's status in the bag; bytes
  received per drone and round; steps to tau; whether the trajectory is the loopback one, the
  headless mission; onboard: resyncs and whether every drone ended on one state);
- the ground killed at step 5 (onboard, 20 +- 5 ms): steps to tau as the drones saw them;
- one drone cut off 10 s at 35 +- 10 ms, 8 % loss, 1 mbit (both coordinations; a 50x50 grid of
  radius-1 drones, so the mission outlasts the cut): rounds where every drone missed, the
  resyncs of the cut-off drone.

Rows go into ``coordination.md`` and ``coordination.json`` in ``--out``.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

from .common import fmt, markdown_table
from .swarm import LINKS, SwarmConfig, _fly_or_error

N = 8
LOSSY = "delay=35ms,jitter=10ms,loss=8%,rate=1mbit"
ROWS = [("0ms", None), ("20±5ms", None), ("20ms+5%loss", None)]


def run_coordination(out: Path, cfg: SwarmConfig, say: Callable[[str], None] = print,
                     quick: bool = False) -> dict:
    runs = out / "runs" / "coordination"
    rows = []
    say(f"coordination: {N} drones, loopback reference (ground, coloured order)")
    ref = _fly_or_error(N, None, "loopback", "waves", "localhost", runs / "loopback", cfg,
                        order="waves")
    ref["coordination"] = "ground"
    rows.append(ref)
    links = [("20±5ms", LINKS["20±5ms"])] if quick else [(k, LINKS[k]) for k, _ in ROWS]
    for name, spec in links:
        for coord in ("ground", "onboard"):
            say(f"coordination: {coord}, link {name}")
            row = _fly(spec, name, coord, runs / f"{coord}-{name}", cfg)
            row["equal_to_loopback"] = (row.get("trajectories") == ref.get("trajectories")
                                        if "trajectories" in row else None)
            rows.append(row)
            say("  " + _line(row))
    if not quick:
        say("coordination: onboard, ground killed at step 5, link 20±5ms")
        row = _fly(LINKS["20±5ms"], "20±5ms", "onboard", runs / "onboard-kill-ground", cfg,
                   faults=("kill-sim@step5",))
        row["case"] = "ground killed at step 5"
        rows.append(row)
        say("  " + _line(row))
        for coord in ("ground", "onboard"):
            say(f"coordination: {coord}, uav1 cut off 10 s, link {LOSSY}")
            row = _fly(LOSSY, "35±10ms 8% 1mbit", coord, runs / f"{coord}-partition", cfg,
                       faults=("partition:uav1@step3+10s",), radius=1)
            row["case"] = "uav1 cut off 10 s at step 3"
            rows.append(row)
            say("  " + _line(row))
    result = {"drones": N, "rows": [{k: v for k, v in r.items() if k != "trajectories"}
                                    for r in rows]}
    out.mkdir(parents=True, exist_ok=True)
    (out / "coordination.json").write_text(json.dumps(result, indent=1, default=str))
    table = report_table(result)
    (out / "coordination.md").write_text(table + "\n")
    say(table)
    return result


def _fly(spec, name, coord, out, cfg, faults=(), radius=None) -> dict:
    import dataclasses

    c = cfg if radius is None else dataclasses.replace(cfg, radius=radius, max_steps=600)
    row = _fly_or_error(N, spec, name, "waves", "simple", out, c, order="waves",
                        coordination=coord, faults=faults)
    row.setdefault("coordination", coord)
    return row


def _line(r: dict) -> str:
    if "error" in r:
        return f"error: {r['error']}"
    ob = r.get("onboard") or {}
    return (f"drones' round median {fmt(r.get('drone_median_ms'))} ms, p95 "
            f"{fmt(r.get('drone_p95_ms'))} ms; ground's {fmt(r.get('median_ms'))} ms, rx/drone"
            f"/round {fmt(r.get('rx_bytes_per_drone_round'), 0)} B, steps {r.get('steps')}, "
            f"all-missing rounds {r.get('all_missing_rounds')}, equal "
            f"{r.get('equal_to_loopback')}, onboard {ob}")


def report_table(result: dict) -> str:
    header = ["case", "link", "coordination", "round median / p95 [ms] (drones)",
              "ground's round median / p95 [ms]",
              "rounds missing a UAV", "rounds all missed", "rx B/drone/round (max)",
              "steps to tau (drones)", "violations", "= loopback", "resyncs", "agree"]
    rows = []
    for r in result["rows"]:
        case = r.get("case", "no fault")
        if "error" in r:
            rows.append([case, r["link"], r.get("coordination", ""), "error: "
                         + r["error"][:80]] + [""] * 9)
            continue
        ob = r.get("onboard") or {}
        rx = r.get("rx_bytes_per_drone_round")
        eq = r.get("equal_to_loopback")
        rows.append([case, r["link"], r.get("coordination", "ground"),
                     f"{fmt(r.get('drone_median_ms'))} / {fmt(r.get('drone_p95_ms'))}",
                     f"{fmt(r['median_ms'])} / {fmt(r['p95_ms'])}",
                     r["missing_rounds"], r.get("all_missing_rounds"),
                     "-" if rx is None else f"{rx:.0f} ({r['rx_bytes_per_drone_round_max']:.0f})",
                     f"{r['steps']}" + (f" ({ob.get('steps_to_threshold')})" if ob else ""),
                     r["violations"], "-" if eq is None else ("yes" if eq else "no"),
                     ob.get("resyncs", "-"), ob.get("agree", "-")])
    return markdown_table(header, rows)
