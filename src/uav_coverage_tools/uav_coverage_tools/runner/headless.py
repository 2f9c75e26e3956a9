"""Run a mission without ROS: the world, a planner and the decision chain in one process.

Every step the planner decides on ``snapshot_roundtrip(world.snapshot())``, i.e. exactly the
Snapshot a ROS policy node rebuilds from the ``AgentStates`` message, so a headless mission and
a ROS mission of the same scenario, seed and policy take the same decisions.

The result keeps every step's positions, intents and action values; ``summary`` turns it into
plain JSON-ready data (the fields of ``summary.json``) after an independent audit of every
executed step; ``write_outputs`` writes the files (figures via ``runner.plots``).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from uav_coverage_core.planners.base import ActionValues, Decision, Planner, decide_team
from uav_coverage_core.scenario.model import Scenario
from uav_coverage_core.world.grid import Cell, chebyshev, in_grid
from uav_coverage_core.world.msg_codec import snapshot_roundtrip
from uav_coverage_core.world.snapshot import Snapshot
from uav_coverage_core.world.compact import CompactMask, compact_masks
from uav_coverage_core.world.world import VIOLATION_KINDS, World
from .plots import plot_coverage, plot_paths

# progress(step, coverage) after every step: step t reached, C(t) in [0, 1]
Progress = Callable[[int, float], None]
# on_decide(world at t, snapshot decided on, {uav id: Decision} in decision order), before the
# world applies the moves (e.g. a recorder writing the step's state and intents)
OnDecide = Callable[[World, Snapshot, dict[int, Decision]], None]


@dataclass(frozen=True)
class CompactValues:
    """A step record's copy of one UAV's ``ActionValues``: the candidates as an ``(K, 2)``
    int32 array of ``[x, y]``, the scores as float32, the source; the reasons are dropped
    (a taught run keeps them in its bag and traces). About 1/10 of the full object."""

    uav_id: int
    cells: np.ndarray
    scores: np.ndarray
    source: str

    @classmethod
    def of(cls, v: ActionValues) -> "CompactValues":
        return cls(int(v.uav_id), np.asarray(v.cells, dtype=np.int32).reshape(-1, 2),
                   np.asarray(v.scores, dtype=np.float32), str(v.source))

    def __len__(self) -> int:
        return int(self.scores.size)


@dataclass
class StepRecord:
    """One step t -> t+1: who was where at t, what each intended, what it ended on.

    before:   {uav id: cell at t} of the UAVs alive at t (the decision order's UAVs).
    radii:    {uav id: Chebyshev radius [cells]} of the same UAVs.
    intents:  {uav id: cell chosen by the planner}.
    values:   {uav id: the values it chose from}: ``CompactValues`` (cells and scores as
              arrays, no reasons) in headless runs, ActionValues when read from a bag.
    executed: {uav id: cell at t+1} of the same UAVs (also for one that failed at t+1).
    after:    {uav id: cell at t+1} of the UAVs alive at t+1 (joiners included).
    obstacles_before / obstacles_after: the obstacle maps at t and at t+1, indexed ``[y, x]``:
              ``(H, W)`` bool arrays, or (headless runs) ``world.compact.CompactMask``s, so
              the history of a big grid stays small (an unchanged map is one shared object).
    decision_s: wall time [s] of the team decision.
    """

    step: int
    before: dict[int, Cell]
    radii: dict[int, int]
    intents: dict[int, Cell]
    values: dict[int, "CompactValues | ActionValues"]
    executed: dict[int, Cell]
    after: dict[int, Cell]
    obstacles_before: "np.ndarray | CompactMask"
    obstacles_after: "np.ndarray | CompactMask"
    decision_s: float


@dataclass
class MissionResult:
    """A finished headless mission. ``positions[t]`` is {uav id: cell} at step t."""

    scenario: Scenario
    policy: str
    world: World
    records: list[StepRecord] = field(default_factory=list)
    positions: list[dict[int, Cell]] = field(default_factory=list)
    initial_obstacles: Optional[np.ndarray] = None
    wall_s: float = 0.0

    @property
    def coverage(self) -> list[float]:
        return list(self.world.coverage_history)


def run_mission(scenario: Scenario, planner: Planner, *,
                progress: Optional[Progress] = None,
                on_decide: Optional[OnDecide] = None) -> MissionResult:
    """Fly ``scenario`` with ``planner`` until C(t) >= tau, ``max_steps`` or no UAV is left.
    The planner is reset with the scenario's seed first."""
    t_start = time.perf_counter()
    planner.reset(scenario.seed)
    world = World(scenario)
    result = MissionResult(scenario, planner.name, world, initial_obstacles=world.obstacles.copy())
    result.positions.append(dict(world.positions()))
    compact = compact_masks(world.static)   # per-step maps: kB, not the whole grid
    while not world.done:
        snap = snapshot_roundtrip(world.snapshot())
        t0 = time.perf_counter()
        decisions = decide_team(planner, snap)
        decision_s = time.perf_counter() - t0
        if on_decide is not None:
            on_decide(world, snap, decisions)
        before = {a.id: a.cell for a in snap.agents}
        intents = {uid: d.cell for uid, d in decisions.items()}
        world.apply(intents)
        executed = {uid: world.uavs[uid].path[-1] for uid in before}
        after = dict(world.positions())
        radii = {a.id: a.radius for a in snap.agents}
        result.records.append(StepRecord(snap.step, before, radii, intents,
                                         {uid: CompactValues.of(d.values)
                                          for uid, d in decisions.items()},
                                         executed, after, compact(snap.obstacles),
                                         compact(world.obstacles), decision_s))
        result.positions.append(after)
        if progress is not None:
            progress(world.step, world.coverage_history[-1])
    result.wall_s = time.perf_counter() - t_start
    return result


def audit(result: MissionResult) -> dict[str, int]:
    """Count executed violations, checked independently of the world's own checks: at t=0
    and after every step, each UAV inside the grid, off obstacles, on its own cell; every move
    within the UAV's radius and onto a cell free at t; no two UAVs swapping cells or passing
    closer than the scenario's ``min_separation`` in the air (sampled along the segments,
    blamed on the later UAV of the pair). Each (UAV, kind, step) counts once."""
    w, h = result.scenario.width, result.scenario.height
    counts = {k: 0 for k in VIOLATION_KINDS}

    def check_state(cells: dict[int, Cell], obstacles: np.ndarray, found: set) -> None:
        seen: dict[Cell, int] = {}
        for uid, c in cells.items():
            if not in_grid(c, w, h):
                found.add((uid, "outside"))
                continue
            if obstacles[c[1], c[0]]:
                found.add((uid, "obstacle"))
            if c in seen:
                found.add((uid, "collision"))
            seen[c] = uid

    found: set = set()
    check_state(result.positions[0] if result.positions else {}, result.initial_obstacles, found)
    for _, kind in found:
        counts[kind] += 1
    for rec in result.records:
        found = set()
        check_state(rec.executed, rec.obstacles_before, found)
        for uid, c in rec.executed.items():
            if in_grid(c, w, h) and chebyshev(c, rec.before[uid]) > rec.radii[uid]:
                found.add((uid, "too_far"))
        found |= air_conflicts(rec.before, rec.executed, result.scenario.min_separation)
        check_state(rec.after, rec.obstacles_after, found)
        for _, kind in found:
            counts[kind] += 1
    return counts


def air_conflicts(before: dict[int, Cell], after: dict[int, Cell], min_sep: float,
                  samples: int = 1001) -> set:
    """``{(uav, 'swap' | 'separation')}`` of one step's moves, by sampling both straight
    segments at ``samples`` common instants (not the world's closed form)."""
    found = set()
    ids = sorted(u for u in after if u in before)
    s = np.linspace(0.0, 1.0, samples)[:, None]
    for k, i in enumerate(ids):
        pi = np.asarray(before[i], float) + s * (np.asarray(after[i], float) - before[i])
        for j in ids[k + 1:]:
            if before[i] == before[j] or after[i] == after[j]:
                continue                      # a collision, counted as such
            if before[i] == after[j] and before[j] == after[i] and before[i] != after[i]:
                found.add((j, "swap"))
                continue
            gap = max(max(min(before[i][a], after[i][a]) - max(before[j][a], after[j][a]),
                          min(before[j][a], after[j][a]) - max(before[i][a], after[i][a]))
                      for a in (0, 1))
            if gap >= min_sep:
                continue                      # the segments' boxes are too far apart
            pj = np.asarray(before[j], float) + s * (np.asarray(after[j], float) - before[j])
            d = np.hypot(*(pi - pj).T)
            if d.min() < min(min_sep, d[0]) - 1e-6:
                found.add((j if before[j] != after[j] else i, "separation"))
    return found


def trajectories(positions: list[dict[int, Cell]],
                 records: Optional[list[StepRecord]] = None) -> dict[str, list[list[int]]]:
    """{uav id (str): [[t, x, y], ...]}: every UAV's cell at every step it flew, including the
    cell it reached at the step it failed (taken from ``records`` where given)."""
    out: dict[str, list[list[int]]] = {}
    for t, cells in enumerate(positions):
        for uid, (x, y) in cells.items():
            out.setdefault(str(uid), []).append([t, int(x), int(y)])
    for rec in records or ():
        t = rec.step + 1
        for uid, (x, y) in rec.executed.items():
            if uid not in rec.after:  # failed at t: it still flew to this cell
                out.setdefault(str(uid), []).append([t, int(x), int(y)])
    for pts in out.values():
        pts.sort()
    return out


def _cells(mask: np.ndarray) -> list[list[int]]:
    ys, xs = np.nonzero(mask)
    return [[int(x), int(y)] for x, y in zip(xs, ys)]


def decision_stats(times_s: list[float]) -> dict:
    """Team decision time [ms]: median, p95, mean, max over the steps (zeros for none)."""
    if not times_s:
        return {"median_ms": 0.0, "p95_ms": 0.0, "mean_ms": 0.0, "max_ms": 0.0, "count": 0}
    ms = np.asarray(times_s) * 1e3
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "mean_ms": float(ms.mean()), "max_ms": float(ms.max()), "count": int(ms.size)}


def vanished_fields(steps: list[int]) -> dict:
    """``free_area_vanished`` (the steps of ``World.free_area_vanished``) and a warning saying
    why tau was not counted there, when the transient obstacles ever hid most of the field."""
    steps = list(steps)
    if not steps:
        return {}
    return {"free_area_vanished": steps, "warnings": [
        f"the free area vanished at {len(steps)} step(s), first at step {steps[0]}: the "
        "transient obstacles (obstacles.dynamic.appear_rate, lifetime) hid more cells than "
        "were left free, so C(t) there measured a remnant of the field and did not count as "
        "reaching tau"]}


def summary(result: MissionResult) -> dict:
    """The JSON-ready summary of a mission (the fields of ``summary.json``).

    Cells are ``[x, y]``; ``steps`` is the first t with C(t) >= tau, or None; ``violations``
    come from ``audit`` (must all be 0), ``rejected`` counts the requested moves the world
    refused and settled; ``final_map`` holds what ``paths.png`` needs."""
    world, sc = result.world, result.scenario
    steps = world.steps_to_threshold()
    free = ~world.obstacles
    return {
        "scenario": sc.name,
        "policy": result.policy,
        "seed": sc.seed,
        "uavs": len(sc.uavs),
        "radii": [u.radius for u in sc.uavs],
        "grid": {"width": sc.width, "height": sc.height},
        "threshold": float(sc.threshold),
        "max_steps": sc.max_steps,
        "on_failure": sc.on_failure,
        **({} if sc.decision_order == "id" else {"decision_order": sc.decision_order}),
        **({} if sc.ground is None else {"ground": sc.ground.params()}),   # map's place
        "steps": steps,
        "reached": steps is not None,
        "steps_run": world.step,
        "final_coverage": float(world.coverage_history[-1]),
        "coverage": [float(c) for c in world.coverage_history],
        "violations": audit(result),
        "rejected": dict(world.rejected),
        "lower_bound": world.lower_bound(),
        "area_bound": world.area_bound(),
        "events_log": [dict(e) for e in world.events_log],
        **vanished_fields(world.vanished_steps),
        "wall_time_s": float(result.wall_s),
        "decision_time": decision_stats([r.decision_s for r in result.records]),
        "trajectories": trajectories(result.positions, result.records),
        "final_map": {
            "static_obstacles": _cells(world.static),
            "obstacles": _cells(world.obstacles),
            "uncovered_free": _cells(free & ~world.covered),
        },
    }


def write_outputs(result: "MissionResult | dict", out_dir: str | Path,
                  flown: Optional[dict] = None) -> dict[str, Path]:
    """Write ``summary.json``, ``coverage.png`` and ``paths.png`` into ``out_dir`` (created).

    ``result`` is a MissionResult or a summary dict with at least ``scenario``, ``policy``,
    ``grid`` {width, height}, ``threshold``, ``coverage``, ``events_log``, ``trajectories``
    ({uav id: [[t, x, y], ...]}) and optionally ``final_map`` (lists of ``[x, y]`` under
    ``static_obstacles``, ``obstacles``, ``uncovered_free``), so the ROS mission runner can
    hand in its own plain data (and ``flown``: the vehicles' tracks, {uav: [[t_s, x, y], ...]},
    drawn with the summary's ``commanded_trajectories``). Returns {"summary", "coverage",
    "paths"}: the file paths."""
    data = summary(result) if isinstance(result, MissionResult) else result
    missing = [k for k in ("scenario", "policy", "grid", "threshold", "coverage", "events_log",
                           "trajectories") if k not in data]
    if missing:
        raise ValueError(f"summary lacks the field(s) {', '.join(missing)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"summary": out / "summary.json", "coverage": out / "coverage.png",
             "paths": out / "paths.png"}
    paths["summary"].write_text(json.dumps(data, indent=1) + "\n")
    label = f"{data['scenario']} - {data['policy']}"
    plot_coverage(data["coverage"], data["threshold"], data["events_log"], paths["coverage"],
                  title=f"coverage: {label}")
    fmap = data.get("final_map") or {}
    end = len(data["coverage"]) - 1
    plot_paths(data["grid"]["width"], data["grid"]["height"], data["trajectories"],
               paths["paths"], static_obstacles=fmap.get("static_obstacles", ()),
               obstacles=fmap.get("obstacles", ()), uncovered_free=fmap.get("uncovered_free"),
               end_step=end, title=f"paths at t = {end}: {label}",
               commanded=data.get("commanded_trajectories") if flown else None, flown=flown)
    return paths
