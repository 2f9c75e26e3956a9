"""Lane routes for the partition-and-sweep baseline: boustrophedon lanes over a work mask.

Coordinates are grid cells ``(x, y)``; arrays are ``[y, x]``. A UAV of Chebyshev radius ``r``
[cells] flies a lane as waypoints ``r`` cells apart, one step each; a lane is swept fully in
a band around its centre line, and lanes are spaced by the band's width:

==========  ============  ==========================  ==============  =================
lanes       centre line   band (cells swept fully)    lane spacing    new cells / step
==========  ============  ==========================  ==============  =================
rows        y = k         |y - k| <= r                2r + 1          r (2r + 1)
columns     x = k         |x - k| <= r                2r + 1          r (2r + 1)
diagonals   x - y = k     |x - y - k| <= r + 1        2r + 3          r (2r + 3)
anti-diag.  x + y = k     |x + y - k| <= r + 1        2r + 3          r (2r + 3)
==========  ============  ==========================  ==============  =================

(A footprint moved ``(r, r)`` covers every cell of the diagonals ``|d| <= r + 1`` around its
path: on diagonal ``d`` it covers ``2r + 1 - |d|`` consecutive cells, at least the ``r`` it
advances.) Diagonal lanes gain more per step (r = 1: 5 cells, the most any move can add,
against 3 along rows) but are short near corners. ``lane_route`` tries every orientation,
both lane orders and both start sides, and keeps the route with the fewest steps from the
UAV's cell, counting work the route would miss at twice its sweep time.
"""
from __future__ import annotations

import math

import numpy as np

Cell = tuple[int, int]

ORIENTATIONS = ("rows", "columns", "diagonals", "antidiagonals")


def route_steps(route: list[Cell], start: Cell, radius: int) -> int:
    """Steps [steps] to fly ``route`` from ``start``, straight between waypoints."""
    r = max(radius, 1)
    steps, here = 0, start
    for p in route:
        steps += -(-max(abs(p[0] - here[0]), abs(p[1] - here[1])) // r)
        here = p
    return steps


def _table(mask: np.ndarray) -> np.ndarray:
    h, w = mask.shape
    t = np.zeros((h + 1, w + 1), dtype=np.int64)
    np.cumsum(mask, axis=0, out=t[1:, 1:])
    np.cumsum(t[1:, 1:], axis=1, out=t[1:, 1:])
    return t


def _box(t: np.ndarray, x0: int, x1: int, y0: int, y1: int) -> int:
    """True cells in ``[x0, x1] x [y0, y1]`` (inclusive, clipped) of the table's mask."""
    h, w = t.shape[0] - 1, t.shape[1] - 1
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, w - 1), min(y1, h - 1)
    if x1 < x0 or y1 < y0:
        return 0
    return int(t[y1 + 1, x1 + 1] - t[y0, x1 + 1] - t[y1 + 1, x0] + t[y0, x0])


class _Lanes:
    """One orientation's geometry: the lane coordinate ``k`` of a cell, the position ``s``
    along the lane (the waypoint's x, or y for columns), the waypoint at ``(k, s)`` and the
    positions a lane may use inside the grid."""

    def __init__(self, kind: str, width: int, height: int, radius: int):
        self.kind, self.w, self.h = kind, width, height
        self.half = radius if kind in ("rows", "columns") else radius + 1

    def coords(self, xs: np.ndarray, ys: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(lane coordinate, position along lane ``k``) of cells ``xs, ys``."""
        if self.kind == "rows":
            return ys, xs
        if self.kind == "columns":
            return xs, ys
        if self.kind == "diagonals":        # line x - y = k: the point (s, s - k)
            return xs - ys, (xs + ys + k) // 2
        return xs + ys, (xs - ys + k) // 2  # line x + y = k: the point (s, k - s)

    def perp(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        return self.coords(xs, ys, 0)[0]

    def limits(self, k: int) -> tuple[int, int]:
        """The positions ``s`` whose waypoint on lane ``k`` lies inside the grid."""
        if self.kind == "rows":
            return 0, self.w - 1
        if self.kind == "columns":
            return 0, self.h - 1
        if self.kind == "diagonals":
            return max(0, k), min(self.w - 1, self.h - 1 + k)
        return max(0, k - (self.h - 1)), min(self.w - 1, k)

    def point(self, k: int, s: int) -> Cell:
        if self.kind == "rows":
            return (s, k)
        if self.kind == "columns":
            return (k, s)
        if self.kind == "diagonals":
            return (s, s - k)
        return (s, k - s)

    def perp_range(self) -> tuple[int, int]:
        if self.kind == "rows":
            return 0, self.h - 1
        if self.kind == "columns":
            return 0, self.w - 1
        if self.kind == "diagonals":
            return -(self.h - 1), self.w - 1
        return 0, self.w + self.h - 2


def _centres(lo: int, hi: int, half: int, bounds: tuple[int, int], from_low: bool) -> list[int]:
    """Lane centres ``2*half + 1`` apart whose bands cover ``lo..hi``, from one end."""
    span = 2 * half + 1
    out: list[int] = []
    if from_low:
        c = lo + half
        while c - half <= hi:
            out.append(min(c, bounds[1]))
            c += span
    else:
        c = hi - half
        while c + half >= lo:
            out.append(max(c, bounds[0]))
            c -= span
    return list(dict.fromkeys(out))


def _lane(geo: _Lanes, table: np.ndarray, xs: np.ndarray, ys: np.ndarray, k: int,
          radius: int) -> list[Cell]:
    """The waypoints of lane ``k`` (increasing position), ``r`` apart, that hold work in their
    footprint; end points whose work the next one covers too are dropped."""
    perp, along = geo.coords(xs, ys, k)
    band = np.abs(perp - k) <= geo.half
    if not band.any():
        return []
    lo, hi = geo.limits(k)
    if hi < lo:
        return []
    s_min = int(np.clip(along[band].min() - radius, lo, hi))
    s_max = int(np.clip(along[band].max() + radius, lo, hi))
    ss = list(range(s_min, s_max + 1, radius))
    if ss[-1] != s_max:
        ss.append(s_max)
    r = radius
    pts = [geo.point(k, s) for s in ss]
    pts = [p for p in pts if _box(table, p[0] - r, p[0] + r, p[1] - r, p[1] + r) > 0]

    def inside(p: Cell, q: Cell) -> bool:   # the work around p lies around q too
        own = _box(table, p[0] - r, p[0] + r, p[1] - r, p[1] + r)
        both = _box(table, max(p[0], q[0]) - r, min(p[0], q[0]) + r,
                    max(p[1], q[1]) - r, min(p[1], q[1]) + r)
        return own == both

    while len(pts) >= 2 and inside(pts[0], pts[1]):
        pts.pop(0)
    while len(pts) >= 2 and inside(pts[-1], pts[-2]):
        pts.pop()
    return pts


def missed_cells(work: np.ndarray, route: list[Cell], radius: int) -> int:
    """Work cells outside every waypoint's footprint."""
    h, w = work.shape
    seen = np.zeros_like(work)
    for x, y in route:
        seen[max(0, y - radius):min(h, y + radius + 1), max(0, x - radius):min(w, x + radius + 1)] = True
    return int(np.count_nonzero(work & ~seen))


def lane_route(work: np.ndarray, start: Cell, radius: int,
               orientations: tuple[str, ...] = ORIENTATIONS) -> list[Cell]:
    """The best boustrophedon route over the bool ``work`` mask ``(H, W)`` for a UAV of
    ``radius`` [cells] at ``start`` (see the module docstring); ``[]`` when there is no work.
    Waypoints are ``(x, y)`` cells inside the grid (they may be obstacles at the time)."""
    if radius < 1 or not work.any():
        return []
    bad = [o for o in orientations if o not in ORIENTATIONS]
    if bad:
        raise ValueError(f"unknown lane orientation(s) {bad}; choose from {ORIENTATIONS}")
    height, width = work.shape
    ys, xs = np.nonzero(work)
    table = _table(work)
    rate = radius * (2 * radius + 1)
    best: list[Cell] = []
    best_cost = math.inf
    for kind in orientations:
        geo = _Lanes(kind, width, height, radius)
        perp = geo.perp(xs, ys)
        lo, hi = int(perp.min()), int(perp.max())
        for from_low in (True, False):
            lanes = [_lane(geo, table, xs, ys, k, radius)
                     for k in _centres(lo, hi, geo.half, geo.perp_range(), from_low)]
            lanes = [ln for ln in lanes if ln]
            for forward in (True, False):
                route: list[Cell] = []
                direction = forward
                for ln in lanes:
                    route += ln if direction else ln[::-1]
                    direction = not direction
                cost = route_steps(route, start, radius)
                if cost >= best_cost:
                    continue
                missed = missed_cells(work, route, radius)
                cost += 2.0 * missed / rate + (2.0 if missed else 0.0)
                if cost < best_cost:
                    best, best_cost = route, cost
    return best
