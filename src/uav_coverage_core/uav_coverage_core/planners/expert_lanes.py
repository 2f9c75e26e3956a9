"""The expert's plan: a partition (``expert_partition``) and a lane route for every UAV.

All coordinates are grid cells ``(x, y)``; arrays are ``[y, x]`` (see ``world.grid``). A UAV of
Chebyshev radius ``r`` [cells] moves at most ``r`` cells a step.

A UAV's rectangle is cut into lanes of width <= 3r+1 along one side. A lane of width <= 2r+1
is flown straight; a wider one as a zigzag between two rows ``a <= r`` apart, moving
``(r, +-a)`` each step, which sweeps a lane of 3r+1 rows at r(3r+1) new cells a step (the
diagonal move: a lone step can gain 3r^2+2r, a straight lane only (2r+1)r). Lanes are flown
boustrophedon; every orientation, lane order and start side is tried, and the shortest route
is kept after ``prune`` drops the waypoints that add nothing. Waypoints farther apart than r
are joined by straight moves of at most r cells.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..world.grid import footprint_slices
from .expert_partition import Cell, Partitioner, Rect, leaf_time

def steps_between(a: Cell, b: Cell, r: int) -> list[Cell]:
    """The cells after ``a`` up to ``b`` on a straight flight, each move <= r (Chebyshev)."""
    out = []
    x, y = a
    while max(abs(b[0] - x), abs(b[1] - y)) > r:
        n = math.ceil(max(abs(b[0] - x), abs(b[1] - y)) / r)
        x, y = x + round((b[0] - x) / n), y + round((b[1] - y) / n)
        out.append((x, y))
    if (x, y) != tuple(b):
        out.append((int(b[0]), int(b[1])))
    return out


def _lane_waypoints(a: int, b: int, c0: int, c1: int, r: int, forward: bool, first_low: bool,
                    ulim: int, vlim: int) -> list[tuple[int, int]]:
    """Waypoints ``(u, v)`` sweeping lane rows ``a <= v < b`` over ``c0 <= u <= c1``."""
    s, e = c0 + r, c1 - r
    if s >= e:
        us = [min(max((c0 + c1) // 2, 0), ulim - 1)]
    else:
        us = list(range(s, e, r)) + [e]
    if not forward:
        us = us[::-1]
    if b - a <= 2 * r + 1:
        v = min(max(min(max((a + b - 1) // 2, b - 1 - r), a + r), 0), vlim - 1)
        return [(u, v) for u in us]
    low, high = a + r, b - 1 - r
    phase = (low, high) if first_low else (high, low)
    out = [(us[0], phase[1]), (us[0], phase[0])]  # both rows at the lane's start
    out += [(u, phase[k % 2]) for k, u in enumerate(us[1:], 1)]
    last = out[-1]
    out.append((last[0], phase[0] if last[1] == phase[1] else phase[1]))  # and at its end
    return out


def _lanes(uncovered: np.ndarray, rect: Rect, r: int, horizontal: bool):
    """The lanes ``(a, b, c0, c1)`` of ``rect`` along rows (``horizontal``) or columns, and
    the grid's extent ``(ulim, vlim)`` along and across them; None when nothing is left."""
    h, w = uncovered.shape
    sub = uncovered[rect.y0:rect.y1, rect.x0:rect.x1]
    if horizontal:
        u_off, v_off, ulim, vlim = rect.x0, rect.y0, w, h
    else:
        sub, u_off, v_off, ulim, vlim = sub.T, rect.y0, rect.x0, h, w
    rows = np.flatnonzero(sub.any(axis=1))
    if len(rows) == 0:
        return None
    va, vb = int(rows[0]), int(rows[-1]) + 1
    n = math.ceil((vb - va) / (3 * r + 1))
    bounds = [va + round(i * (vb - va) / n) for i in range(n + 1)]
    lanes = []
    for i in range(n):
        cols = np.flatnonzero(sub[bounds[i]:bounds[i + 1]].any(axis=0))
        if len(cols):
            lanes.append((bounds[i] + v_off, bounds[i + 1] + v_off,
                          int(cols[0]) + u_off, int(cols[-1]) + u_off))
    return lanes, ulim, vlim


def _route(uncovered: np.ndarray, rect: Rect, p: Cell, r: int, horizontal: bool,
           reverse: bool, start_low_u: bool, lanes=False) -> list[Cell]:
    """The raw lane route of one orientation, lane order and start side; ``lanes``: what
    ``_lanes`` gives for this orientation, if known (False: work it out)."""
    if lanes is False:
        lanes = _lanes(uncovered, rect, r, horizontal)
    if lanes is None:
        return []
    lanes, ulim, vlim = lanes
    if reverse:
        lanes = lanes[::-1]
    wps: list[tuple[int, int]] = []
    forward = start_low_u
    for a, b, c0, c1 in lanes:
        wps += _lane_waypoints(a, b, c0, c1, r, forward, not reverse, ulim, vlim)
        forward = not forward
    if not horizontal:
        wps = [(v, u) for u, v in wps]
    route: list[Cell] = []
    cur = (int(p[0]), int(p[1]))
    for wp in wps:
        if wp == cur:
            continue
        if max(abs(wp[0] - cur[0]), abs(wp[1] - cur[1])) <= r:
            route.append(wp)
        else:
            route += steps_between(cur, wp, r)
        cur = wp
    return route


NOT_UNCOVERED = 1 << 24   # added to the footprint counts of cells not to cover (prune)


def _counts_and_pins(todo: np.ndarray, pts: list[tuple[int, int]],
                     r: int) -> tuple[np.ndarray, list[bool]]:
    """``prune``'s start on the window ``todo`` (bool, the cells to cover): per cell the
    footprints of ``pts`` (Chebyshev ``r``, clipped) over it, ``NOT_UNCOVERED`` more where
    it is not to cover (one difference table of the boxes), and per point whether its
    footprint holds a cell counted <= 1 (one summed-area table of those cells)."""
    h, w = todo.shape
    xy = np.asarray(pts, dtype=np.int64)
    x0, x1 = np.maximum(xy[:, 0] - r, 0), np.minimum(xy[:, 0] + r + 1, w)
    y0, y1 = np.maximum(xy[:, 1] - r, 0) * (w + 1), np.minimum(xy[:, 1] + r + 1, h) * (w + 1)
    size = (h + 1) * (w + 1)
    diff = (np.bincount(np.concatenate([y0 + x0, y1 + x1]), minlength=size)
            - np.bincount(np.concatenate([y0 + x1, y1 + x0]), minlength=size))
    boxes = np.cumsum(np.cumsum(diff.reshape(h + 1, w + 1), axis=0), axis=1)[:h, :w]
    cnt = np.where(todo, 0, NOT_UNCOVERED).astype(np.int32) + boxes.astype(np.int32)
    sat = np.zeros((h + 1) * (w + 1), dtype=np.int32)
    np.cumsum(np.cumsum(cnt <= 1, axis=0, dtype=np.int32), axis=1,
              out=sat.reshape(h + 1, w + 1)[1:, 1:])
    held = sat[y1 + x1] - sat[y0 + x1] - sat[y1 + x0] + sat[y0 + x0]
    return cnt, (held > 0).tolist()


def prune(uncovered: np.ndarray, p: Cell, r: int, route: list[Cell]) -> list[Cell]:
    """Drop waypoints whose footprint holds no uncovered cell that no other footprint of the
    route covers, as long as the moves around it stay within r."""
    h, w = uncovered.shape
    # on the window of the footprints (its origin shifted to (0, 0)): footprints per cell,
    # NOT_UNCOVERED more on cells not to cover, so "an uncovered cell no other footprint
    # covers" is a count <= 1
    xs, ys = [int(p[0])] + [c[0] for c in route], [int(p[1])] + [c[1] for c in route]
    ox, oy = max(min(xs) - r, 0), max(min(ys) - r, 0)
    ex, ey = min(max(xs) + r + 1, w), min(max(ys) + r + 1, h)
    pts = [(int(p[0]) - ox, int(p[1]) - oy)] + [(c[0] - ox, c[1] - oy) for c in route]
    cnt, pinned = _counts_and_pins(uncovered[oy:ey, ox:ex], pts, r)
    # a waypoint whose footprint holds an uncovered cell no other footprint covers keeps it
    # for good (the counts only fall): once seen, later passes skip it. Those that hold one
    # before anything is dropped are found at once (box counts of the cells at <= 1).
    # A waypoint is looked at again only when that can change what it gave: its counts
    # (``stale``: a dropped footprint within 2r) or its neighbours (``dirty``) changed
    stale = [False] * len(pts)     # the counts of its footprint fell since it was checked
    dirty = [True] * len(pts)      # to look at in this pass or the next
    reach = 2 * r
    changed = True
    while changed:
        changed = False
        k = 1
        while k < len(pts):
            if pinned[k] or not dirty[k]:
                k += 1
                continue
            dirty[k] = False
            x, y = pts[k]
            sl = (slice(max(0, y - r), y + r + 1), slice(max(0, x - r), x + r + 1))
            if stale[k]:
                stale[k] = False
                if (cnt[sl] <= 1).any():
                    pinned[k] = True
                    k += 1
                    continue
            prev = pts[k - 1]
            if k == len(pts) - 1 or max(abs(pts[k + 1][0] - prev[0]),
                                        abs(pts[k + 1][1] - prev[1])) <= r:
                cnt[sl] -= 1
                del pts[k], pinned[k], stale[k], dirty[k]
                for i, (px, py) in enumerate(pts):
                    if abs(px - x) <= reach and abs(py - y) <= reach:
                        stale[i] = dirty[i] = True
                dirty[k - 1] = True
                if k < len(pts):
                    dirty[k] = True
                changed = True
                continue
            k += 1
    return [(x + ox, y + oy) for x, y in pts[1:]]


def _best_route(uncovered: np.ndarray, rect: Rect, p: Cell, r: int, prune_limit: int,
                keep: int = 4) -> list[Cell]:
    """The shortest of the lane routes over every orientation, lane order and start side:
    the ``keep`` shortest raw routes are pruned and compared. A large rectangle (over
    ``prune_limit`` estimated steps) only tries lanes along its long side (time)."""
    orientations = (True, False)
    if leaf_time(uncovered, rect, p, r) > prune_limit:
        orientations = (rect.x1 - rect.x0 >= rect.y1 - rect.y0,)
    lanes = {horizontal: _lanes(uncovered, rect, r, horizontal) for horizontal in orientations}
    raw = sorted((_route(uncovered, rect, p, r, horizontal, reverse, start_low_u,
                         lanes[horizontal])
                  for horizontal in orientations for reverse in (False, True)
                  for start_low_u in (True, False)), key=len)[:keep]
    best: list[Cell] | None = None
    for rt in raw:
        if len(rt) <= prune_limit:
            rt = prune(uncovered, p, r, rt)
        if best is None or len(rt) < len(best):
            best = rt
    return best or []


def leaf_route(uncovered: np.ndarray, rect: Rect, p: Cell, r: int,
               prune_limit: int = 400, keep: int = 4) -> list[Cell]:
    """The shortest lane route (cells after ``p``) covering the uncovered cells of ``rect``:
    the ``keep`` shortest of the raw routes are pruned and compared. Routes longer than
    ``prune_limit`` waypoints are not pruned (time)."""
    mine = np.zeros_like(uncovered)
    mine[rect.y0:rect.y1, rect.x0:rect.x1] = uncovered[rect.y0:rect.y1, rect.x0:rect.x1]
    return _best_route(mine, rect, p, r, prune_limit, keep)


@dataclass
class Plan:
    """Per UAV index: its rectangle and its route (cells after its position)."""

    regions: list[Rect | None]
    routes: list[list[Cell]]
    estimate: float  # the partition's makespan estimate [steps]

    @property
    def makespan(self) -> int:
        return max((len(r) for r in self.routes), default=0)


def simulate(uncovered: np.ndarray, radii: list[int], routes: list[list[Cell]], allowed: int = 0) -> int:
    """Steps until at most ``allowed`` of the ``uncovered`` cells are left when every UAV
    flies its route (all at once, a waypoint a step); the longest route + 1 if never."""
    left = uncovered.copy()
    remaining = int(np.count_nonzero(left))
    longest = max((len(r) for r in routes), default=0)
    if remaining <= allowed:
        return 0
    for t in range(longest):
        for r, route in zip(radii, routes):
            if t < len(route):
                sl = footprint_slices(route[t], r, left.shape[1], left.shape[0])
                remaining -= int(np.count_nonzero(left[sl]))
                left[sl] = False
        if remaining <= allowed:
            return t + 1
    return longest + 1


def _plan_once(uncovered, rect, pos, radii, search, keep) -> Plan:
    estimate, leaves = Partitioner(uncovered, pos, radii, **search).solve(rect, list(range(len(pos))))
    regions: list[Rect | None] = [None] * len(pos)
    routes: list[list[Cell]] = [[] for _ in pos]
    for leaf_rect, k in leaves:
        if regions[k] is None:
            regions[k] = leaf_rect
            routes[k] = leaf_route(uncovered, leaf_rect, pos[k], radii[k], keep=keep)
    return Plan(regions, routes, float(estimate))


def make_plan(uncovered: np.ndarray, pos: list[Cell], radii: list[int], allowed: int = 0,
              **search) -> Plan:
    """A plan for UAVs at ``pos`` with ``radii`` to cover ``uncovered`` (``(H, W)`` bool), of
    which ``allowed`` cells may stay uncovered (the threshold's slack). ``search`` overrides
    the ``Partitioner`` settings; by default its budget shrinks with the UAV count and grid
    size so that 8 UAVs on 50x50 plan in a few tens of ms, and small problems (the paper's
    sizes) also try a second group efficiency, keeping the plan that simulates faster."""
    n = len(pos)
    if n == 0 or not uncovered.any():
        return Plan([None] * n, [[] for _ in range(n)], 0.0)
    if len(pos) != len(radii) or min(radii) < 1:
        raise ValueError(f"make_plan needs one radius >= 1 per UAV, got radii {radii} for {n} UAVs")
    ys, xs = np.nonzero(uncovered)
    rect = Rect(int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1)
    size = n * (rect.x1 - rect.x0 + rect.y1 - rect.y0)
    small = size <= 400  # the paper's grids: up to 6 UAVs on 30x35
    search.setdefault("budget", int(min(120, max(8, 30000 // size))))
    if not small:
        search.setdefault("branch", (2, 1))
    variants = [search]
    if small and "efficiency" not in search:
        variants.append({**search, "efficiency": 0.8})
    best, best_steps = None, None
    for v in variants:
        plan = _plan_once(uncovered, rect, pos, radii, v, 4 if small else 2)
        steps = simulate(uncovered, radii, plan.routes, allowed) if len(variants) > 1 else 0
        if best is None or steps < best_steps:
            best, best_steps = plan, steps
    return best


def swept_by_routes(tracks, shape: tuple[int, int]) -> np.ndarray:
    """``(H, W)`` bool: the cells in a footprint of the next 400 waypoints of any track's
    route (the expert's ``_Track``: ``route``, ``ptr``, ``radius``, ``area``), by one
    difference table of all the boxes; a track with a region's area left is skipped (its area
    counts instead, ``ExpertPlanner._prepare``)."""
    h, w = shape
    plus, minus = [], []
    for tr in tracks:
        ahead = tr.route[tr.ptr:tr.ptr + 400]
        if not ahead or (tr.area is not None and tr.area.any()):
            continue
        xy = np.asarray(ahead, dtype=np.int64)
        r = tr.radius
        x0, x1 = np.clip(xy[:, 0] - r, 0, w), np.clip(xy[:, 0] + r + 1, 0, w)
        y0, y1 = np.clip(xy[:, 1] - r, 0, h), np.clip(xy[:, 1] + r + 1, 0, h)
        plus += (y0 * (w + 1) + x0, y1 * (w + 1) + x1)
        minus += (y0 * (w + 1) + x1, y1 * (w + 1) + x0)
    if not plus:
        return np.zeros(shape, dtype=bool)
    size = (h + 1) * (w + 1)
    diff = (np.bincount(np.concatenate(plus), minlength=size)
            - np.bincount(np.concatenate(minus), minlength=size))
    diff = diff.astype(np.int32).reshape(h + 1, w + 1)
    return np.cumsum(np.cumsum(diff, axis=0), axis=1)[:h, :w] > 0
