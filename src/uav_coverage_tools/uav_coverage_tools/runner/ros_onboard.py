"""Onboard coordination, the runner's side (``RosMission.coordination == "onboard"``): the
policy nodes' extra parameters (the world they replicate, the round's rules, a status file
each), the drones' progress read from those files (the mission's progress when the ground
observer lags or is gone), and what summary.json's ``ros.onboard`` says."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Optional

ONBOARD_GROUND_GRACE_S = 10.0   # [s] onboard: how long the drones' end waits for the ground's
ONBOARD_DRONES_GRACE_S = 5.0    # [s] ... and the first drone done for the others to be


class OnboardMission:
    """Mixed into ``RosMission`` (its fields: out_dir, uav_ids, coordination, killed, ...)."""

    def drone_status_path(self, uid: int) -> Path:
        """Onboard coordination: UAV ``uid``'s policy node writes its replica's progress here."""
        return self.out_dir / f"status_uav{int(uid)}.json"

    def onboard_params(self, uid: int) -> dict:
        """A policy node's parameters under onboard coordination: the world it replicates
        (the flown scenario file, already with the run's overrides) and the round's rules."""
        if self.coordination != "onboard":
            return {}
        return {"coordination": "onboard", "scenario": str(self.scenario_path),
                "round_deadline_s": float(self.deadline_s), "max_retries": int(self.max_retries),
                "wait_for_publishers": len(self.uav_ids),
                "status_file": str(self.drone_status_path(uid)), **self.chain_params()}

    def _ground_caught_up(self, drones: dict, ground: Optional[dict], statuses: dict) -> bool:
        """Onboard: the mission is over once the drones are done and the ground observer has
        recorded the end too (or is gone, or still lags ``ONBOARD_GROUND_GRACE_S`` later)."""
        if not drones.get("done"):
            return False
        t = self.warned_t.setdefault("drones_done", time.monotonic())
        if not self._every_drone_done(statuses) and time.monotonic() - t < ONBOARD_DRONES_GRACE_S:
            return False        # the others close the last round a moment later
        if ground is None or ground.get("done") or "sim" in self.killed:
            return True
        return time.monotonic() - t > ONBOARD_GROUND_GRACE_S

    def read_drone_statuses(self) -> dict:
        """Each drone's last status file, read once a poll ({uid: status}; a file not yet
        written or half written is left out)."""
        statuses = {}
        for uid in self.uav_ids:
            try:
                statuses[uid] = json.loads(self.drone_status_path(uid).read_text())
            except (OSError, ValueError):
                continue
        return statuses

    def _every_drone_done(self, statuses: dict) -> bool:
        """Every drone whose node was not killed has written its final status (``statuses``:
        the poll's ``read_drone_statuses``)."""
        return all(statuses.get(uid, {}).get("done") for uid in self.uav_ids
                   if f"uav{uid}" not in self.killed)

    def drones_status(self, statuses: dict) -> Optional[dict]:
        """Onboard coordination: the most advanced drone's replica status (None: none yet) of
        the poll's ``statuses``, in the simulator's status fields (``missing``: the UAVs left
        out)."""
        best = None
        for st in statuses.values():
            if best is None or st["step"] > best["step"]:
                best = st
        if best is not None:
            best = {**best, "missing": best.get("absent", []), "rejected": []}
        return best


def onboard_report(mission) -> dict:
    """Onboard coordination: each drone's last replica status (step, tau step, fingerprint,
    resyncs, disagreements), whether they all agree, and the ground's counts from its status."""
    drones = {}
    for uid in mission.uav_ids:
        try:
            drones[str(uid)] = json.loads(mission.drone_status_path(uid).read_text())
        except (OSError, ValueError):
            continue
    for d in drones.values():
        d.pop("positions", None)
    flying = [d for d in drones.values() if d.get("uav_id") in d.get("alive", [])]
    taus = sorted({d["steps_to_threshold"] for d in flying})
    return {"drones": drones,
            "agree": len({(d["step"], d["fingerprint"]) for d in flying}) <= 1,
            "steps_to_threshold": taus[0] if len(taus) == 1 else taus,
            "resyncs": sum(int(d.get("resyncs", 0)) for d in drones.values()),
            "disagreement_rounds": max((int(d.get("disagreement_rounds", 0))
                                        for d in drones.values()), default=0)}


def replay_paths(scenario, paths: dict, policy: str = "replay"):
    """The ``headless.MissionResult`` of a mission flown onboard, rebuilt from a drone's
    final replica paths (``{uid: [[x, y], ...]}``, one cell a step from the UAV's start):
    the world of the same scenario and seed stepped with those moves, so summary.json (its
    audit, trajectories, coverage) can be written when the ground died before it recorded
    the mission."""
    from uav_coverage_core.world.compact import compact_masks
    from uav_coverage_core.world.world import World

    from .headless import MissionResult, StepRecord

    world = World(scenario)
    result = MissionResult(scenario, policy, world, initial_obstacles=world.obstacles.copy())
    result.positions.append(dict(world.positions()))
    compact = compact_masks(world.static)
    while not world.done:
        t = world.step
        before = dict(world.positions())
        moves = {}
        for uid in before:
            p = paths.get(str(uid)) or paths.get(uid) or []
            flown = len(world.uavs[uid].path)        # its next cell is the path's next one
            if len(p) > flown:
                moves[uid] = tuple(p[flown])
        obstacles_before = compact(world.obstacles)
        world.apply(moves)
        if world.step > 10 * scenario.max_steps:
            break
        result.records.append(StepRecord(
            t, before, {u: world.uavs[u].radius for u in before}, moves, {},
            {u: world.uavs[u].path[-1] for u in before}, dict(world.positions()),
            obstacles_before, compact(world.obstacles), 0.0))
        result.positions.append(dict(world.positions()))
    return result


def summary_from_drones(mission, scenario, policy: str, wall_s: float = 0.0):
    """summary.json's fields from the drones' replicas (``replay_paths`` of the first drone
    that finished with its paths), for an onboard mission whose ground recorded no state;
    None when it is not one or no drone finished."""
    from .headless import summary

    if getattr(mission, "coordination", "ground") != "onboard":
        return None
    for uid in mission.uav_ids:
        try:
            st = json.loads(mission.drone_status_path(uid).read_text())
        except (OSError, ValueError):
            continue
        if st.get("paths"):
            data = summary(replay_paths(scenario, st["paths"], policy))
            data["wall_time_s"] = float(wall_s)
            data.setdefault("ros", {})["summary_from"] = f"uav{uid}'s replica"
            return data
    return None
