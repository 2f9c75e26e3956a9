"""The first decision of a student model, tried at load (issue 25): a model whose weights are
NaN (or that saturates far outside its scale) loads, has the right shapes and would fly a
whole mission on scores the planner clips to 0 without a word. ``first_decision_problem``
encodes the first decision of a small fixed mission (``PROBE``) exactly as a flight would,
runs the network once and says what is wrong with its raw ``q``; the CLI (``run_checks``) and
the policy node (``uav_policy_node.backend``) refuse such a model with that one line.

The network's ``q`` is Q scaled to [0, 1] (``features.onnx_io.Q_SCALE``); the planner clips
it, so a trained model may stray a little past either end, never by ``Q_MARGIN`` or more.
"""
from __future__ import annotations

import numpy as np

from ..scenario.model import Scenario, UavSpec
from ..world.world import World

Q_MARGIN = 1.0      # raw q allowed in (-Q_MARGIN, 1 + Q_MARGIN); the shipped: 0.05..1.26
# the first decision of this mission is what the probe runs: 3 UAVs of radii 1..3 near a
# wall on a 16 x 16 grid (every input of the network non-zero: claims, neighbours, obstacles)
PROBE = Scenario(name="probe", seed=0, width=16, height=16,
                 static_obstacles=tuple((8, y) for y in range(3, 12)),
                 uavs=(UavSpec(0, 1, (2, 2)), UavSpec(1, 2, (5, 6)), UavSpec(2, 3, (12, 12))))


def first_decision_problem(planner) -> str:
    """'' when ``planner`` (a ``StudentPlanner``) gives a finite ``q`` in range for every
    candidate of UAV 1's first decision in ``PROBE`` (UAV 0 has claimed its cell), else what
    is wrong. The planner's own state (its lane plan) is not touched."""
    world = World(PROBE)
    snap = world.snapshot()
    claimed = {0: (3, 3)}
    inputs, cells = planner.encode_inputs(snap, 1, claimed, None)
    q = np.asarray(planner.q_values(inputs), dtype=np.float64)[0, :len(cells)]
    bad = ~np.isfinite(q)
    if bad.any():
        return (f"its first decision gives {int(bad.sum())} of {len(cells)} values that are not "
                f"finite ({q[bad][0]!r}): the weights are broken; retrain or re-export it")
    lo, hi = float(q.min()), float(q.max())
    if lo <= -Q_MARGIN or hi >= 1.0 + Q_MARGIN:
        return (f"its first decision gives values {lo:.3g}..{hi:.3g}, far outside the scaled "
                f"Q range 0..1: it was not trained for this encoder; retrain or re-export it")
    return ""
