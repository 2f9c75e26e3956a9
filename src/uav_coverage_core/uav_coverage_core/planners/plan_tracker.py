"""The onboard lane plan: what the student sees of a multi-step coverage plan.

A one-step policy cannot follow a sweep it cannot see: the student's action feature
``plan_steps`` (``features.encoder``) is, per candidate cell, the number of steps [steps] the move
costs against the lane plan of the built-in expert (``planners.expert``: one region per UAV,
swept in lanes of the footprint's width; 0 for the plan's next waypoint). ``PlanTracker``
keeps that plan across a mission and gives those costs.

It is the expert's own plan bookkeeping (without its memory of what it advised, so the plan
depends on the snapshots alone), run beside whichever policy flies: it is made from the
snapshot at the first decision (and again when the UAVs change, covered cells are lost, a step
is skipped, or a UAV is far from its route and got no closer to its next waypoint), and it
follows the UAVs wherever they actually go. A move towards a waypoint several moves away,
through cells that are not waypoints, follows the plan: a plan follower in transit keeps it.
Every input is in the snapshot and the earlier claims, and the plan is deterministic, so every
policy node of a swarm, the headless runner and the training pipeline (which replays each
episode's steps in order) compute the same costs.

A node that restarts mid-mission, or misses states, cannot rebuild the plan the others made
steps ago: it makes its plan from the state it finds. ``fingerprint`` makes that observable
(each intent carries it): the simulator counts the intents of a round whose fingerprint is not
the swarm's most common one and, when any differ, moves the state's ``plan_epoch`` to the next
step; every tracker whose plan was made at another epoch plans again from that state, so all
agree again one round later. The plan thus depends only on the states since the last epoch,
which every node has (the state is latched for late joiners).

Training and flying feed it the same sequence of snapshots (each step's, in order); the costs
of a UAV's candidates depend on the plan alone (not on this step's claims), so a node that
scores only its own UAV gets the costs the headless runner gets for that UAV.
"""
from __future__ import annotations

import zlib

import numpy as np

from ..world.snapshot import Snapshot
from .expert import ExpertPlanner

# the plans a tracker can keep (a model names its own: ``planners.student.plan_kind``):
#   auto   the detour rule picks lanes or regions (the students up to 2026-12-24 were trained
#          on it; a node makes it in milliseconds)
#   flown  the expert's own choice: each kind of ``expert.FLOWN_KINDS`` flown whole from the
#          snapshot by the teacher's planner, the fastest kept (what the expert teacher flies;
#          such a plan costs a few headless flights: 0.2 s on Table II grids, seconds on
#          161 x 63). Chosen when a plan is made from the state (the first decision, the UAVs
#          changed, coverage lost, a new epoch); a UAV gone off its route gets a new plan of
#          the kind in use, in milliseconds, where the teacher flies the kinds again
TRACKER_KINDS = ("auto", "flown")
DEFAULT_TRACKER_KIND = "auto"


class PlanTracker:
    """The lane plan across one mission; ``costs`` per decision (see the module docstring).
    ``plan_kind``: which plan (``TRACKER_KINDS``); a student reads the one it was trained on."""

    def __init__(self, plan_kind: str = DEFAULT_TRACKER_KIND):
        if plan_kind not in TRACKER_KINDS:
            raise ValueError(f"plan_kind must be one of {', '.join(TRACKER_KINDS)}, got "
                             f"{plan_kind!r}")
        self.plan_kind = plan_kind
        self._expert = ExpertPlanner(track_advice=False, plan_kind=plan_kind,
                                     refly_off_route=False)

    def reset(self) -> None:
        """Forget the plan (a new mission)."""
        self._expert.reset()

    @property
    def plans_made(self) -> int:
        return self._expert.plans_made

    def costs(self, snap: Snapshot, uav_id: int) -> np.ndarray:
        """Steps [steps] each of ``snap.actions(uav_id)`` costs against the plan (0: the next
        waypoint; when the UAV's route is done, the steps to the nearest uncovered cell the
        other routes do not sweep). Advances the plan to ``snap``; feed the snapshots of a
        mission in order. The earlier UAVs' claims this step do not change the costs."""
        return self._expert.plan_costs(snap, uav_id)

    def fingerprint(self) -> int:
        """A uint32 hash (CRC-32) of the whole plan state: the UAVs, the epoch and step it is
        at, and per UAV its region, route, next waypoint and stuck count. Equal plans give
        equal fingerprints in every process; 0 only before the first plan."""
        st = self._expert._state
        if st is None:
            return 0
        h = zlib.crc32(repr((st.key, int(st.epoch), int(st.step))).encode())
        for uid in sorted(st.tracks):
            tr = st.tracks[uid]
            rg = tr.region
            region = (int(rg.x0), int(rg.x1), int(rg.y0), int(rg.y1)) if rg is not None else ()
            cells = [tr.last_cell or (-1, -1), tr.on_route or (-1, -1)]
            head = (int(uid), int(tr.radius), region, int(tr.ptr), int(tr.stuck))
            h = zlib.crc32(repr(head).encode(), h)
            h = zlib.crc32(np.asarray(cells + list(tr.route), dtype=np.int32).tobytes(), h)
        return h or 1


def disagreements(fingerprints) -> int:
    """How many of a round's plan fingerprints (one per UAV; 0: no plan) differ from the most
    common non-zero one (ties: the smallest value). 0 when all plans agree."""
    counts: dict[int, int] = {}
    for f in fingerprints:
        if int(f):
            counts[int(f)] = counts.get(int(f), 0) + 1
    if not counts:
        return 0
    mode = min(counts, key=lambda f: (-counts[f], f))
    return sum(counts.values()) - counts[mode]


def plan_fingerprint(planner) -> int:
    """The fingerprint of the onboard lane plan a planner decided on (its ``plan``, a
    ``PlanTracker``, as the student keeps); 0 for a planner without one."""
    plan = getattr(planner, "plan", None)
    return plan.fingerprint() if isinstance(plan, PlanTracker) else 0
