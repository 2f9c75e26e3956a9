"""The recorder is telemetry (issue 15, item 15): when it dies mid-mission the swarm flies on,
the runner starts a new recorder into a new bag part, and after the mission the parts (the cut
one read up to its cut) are merged into ``--out/bag``, one complete bag that ``rosbags``
reads. ROS-free.

Layout while a mission runs: ``bag/`` until the first restart; then ``bag.parts/0`` (the cut
bag, moved), ``bag.parts/1``, ... (one per restart). ``merge_parts`` writes ``bag/`` from
them and removes ``bag.parts/``. What was lost (the steps whose state no recorder heard, and
what a SIGKILL cut off: at most one chunk) is in summary.json's ``ros.recorder``.
"""
from __future__ import annotations

import shutil
import sys
from typing import Optional

PARTS_DIR = "bag.parts"
MAX_RESTARTS = 5     # a recorder that keeps dying is a broken set-up: the mission stops


def restart_recorder(mission, exit_status: int, status: Optional[dict]) -> None:
    """Start a new recorder of ``mission`` (a ``RosMission``) into the next bag part."""
    from .ros_processes import RosMissionError

    if len(mission.recorder_restarts) >= MAX_RESTARTS:
        raise RosMissionError(f"the recorder died {MAX_RESTARTS + 1} times (last exit status "
                              f"{exit_status}; log: {mission.procs['recorder'].log})")
    parts = mission.out_dir / PARTS_DIR
    if not parts.exists():
        parts.mkdir()
        if mission.bag_dir.exists():
            mission.bag_dir.rename(parts / "0")
    k = len([p for p in parts.iterdir() if p.is_dir()])
    step = int(status.get("step", 0)) if status else 0
    mission.recorder_restarts.append({"step": step, "exit_status": int(exit_status),
                                      "part": k})
    print(f"warning: the recorder exited with status {exit_status} at step {step}; the "
          f"mission flies on, a new recorder writes bag part {k}", file=sys.stderr)
    mission._start("recorder", "uav_coverage_sim", "recorder_node",
                   params={"bag_path": str(parts / str(k))})


def merge_parts(mission) -> Optional[dict]:
    """After the mission: merge ``bag.parts/*`` into ``mission.bag_dir`` (None when the
    recorder never restarted); the ``ros.recorder`` section of summary.json."""
    from uav_coverage_core.bags.recover import merge_bags

    parts = mission.out_dir / PARTS_DIR
    if not parts.is_dir():
        return None
    folders = sorted((p for p in parts.iterdir() if p.is_dir() and any(p.glob("*.mcap"))),
                     key=lambda p: int(p.name))
    n, per_topic = merge_bags(folders, mission.bag_dir)
    shutil.rmtree(parts)
    return {"restarts": list(mission.recorder_restarts), "parts": len(folders),
            "messages": n}
