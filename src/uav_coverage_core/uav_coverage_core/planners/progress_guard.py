"""A guard that keeps a learned policy from standing still while cells are left to cover.

A network scores moves; nothing in it promises progress. On a map unlike its training data a
student can settle on moves that cover nothing and lead nowhere (a student of this project
once held a 161 x 63 warehouse team near its launch site at 24 % for 500 steps). The guard
reads only the snapshot, so every node of a swarm, and the headless run, apply it alike:

- the team is **stalled** when the coverage C(t) has not grown over the last ``steps`` steps
  (``stalled_for``: the steps since it last grew, from ``snap.coverage_history``);
- stalled for ``steps`` or more, a UAV keeps to the candidates that make progress
  (``progress_mask``): a move that covers a cell (``gain`` > 0), one strictly closer over the
  move graph to a cell still to cover (``uncovered_dist`` below the stay's), or the lane
  plan's own move (the cheapest ``plan_steps``: the plan the teacher flew);
- stalled for ``2 * steps`` or more, the plan's move no longer counts (the plan may be what
  holds the UAV): only a gain or a move closer.

The network still ranks the candidates it keeps (``guard_scores``: the order of its scores is
kept within each group, every kept candidate above every other). Where no candidate makes
progress the scores stand as they are. Under the second stage every UAV either covers a cell or
gets closer to one, so the coverage grows again within about D / r steps (D the map's
diameter over the move graph).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

STALL_STEPS = 4          # [steps] no coverage growth this long: the guard acts
HOLD_STEPS = 30          # [steps] and keeps acting this long after the stall ended
GUARD_REASON = "progress guard: no gain, no way closer, off the plan"
# the actions features it reads (features.encoder's ACTION_NAMES order)
STAY, PLAN_STEPS, GAIN, UNCOVERED_DIST = 4, 8, 9, 13


def stalled_for(history: Sequence[float]) -> int:
    """Steps since the coverage history last grew (0 when it grew at the latest step or there
    is no history; the whole history's length - 1 when it never grew)."""
    h = np.asarray(history, dtype=np.float64)
    if h.size < 2:
        return 0
    grew = np.nonzero(h[1:] > h[:-1] + 1e-12)[0]
    last = int(grew[-1]) + 1 if grew.size else 0
    return int(h.size - 1 - last)


def progress_mask(actions: np.ndarray, stage: int, use_plan: bool) -> np.ndarray:
    """Which candidates (rows of the encoder's ``actions`` features, K x 15) make progress:
    a gain, a move strictly closer to the cells still to cover than staying, or, at stage 1
    with a plan (``use_plan``), the plan's cheapest move."""
    a = np.asarray(actions)
    keep = a[:, GAIN] > 0
    stay = np.nonzero(a[:, STAY] > 0.5)[0]
    if stay.size:
        keep |= a[:, UNCOVERED_DIST] < a[stay[0], UNCOVERED_DIST] - 1e-9
    if stage == 1 and use_plan:
        keep |= a[:, PLAN_STEPS] <= a[:, PLAN_STEPS].min() + 1e-9
    return keep


def longest_recent_stall(history: Sequence[float], hold: int) -> int:
    """The longest run of steps without coverage growth among the runs still going on or
    ended within the last ``hold`` steps (0 if none)."""
    h = [float(v) for v in history]
    last, best, start = len(h) - 1, 0, 0      # start: the step it last grew at (0: the start)
    for i in range(1, len(h)):
        if h[i] > h[i - 1] + 1e-12:
            if i >= last - hold:              # the run before it ended recently enough
                best = max(best, i - start - 1)
            start = i
    return max(best, last - start) if last > 0 else 0


def guard_stage(history: Sequence[float], steps: int = STALL_STEPS,
                hold: int = HOLD_STEPS) -> int:
    """0 (off), 1 (a stall of ``steps`` or more going on or ended within the last ``hold``
    steps) or 2 (one of ``2 * steps`` or more)."""
    if steps <= 0:
        return 0
    # the last hold + 2 steps + 2 values decide it (a longer run is seen at 2 steps or more):
    # a decision converts a few dozen values, not the whole mission's
    s = longest_recent_stall(history[-(hold + 2 * steps + 2):], hold)
    return 2 if s >= 2 * steps else 1 if s >= steps else 0


def guard_scores(scores: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, bool]:
    """Scores [0, 100] with every kept candidate above every other, each group's order kept:
    kept 1 + 0.99 s, others s / 101. Unchanged (and False) when all or none are kept."""
    keep = np.asarray(keep, dtype=bool)
    if keep.all() or not keep.any():
        return scores, False
    s = np.asarray(scores, dtype=np.float64)
    return np.where(keep, 1.0 + 0.99 * s, s / 101.0), True
