"""The expert's partition: split the uncovered cells among the UAVs, one rectangle each.

All coordinates are grid cells ``(x, y)``; arrays are ``[y, x]`` (see ``world.grid``). A UAV of
Chebyshev radius ``r`` [cells] moves at most ``r`` cells a step; times are in steps.

``Partitioner`` cuts the bounding box of the uncovered free cells recursively (guillotine cuts,
along x or y) until every UAV owns one rectangle. A cut puts the UAVs on its two sides by
their order along the cut axis (in small groups also one UAV alone on either side), at the
position that minimises the larger estimated makespan of the two sides, all cut positions
estimated at once (numpy). A side with one UAV is estimated by ``leaf_time_vec`` (the lane
model of ``expert_lanes``: lanes of width <= 3r+1, r cells a step, turns, the approach from
the UAV to a corner); a side with several by its uncovered cells over its sweep rate times an
efficiency, plus the mean approach. The best few splits are searched deeper, within a budget.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Cell = tuple[int, int]


@dataclass(frozen=True)
class Rect:
    """Cells ``x0 <= x < x1``, ``y0 <= y < y1``."""

    x0: int
    x1: int
    y0: int
    y1: int


def count_table(mask: np.ndarray) -> np.ndarray:
    """``(H+1, W+1)`` int64 summed-area table of a bool mask."""
    h, w = mask.shape
    t = np.zeros((h + 1, w + 1), dtype=np.int64)
    np.cumsum(mask, axis=0, out=t[1:, 1:])
    np.cumsum(t[1:, 1:], axis=1, out=t[1:, 1:])
    return t


def rect_count(t: np.ndarray, x0, x1, y0, y1):
    """True cells in ``[x0, x1) x [y0, y1)`` from a ``count_table`` (arrays broadcast)."""
    return t[y1, x1] - t[y0, x1] - t[y1, x0] + t[y0, x0]


def zigzag_rate(r: int) -> int:
    """New cells a step of a UAV of radius r sweeping a zigzag lane of width 3r+1."""
    return r * (3 * r + 1)


def _bbox(mask: np.ndarray, rect: Rect):
    """Bounding box (x0, x1, y0, y1) of the True cells of ``mask`` inside ``rect``, or None."""
    sub = mask[rect.y0:rect.y1, rect.x0:rect.x1]
    rows = np.flatnonzero(sub.any(axis=1))
    if len(rows) == 0:
        return None
    cols = np.flatnonzero(sub.any(axis=0))
    return (rect.x0 + int(cols[0]), rect.x0 + int(cols[-1]) + 1,
            rect.y0 + int(rows[0]), rect.y0 + int(rows[-1]) + 1)


def leaf_time(uncovered: np.ndarray, rect: Rect, p: Cell, r: int) -> float:
    """Estimated steps for one UAV at ``p`` to sweep the uncovered cells of ``rect`` with
    lanes (the better orientation), approach included; 0 when none is left there."""
    box = _bbox(uncovered, rect)
    return 0.0 if box is None else _leaf_time_one(box, p, r)


def _leaf_time_one(rect, p, r) -> float:
    """``leaf_time_vec`` of one rectangle ``(x0, x1, y0, y1)`` and one UAV, in Python scalars
    (the same float64 operations, without numpy's per-call cost)."""
    x0, x1, y0, y1 = rect
    px, py = p
    ax = min(abs(px - (x0 + r)), abs(px - (x1 - 1 - r)))
    ay = min(abs(py - (y0 + r)), abs(py - (y1 - 1 - r)))
    approach = math.ceil(max(ax, ay) / r) - 1.0
    best = None
    for length, h in ((x1 - x0, y1 - y0), (y1 - y0, x1 - x0)):
        lanes = float(math.ceil(h / (3 * r + 1)))
        width = h / lanes
        sweep = max(0, math.ceil((length - 2 * r - 1) / r)) + (2 if width > 2 * r + 1 else 1)
        turn = max(0, math.ceil(width / r) - 1)
        t = lanes * (sweep + turn) - turn
        best = t if best is None else min(best, t)
    return float(best + approach)


def leaf_time_vec(rects, p, r) -> np.ndarray:
    """Estimated sweep steps [steps] of many rectangles ``(x0, x1, y0, y1)`` (arrays), each
    taken as full. Calibrated on ``expert_lanes.leaf_route`` (about one step high). ``p = (px, py)`` and ``r`` may be arrays that
    broadcast against the rectangles (several UAVs at once)."""
    # float64 from the start: the same values (small integers and their quotients), without
    # numpy's slower mixed int/float loops
    x0, x1, y0, y1 = (np.asarray(v, dtype=np.float64) for v in rects)
    px, py = (np.asarray(v, dtype=np.float64) for v in p)
    r = np.asarray(r, dtype=np.float64)
    # steps to the nearest corner entry (a footprint flush with two sides)
    ax = np.minimum(np.abs(px - (x0 + r)), np.abs(px - (x1 - 1 - r)))
    ay = np.minimum(np.abs(py - (y0 + r)), np.abs(py - (y1 - 1 - r)))
    approach = np.ceil(np.maximum(ax, ay) / r) - 1.0
    best = None
    for length, h in ((x1 - x0, y1 - y0), (y1 - y0, x1 - x0)):
        lanes = np.ceil(h / (3 * r + 1))
        width = h / lanes
        sweep = np.maximum(0, np.ceil((length - 2 * r - 1) / r)) + np.where(width > 2 * r + 1, 2, 1)
        turn = np.maximum(0, np.ceil(width / r) - 1)
        t = lanes * (sweep + turn) - turn
        best = t if best is None else np.minimum(best, t)
    return best + approach


class Partitioner:
    """Guillotine partition of the uncovered cells among UAVs (see the module docstring).

    uncovered: ``(H, W)`` bool, the cells still to cover. pos/radii: per UAV index.
    cut_candidates: cut positions kept per split from the vectorised estimate.
    branch: how many best splits are searched deeper, per recursion depth; after ``budget``
    calls of ``solve`` every node keeps only its best split (bounds the time).
    efficiency: the share of the zigzag rate a group is assumed to reach.
    singles_upto: groups up to this size also try every UAV alone on either side."""

    def __init__(self, uncovered: np.ndarray, pos: list[Cell], radii: list[int],
                 cut_candidates: int = 4, branch: tuple[int, ...] = (4, 3, 2, 1),
                 efficiency: float = 0.6, singles_upto: int = 4, budget: int = 120):
        self.u, self.pos, self.radii = uncovered, pos, radii
        self.table = count_table(uncovered)
        self.cut_candidates, self.branch, self.budget = cut_candidates, branch, budget
        self.efficiency, self.singles_upto = efficiency, singles_upto
        self.calls = 0
        self._leaf: dict = {}
        self._cands: dict = {}   # (rect, members, axis) -> _axis_candidates' list

    def leaf(self, rect: Rect, k: int) -> float:
        key = (rect, k)
        if key not in self._leaf:
            self._leaf[key] = leaf_time(self.u, rect, self.pos[k], self.radii[k])
        return self._leaf[key]

    @staticmethod
    def _halves(rect: Rect, axis: int, cut: int) -> tuple[Rect, Rect]:
        if axis == 0:
            return Rect(rect.x0, cut, rect.y0, rect.y1), Rect(cut, rect.x1, rect.y0, rect.y1)
        return Rect(rect.x0, rect.x1, rect.y0, cut), Rect(rect.x0, rect.x1, cut, rect.y1)

    def _candidates(self, rect: Rect, members: list[int], axis: int) -> list[tuple]:
        """``_axis_candidates``, kept: a search reaches the same rectangle and group again
        by other cuts (about one call in seven on 10 UAVs at 60 x 60); the list is not
        changed by its readers."""
        key = (rect, tuple(members), axis)
        got = self._cands.get(key)
        if got is None:
            got = self._cands[key] = self._axis_candidates(rect, members, axis)
        return got

    def _axis_candidates(self, rect: Rect, members: list[int], axis: int) -> list[tuple]:
        """Every split of ``members`` along ``axis``, with every cut position, estimated at
        once; the best ``cut_candidates`` cuts of each split."""
        lo, hi = (rect.x0, rect.x1) if axis == 0 else (rect.y0, rect.y1)
        if hi - lo < 2:
            return []
        s = np.arange(lo + 1, hi)
        ns = len(s)
        # the rectangles of side A at every cut, then those of side B, as one array each
        lo_side = np.concatenate([np.full(ns, lo), s])
        hi_side = np.concatenate([s, np.full(ns, hi)])
        if axis == 0:
            rab = (lo_side, hi_side, np.full(2 * ns, rect.y0), np.full(2 * ns, rect.y1))
        else:
            rab = (np.full(2 * ns, rect.x0), np.full(2 * ns, rect.x1), lo_side, hi_side)
        order = sorted(members, key=lambda k: (self.pos[k][axis], self.pos[k][1 - axis], k))
        n = len(order)
        work = rect_count(self.table, *rab).astype(float)
        work_a, work_b = work[:ns], work[ns:]
        rate = np.array([zigzag_rate(self.radii[k]) for k in order], float) * self.efficiency

        px = np.array([self.pos[k][0] for k in order])[:, None]
        py = np.array([self.pos[k][1] for k in order])[:, None]
        rr = np.array([self.radii[k] for k in order])[:, None]

        # (n, 2S): steps from each UAV to each rectangle
        x0, x1, y0, y1 = rab
        dx = np.maximum(np.maximum(x0 - px, px - (x1 - 1)), 0)
        dy = np.maximum(np.maximum(y0 - py, py - (y1 - 1)), 0)
        app = np.ceil(np.maximum(dx, dy) / rr)
        app_a, app_b = app[:, :ns], app[:, ns:]

        # (n, S) lane-model times; beyond singles_upto only those of a lone first UAV on
        # side A and a lone last one on side B are read
        if n <= max(self.singles_upto, 2):
            both = np.where(work > 0, leaf_time_vec(rab, (px, py), rr), 0.0)
            leaf_a, leaf_b = both[:, :ns], both[:, ns:]
        else:
            pick = np.repeat([0, n - 1], ns)
            both = np.where(work > 0, leaf_time_vec(rab, (px[pick, 0], py[pick, 0]),
                                                    rr[pick, 0]), 0.0)
            leaf_a, leaf_b = np.zeros((n, ns)), np.zeros((n, ns))
            leaf_a[0], leaf_b[n - 1] = both[:ns], both[ns:]
        cum_a = np.cumsum(app_a, axis=0)                    # row c-1: sum over order[:c]
        cum_b = np.cumsum(app_b[::-1], axis=0)[::-1]        # row c: sum over order[c:]
        cum_rate = np.cumsum(rate)
        total = cum_rate[-1]

        def group(work, appr_sum, rate_sum, count):  # rows: groups, columns: cuts
            return np.where(work > 0, appr_sum / count[:, None] + work / rate_sum[:, None], 0.0)

        names = [(tuple(order[:c]), tuple(order[c:])) for c in range(1, n)]
        c = np.arange(1, n)
        ea = group(work_a, cum_a[:-1], cum_rate[:-1], c)
        eb = group(work_b, cum_b[1:], total - cum_rate[:-1], n - c)
        ea[0], eb[-1] = leaf_a[0], leaf_b[-1]  # a single UAV: the lane model
        rows_a, rows_b = [ea], [eb]
        if 2 < n <= self.singles_upto:  # every UAV alone on either side (n == 2: the swap)
            rest_n = np.full(n, n - 1)
            ga = group(work_a, cum_a[-1] - app_a, total - rate, rest_n)  # all but one, side A
            gb = group(work_b, cum_b[0] - app_b, total - rate, rest_n)
            alone_a = [i for i in range(n) if i != 0]      # i == 0 is the first prefix split
            alone_b = [i for i in range(n) if i != n - 1]  # i == n-1 is the last prefix split
            for i in alone_a:
                names.append(((order[i],), tuple(m for m in order if m != order[i])))
            for i in alone_b:
                names.append((tuple(m for m in order if m != order[i]), (order[i],)))
            rows_a += [leaf_a[alone_a], ga[alone_b]]
            rows_b += [gb[alone_a], leaf_b[alone_b]]
        elif n == 2:
            names.append(((order[1],), (order[0],)))
            rows_a.append(leaf_a[1:2])
            rows_b.append(leaf_b[0:1])
        ea, eb = np.concatenate(rows_a), np.concatenate(rows_b)
        m = np.maximum(ea, eb)
        best = np.argsort(m, axis=1, kind="stable")[:, :self.cut_candidates]
        ms, sums, cuts = m.tolist(), (ea + eb).tolist(), s.tolist()
        return [(ms[j][i], sums[j][i], axis, cuts[i], a, b)
                for j, (a, b) in enumerate(names) for i in best[j].tolist()]

    def solve(self, rect: Rect, members: list[int], depth: int = 0):
        """``(estimated makespan [steps], [(rect, uav index), ...])``."""
        self.calls += 1
        if len(members) == 1:
            return self.leaf(rect, members[0]), [(rect, members[0])]
        cands = self._candidates(rect, members, 0) + self._candidates(rect, members, 1)
        if not cands:  # a one-cell rectangle shared by several UAVs
            return self.leaf(rect, members[0]), [(rect, k) for k in members]
        cands.sort(key=lambda c: (c[0], c[1]))
        width = self.branch[min(depth, len(self.branch) - 1)] if self.calls < self.budget else 1
        best = None
        for _, _, axis, cut, a, b in cands[:width]:
            rect_a, rect_b = self._halves(rect, axis, cut)
            ma, la = self.solve(rect_a, list(a), depth + 1)
            mb, lb = self.solve(rect_b, list(b), depth + 1)
            if best is None or max(ma, mb) < best[0]:
                best = (max(ma, mb), la + lb)
        return best
