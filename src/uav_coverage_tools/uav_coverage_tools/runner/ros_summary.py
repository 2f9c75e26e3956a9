"""The summary of a mission flown over ROS, from its bag alone (no rclpy).

The bag's ``/swarm/state`` messages give every UAV's cell and the obstacles at every step,
``/swarm/intents`` what each UAV asked for (and how long it took), ``/swarm/status`` the
missing UAVs and the round times, ``/uavN/rejection`` the refused moves. They are turned into
the headless runner's step records, so the same independent ``audit`` counts violations and
``summary.json`` has the headless fields (plus ``ros``: round times, missing UAVs).

When the world follows the vehicles (``world.flown``), state t commands the cells and the
world's cell of step t is settled only when its round closes: it is read from state t+1's
paths (the same as state t's cells when nothing was corrected); the cells as commanded go to
``commanded_trajectories`` when any differ.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from uav_coverage_core.bags.reader import MissionRecord, read_mission
from uav_coverage_core.scenario.model import Scenario
from uav_coverage_core.world.reasons import REASON_CODES, reason_kind
from uav_coverage_core.world.msg_codec import agent_moves, moves_path
from uav_coverage_core.world.world import World, no_free_cell_reason
from .headless import (MissionResult, StepRecord, audit, decision_stats, trajectories,
                       vanished_fields)


def _agents(states) -> dict[int, object]:
    return {int(a.id): a for a in states.agents}


def _msg_path(states, a) -> tuple:
    """The cells agent ``a`` of an AgentStates message has flown, oldest first."""
    moves = agent_moves(states, a)
    if len(moves):
        return moves_path(int(a.x), int(a.y), moves, int(states.width))
    w = max(int(states.width), 1)
    return tuple((int(i) % w, int(i) // w) for i in a.path)


def settled(steps, commanded: list[dict]) -> list[dict]:
    """The world's cell of each UAV at each recorded step, as settled when the step's round
    closed (``world.flown``): the next state's path at that step where there is one."""
    out = [dict(c) for c in commanded]
    for i in range(len(steps) - 1):
        if int(steps[i + 1].step) != int(steps[i].step) + 1:
            continue
        nxt = _agents(steps[i + 1].states)
        for uid in out[i]:
            a = nxt.get(uid)
            path = _msg_path(steps[i + 1].states, a) if a is not None else ()
            if len(path) >= 2:
                out[i][uid] = path[-2]
    return out


def step_records(record: MissionRecord) -> tuple[list[dict], list[StepRecord], list[dict]]:
    """``(positions, records, events_log)`` of the recorded mission: positions[i] {uav: cell}
    of the alive UAVs at the i-th recorded step (as settled, ``settled``); one StepRecord per
    pair of consecutive steps; failures and joins as the world logs them ({step, fail} /
    {step, join, cell})."""
    steps = record.steps
    recorded = settled(steps, commanded_cells(record))
    positions = _dense_positions(steps, recorded)
    records: list[StepRecord] = []
    events: list[dict] = []
    for i in range(len(steps) - 1):
        s0, s1 = steps[i], steps[i + 1]
        if int(s1.step) != int(s0.step) + 1:
            continue      # states lost between them (a recorder restart): no step to audit
        a0, a1 = _agents(s0.states), _agents(s1.states)
        final: dict[int, object] = {}
        first_ms: dict[int, float] = {}
        for rec in s0.intents:        # arrival order: the last attempt wins
            final[rec.uav_id] = rec
            if rec.attempt == 0:
                first_ms.setdefault(rec.uav_id, rec.decision_time_ms)
        before = recorded[i]
        executed = {uid: (int(a1[uid].x), int(a1[uid].y)) for uid in before if uid in a1}
        records.append(StepRecord(
            step=int(s0.step), before=before,
            radii={uid: int(a0[uid].radius) for uid in before},
            intents={uid: r.cell for uid, r in final.items() if uid in before},
            values={uid: r.values for uid, r in final.items() if uid in before},
            executed=executed, after=recorded[i + 1],
            obstacles_before=s0.snapshot.obstacles, obstacles_after=s1.snapshot.obstacles,
            decision_s=sum(first_ms.values()) / 1e3))
        for uid in sorted(before):
            if uid in a1 and not a1[uid].alive:
                events.append({"step": int(s1.step), "fail": uid})
        for uid in sorted(recorded[i + 1]):
            if uid not in before:
                events.append({"step": int(s1.step), "join": uid,
                               "cell": list(recorded[i + 1][uid])})
    return positions, records, events


def commanded_cells(record: MissionRecord) -> list[dict]:
    """{uav: cell} of the alive UAVs in each recorded state, as it commanded them."""
    return [{uid: (int(a.x), int(a.y)) for uid, a in _agents(s.states).items() if a.alive}
            for s in record.steps]


def _dense_positions(steps, recorded: list[dict]) -> list[dict]:
    """One {uav: cell} per step from step 0 to the last recorded: a step whose state was
    lost (a recorder restart) is rebuilt from the next recorded snapshot's paths (every UAV's
    path holds one cell per step since it started)."""
    if not steps:
        return []
    by_step = {int(s.step): (s, cells) for s, cells in zip(steps, recorded)}
    out: list[dict] = []
    nxt = None
    for t in range(int(steps[-1].step), -1, -1):    # from step 0: a cut bag may start later
        if t in by_step:
            nxt = by_step[t][0]
            out.append(by_step[t][1])
            continue
        cells = {}
        for a in nxt.snapshot.agents:
            k = len(a.path) - 1 - (int(nxt.step) - t)
            if k >= 0:
                cells[a.id] = tuple(a.path[k])
        out.append(cells)
    return out[::-1]


def rejection_counts(bag_dir: Path) -> dict[str, int]:
    """Rejections in the bag by kind (every ``*/rejection`` topic)."""
    from rosbags.highlevel import AnyReader

    from uav_coverage_core.bags.typestore import mission_typestore

    counts = {k: 0 for k in REASON_CODES}
    with AnyReader([Path(bag_dir)], default_typestore=mission_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic.endswith("/rejection")]
        if not conns:     # (rosbags reads every topic for an empty list)
            return counts
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            counts[reason_kind(msg.reason)] += 1
    return counts


def _with_blocked_joins(events: list[dict], scenario: Scenario, last_step: int) -> list[dict]:
    """``events`` plus a ``join_blocked`` entry (as the world logs it) for each scenario join
    due by ``last_step`` whose UAV did not appear at its step: it found no free cell."""
    joined = {(e["join"], e["step"]) for e in events if "join" in e}
    extra = [{"step": e.step, "join_blocked": e.join.id, "reason": no_free_cell_reason(e.join.id)}
             for e in scenario.events
             if e.join is not None and e.step <= last_step and (e.join.id, e.step) not in joined]
    return sorted(events + extra, key=lambda e: e["step"])


def _cells(mask: np.ndarray) -> list[list[int]]:
    ys, xs = np.nonzero(mask)
    return [[int(x), int(y)] for x, y in zip(xs, ys)]


def vanished_steps(record: MissionRecord, scenario: Scenario) -> list[int]:
    """The recorded steps whose free area vanished (``World.free_area_vanished``, read from
    the states: the dynamic obstacle cells less the movers are the transient ones)."""
    static = len(set(scenario.static_obstacles))
    out = []
    for s in record.steps:
        obstacles = s.snapshot.obstacles
        hidden = int(np.count_nonzero(obstacles)) - static - scenario.dynamic.count
        if hidden > 0 and hidden > int(np.count_nonzero(~obstacles)):
            out.append(int(s.step))
    return out


def summary_from_bag(bag_dir: str | Path, scenario: Scenario, policy: str,
                     wall_s: float = 0.0, record: Optional[MissionRecord] = None) -> dict:
    """summary.json's fields (as ``headless.summary`` gives them) for the mission in the bag."""
    bag_dir = Path(bag_dir)
    record = read_mission(bag_dir) if record is None else record
    if not record.steps:
        raise ValueError(f"the bag {bag_dir} holds no /swarm/state: the mission never started")
    numbers = [s.step for s in record.steps]
    gaps = sorted(set(range(0, numbers[-1] + 1)) - set(numbers))   # a restarted recorder's loss
    positions, records, events = step_records(record)
    events = _with_blocked_joins(events, scenario, int(record.steps[-1].step))
    last = record.steps[-1].states
    h, w = record.steps[-1].snapshot.covered.shape
    result = MissionResult(scenario, policy, world=None, records=records, positions=positions,
                           initial_obstacles=record.steps[0].snapshot.obstacles)
    coverage = [float(c) for c in last.coverage_history]
    vanished = vanished_steps(record, scenario)
    status = record.final_status
    if status is not None and int(status.step) == int(last.step):
        steps: Optional[int] = int(status.steps_to_threshold)
        steps = None if steps < 0 else steps
        done = bool(status.done)
    else:
        tau = np.float32(scenario.threshold)
        steps = next((t for t, c in enumerate(coverage) if c >= tau and t not in vanished),
                     None)
        done = False
    obstacles, covered = record.steps[-1].snapshot.obstacles, record.steps[-1].snapshot.covered
    static = np.zeros((h, w), dtype=bool)
    for x, y in scenario.static_obstacles:
        static[y, x] = True
    rounds = [float(s.status.round_time_ms) for s in record.steps[1:] if s.status is not None]
    missing = {str(s.step): [int(u) for u in s.status.missing]
               for s in record.steps if s.status is not None and len(s.status.missing)}
    disagree = {str(s.step): int(getattr(s.status, "plan_disagreements", 0))
                for s in record.steps
                if s.status is not None and getattr(s.status, "plan_disagreements", 0)}
    rejected = rejection_counts(bag_dir)
    commanded = commanded_cells(record)
    extra = ({"commanded_trajectories": trajectories(commanded)}
             if len(commanded) == len(positions) and commanded != positions else {})
    bound_world = World(scenario)
    return {
        "scenario": scenario.name, "policy": policy, "seed": scenario.seed,
        "uavs": len(scenario.uavs), "radii": [u.radius for u in scenario.uavs],
        "grid": {"width": scenario.width, "height": scenario.height},
        "threshold": float(scenario.threshold), "max_steps": scenario.max_steps,
        "on_failure": scenario.on_failure,
        **({} if scenario.decision_order == "id" else {"decision_order": scenario.decision_order}),
        **({} if scenario.ground is None else {"ground": scenario.ground.params()}),
        "steps": steps, "reached": steps is not None, "steps_run": int(last.step),
        "final_coverage": coverage[-1] if coverage else 0.0, "coverage": coverage,
        "violations": audit(result),
        "rejected": {k: v for k, v in rejected.items() if k != "stale"},
        "lower_bound": bound_world.lower_bound(),
        "area_bound": bound_world.area_bound(),
        "events_log": events, **vanished_fields(vanished), "wall_time_s": float(wall_s),
        "decision_time": decision_stats([r.decision_s for r in records]),
        "trajectories": trajectories(positions, records),
        "final_map": {"static_obstacles": _cells(static), "obstacles": _cells(obstacles),
                      "uncovered_free": _cells(~obstacles & ~covered)},
        "ros": {"done": done, "states": record.counts.get("/swarm/state", 0),
                "intents": record.counts.get("/swarm/intents", 0),
                "statuses": record.counts.get("/swarm/status", 0), "state_gaps": gaps,
                "round_time": decision_stats([r / 1e3 for r in rounds]),
                "missing": missing, "stale_rejections": rejected["stale"],
                "plan_disagreements": disagree},
        **extra,
    }



def add_flight(data: dict, flight_file: str | Path) -> Optional[dict]:
    """With the world following the vehicles: summary.json's ``flight`` from the simulator's
    ``flight_file`` (flight time [s], largest position error [m], rounds that waited for the
    vehicles, arrival timeouts, lagging and drift events, cells credited that no vehicle
    reached) into ``data``. Returns the vehicles' tracks for ``paths.png`` (None: no file)."""
    import json

    path = Path(flight_file)
    if not path.is_file():
        return None
    try:
        flight = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        data.setdefault("warnings", []).append(f"{path}: unreadable ({e}); no flight figures")
        return None
    tracks = flight.pop("tracks", {})
    from uav_coverage_core.world.flown import closest_approach
    near = closest_approach(tracks, float(flight.get("cell_size_m", 1.0)))
    flight["closest_approach_m"] = round(near, 3) if near != float("inf") else None
    for key in ("lag_events", "drift_events"):
        flight[key] = flight.get(key, [])[:50]
    data["flight"] = flight
    return tracks


def flight_line(f: dict) -> str:
    """One line of summary.json's ``flight``."""
    return (f"flight: {f.get('flight_time_s')} s, largest position error "
            f"{f.get('max_position_error_m')} m, {f.get('rounds_waited')} rounds waited for "
            f"vehicles ({f.get('arrival_timeouts')} timed out), {f.get('lagging')} lagging, "
            f"{f.get('drifts')} drifts, {f.get('credited_unreached')} cells credited that no "
            f"vehicle reached, closest approach of two vehicles {f.get('closest_approach_m')} m")
