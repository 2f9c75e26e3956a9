"""Separation in the air: two UAVs flying their moves of one step at the same time.

Every UAV flies at the same altitude, from its cell's centre to its target's centre, in a
straight line during the step: at time ``s`` in [0, 1] of the step UAV i is at
``a_i + s (b_i - a_i)`` [cells]. Two moves conflict when
* ``swap``: each moves onto the other's cell (they would meet half way), or
* ``separation``: their closest approach (Euclidean, cells) is below ``min_sep`` and below
  the distance they start the step at, so a move never counts against a pair that is already
  that close and keeps its distance (staying in place always passes; two UAVs may end a step
  next to each other, 1 cell apart, with ``min_sep`` = 1).
A shared target is a collision (``World.check_moves``), not one of these.

The UAV to blame (who must decide again): of a mover and a UAV that stays, the mover; of two
movers, the later in the decision order (the earlier claimed first).

``min_sep`` [cells] is the scenario's ``min_separation`` (default ``DEFAULT_MIN_SEPARATION``:
1 cell, i.e. 5 m at 5 m cells: no crossing, no swap, no passing through a neighbour's cell; 0
turns the separation check off, swaps are always refused). At most ``MAX_MIN_SEPARATION``: a
conflict then stays within the reach the decision waves (``planners.waves``) wait for.
"""
from __future__ import annotations

import math
from typing import Iterable, Optional

from .grid import Cell

from ..scenario.model import DEFAULT_MIN_SEPARATION, MAX_MIN_SEPARATION  # noqa: F401
KINDS = ("swap", "separation")
_EPS = 1e-9


def closest_approach(a0: Cell, a1: Cell, b0: Cell, b1: Cell) -> float:
    """The smallest distance [cells] between two points flying ``a0 -> a1`` and ``b0 -> b1``
    over the same interval at constant speeds (closed form of min |r0 + s v|, s in [0, 1])."""
    rx, ry = a0[0] - b0[0], a0[1] - b0[1]
    vx = (a1[0] - a0[0]) - (b1[0] - b0[0])
    vy = (a1[1] - a0[1]) - (b1[1] - b0[1])
    vv = vx * vx + vy * vy
    s = 0.0 if vv == 0 else min(1.0, max(0.0, -(rx * vx + ry * vy) / vv))
    return math.hypot(rx + s * vx, ry + s * vy)


def conflict(a0: Cell, a1: Cell, b0: Cell, b1: Cell, min_sep: float) -> Optional[str]:
    """'swap', 'separation' or None for the moves ``a0 -> a1`` and ``b0 -> b1`` (see module)."""
    if a1 == b1:
        return None                                   # a collision, reported as such
    a_moves, b_moves = a0 != a1, b0 != b1
    if not (a_moves or b_moves):
        return None
    if a_moves and b_moves and a0 == b1 and a1 == b0:
        return "swap"
    if min_sep <= 0:
        return None
    # boxes of the two segments further apart than min_sep on one axis: no conflict
    if (min(a0[0], a1[0]) - max(b0[0], b1[0]) >= min_sep
            or min(b0[0], b1[0]) - max(a0[0], a1[0]) >= min_sep
            or min(a0[1], a1[1]) - max(b0[1], b1[1]) >= min_sep
            or min(b0[1], b1[1]) - max(a0[1], a1[1]) >= min_sep):
        return None
    d = closest_approach(a0, a1, b0, b1)
    start = math.hypot(a0[0] - b0[0], a0[1] - b0[1])
    if d < min_sep - _EPS and d < start - _EPS:
        return "separation"
    return None


def pair_conflicts(order: Iterable[int], starts: dict[int, Cell], targets: dict[int, Cell],
                   min_sep: float) -> list[tuple[int, str, int]]:
    """``[(culprit, kind, other)]`` for every conflicting pair of ``order`` (see module)."""
    ids = list(order)
    out = []
    for k, i in enumerate(ids):
        a0, a1 = starts[i], targets[i]
        for j in ids[k + 1:]:
            b0, b1 = starts[j], targets[j]
            kind = conflict(a0, a1, b0, b1, min_sep)
            if kind is None:
                continue
            if b0 != b1:
                out.append((j, kind, i))              # j moves (and is later): j's
            else:
                out.append((i, kind, j))              # only i moves
    return out


def separation_blocked(cell: Cell, candidates: Iterable[Cell], others: Iterable[tuple[Cell, Cell]],
                       reach: int, min_sep: float) -> set[Cell]:
    """The candidates of a UAV at ``cell`` (moving at most ``reach`` cells) whose move would
    conflict with one of ``others`` (``(start, target)`` of the UAVs it would be blamed
    against: the earlier UAVs' claims, the undecided UAVs staying)."""
    near = near_moves(cell, others, reach, min_sep)
    if not near:
        return set()
    return {c for c in candidates if c != cell
            and any(conflict(cell, c, b0, b1, min_sep) for b0, b1 in near)}


def near_moves(cell: Cell, others: Iterable[tuple[Cell, Cell]], reach: int,
               min_sep: float) -> list[tuple[Cell, Cell]]:
    """Those of ``others`` that a move of at most ``reach`` cells from ``cell`` could
    conflict with: the Chebyshev gap from ``cell`` to the box of their move is below
    ``reach + max(min_sep, 1)`` (the gap is below a positive limit when, on each axis, one
    end of the box lies within the limit on each side)."""
    limit = reach + max(min_sep, 1.0)
    cx, cy = cell
    lo_x, hi_x, lo_y, hi_y = cx - limit, cx + limit, cy - limit, cy + limit
    return [(b0, b1) for b0, b1 in others
            if (b0[0] < hi_x or b1[0] < hi_x) and (b0[0] > lo_x or b1[0] > lo_x)
            and (b0[1] < hi_y or b1[1] < hi_y) and (b0[1] > lo_y or b1[1] > lo_y)]
