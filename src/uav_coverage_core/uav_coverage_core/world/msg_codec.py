"""Snapshot <-> message fields, ROS-free and duck-typed.

``uav_coverage_msgs/AgentStates`` carries the world a decision is made on. The simulator fills a
message from ``states_fields(world_snapshot)``; the policy node and the training pipeline (which
reads the same messages back from bags with ``rosbags``) rebuild the Snapshot with
``snapshot_from_states(msg)``. Works on rclpy messages and on rosbags-deserialized ones alike,
so the policy node and training decide on identical inputs.
"""
from __future__ import annotations

import numpy as np

from .grid import index_cell
from .snapshot import AgentView, Snapshot


def states_fields(snap: Snapshot, all_agents: list[dict] | None = None) -> dict:
    """The AgentStates fields of a snapshot. ``all_agents`` (optional) adds dead UAVs as dicts
    ``{id, x, y, radius, alive=False, path}``; alive ones come from ``snap.agents``."""
    w = snap.width
    agents = [{"id": a.id, "x": a.cell[0], "y": a.cell[1], "radius": a.radius, "alive": True,
               "path": [c[1] * w + c[0] for c in a.path]} for a in snap.agents]
    if all_agents:
        alive = {a["id"] for a in agents}
        agents += [a for a in all_agents if a["id"] not in alive]
    agents.sort(key=lambda a: a["id"])
    return {
        "step": snap.step,
        "decision_order": list(snap.order),
        "agents": agents,
        "width": snap.width,
        "height": snap.height,
        "threshold": float(snap.threshold),
        "obstacles": snap.obstacles.astype(np.uint8).ravel(),
        "covered": snap.covered.astype(np.uint8).ravel(),
        "coverage_history": np.asarray(snap.coverage_history, dtype=np.float32),
    }


def snapshot_from_states(msg) -> Snapshot:
    """Rebuild the Snapshot from an AgentStates message (rclpy or rosbags object)."""
    w, h = int(msg.width), int(msg.height)
    obstacles = np.asarray(msg.obstacles, dtype=np.uint8).reshape(h, w).astype(bool)
    covered = np.asarray(msg.covered, dtype=np.uint8).reshape(h, w).astype(bool)
    by_id = {int(a.id): a for a in msg.agents}
    agents = []
    for uid in msg.decision_order:
        a = by_id[int(uid)]
        if not a.alive:
            continue
        path = tuple(index_cell(int(i), w) for i in a.path) or ((int(a.x), int(a.y)),)
        agents.append(AgentView(int(a.id), (int(a.x), int(a.y)), int(a.radius), path))
    # float32 on the wire: keep the history as the message holds it so both sides agree
    history = tuple(float(c) for c in np.asarray(msg.coverage_history, dtype=np.float32))
    return Snapshot(int(msg.step), w, h, float(np.float32(msg.threshold)), obstacles, covered,
                    tuple(agents), history)


def snapshot_roundtrip(snap: Snapshot) -> Snapshot:
    """The snapshot as a receiver of its message sees it (float32 threshold and history).
    The headless runner decides on this, so headless and ROS missions are identical."""
    class _Msg:
        pass

    fields = states_fields(snap)
    m = _Msg()
    for k, v in fields.items():
        setattr(m, k, v)
    agents = []
    for a in fields["agents"]:
        o = _Msg()
        for k, v in a.items():
            setattr(o, k, v)
        agents.append(o)
    m.agents = agents
    return snapshot_from_states(m)
