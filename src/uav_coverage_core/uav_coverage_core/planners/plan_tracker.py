"""The onboard lane plan: what the student sees of a multi-step coverage plan.

A one-step policy cannot follow a sweep it cannot see: the student's action feature
``plan_steps`` (``features.encoder``) is, per candidate cell, the number of steps [steps] the move
costs against the lane plan of the built-in expert (``planners.expert``: one region per UAV,
swept in lanes of the footprint's width; 0 for the plan's next waypoint). ``PlanTracker``
keeps that plan across a mission and gives those costs.

It is the expert's own plan bookkeeping (without its memory of what it advised, so the plan
depends on the snapshots alone), run beside whichever policy flies: it is made from the
snapshot at the first decision (and again when the UAVs change, covered cells are lost, a step
is skipped, or a UAV is far from its route), and it follows the UAVs wherever they actually go.
Every input is in the snapshot and the earlier claims, and the plan is deterministic, so every
policy node of a swarm, the headless runner and the training pipeline (which replays each
episode's steps in order) compute the same costs. A node that restarts mid-mission makes its
plan from the state it finds (it may then differ from its neighbours' until they replan too).

Training and flying feed it the same sequence of snapshots (each step's, in order); the costs
of a UAV's candidates depend on the plan alone (not on this step's claims), so a node that
scores only its own UAV gets the costs the headless runner gets for that UAV.
"""
from __future__ import annotations

import numpy as np

from ..world.snapshot import Snapshot
from .expert import ExpertPlanner


class PlanTracker:
    """The lane plan across one mission; ``costs`` per decision (see the module docstring)."""

    def __init__(self):
        self._expert = ExpertPlanner(track_advice=False)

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
