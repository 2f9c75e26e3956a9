"""The expert's plan for maps with walls: regions shared over the move graph.

Every UAV gets the cells still to cover that it reaches soonest over the move graph
(``world.reach``: its own radius's moves, around walls), each UAV's arrival times shifted by
an offset [steps] found so that the regions' sizes follow the UAVs' sweep rates
``3r^2 + 2r`` (a few sweeps of bisection per UAV, as DARP iterates its weights). With additive
offsets a region is a union of shortest paths from its UAV, so the UAV reaches every cell of
it through its own region. Cells no UAV reaches are nobody's. Inside its region a UAV covers
what is left nearest first over the move graph (``ExpertPlanner`` scores its moves by the
steps until its footprint holds a cell of its region still to cover): a sweep of its own free
cells that bends around every wall. (Lane segments chained nearest first, tried in its place,
flew 3-27 % more steps on rooms, mazes and 20 % random maps.)
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from ..world.grid import Cell
from ..world.reach import MoveGraph, StepField, field_to, move_graph
from .sweep_regions import bisect_share, sweep_rate

FAR = 1e9     # [steps] the arrival time of a cell a UAV cannot reach


def arrival_steps(free: np.ndarray, pos: list[Cell], radii: list[int]) -> np.ndarray:
    """``(N, H, W)`` float: the steps from each UAV to every cell over its move graph,
    ``FAR`` where it cannot go."""
    out = np.full((len(pos),) + free.shape, FAR)
    for k, (p, r) in enumerate(zip(pos, radii)):
        steps = field_to(move_graph(free, int(r)), p).array()   # the field kept for the next plan
        out[k][steps >= 0] = steps[steps >= 0]
    return out


def _balanced_labels(cost: np.ndarray, target: np.ndarray,
                     sweeps: int = 12) -> tuple[np.ndarray, float]:
    """``(M,)`` labels: ``argmin_k cost[k] + offset_k`` with the offsets [steps] bisected so
    that region ``k`` holds about ``target[k]`` of the ``M`` cells; and the largest relative
    miss of a region's size."""
    n = len(cost)
    offset = np.zeros(n)

    def sizes(off: np.ndarray) -> np.ndarray:
        return np.bincount(np.argmin(cost + off[:, None], axis=0), minlength=n)

    finite = cost < FAR
    span = float(cost[finite].max()) + 1.0 if finite.any() else 1.0
    iterations = int(np.ceil(np.log2(2 * span))) + 16
    best, best_err = offset.copy(), np.inf
    for _ in range(sweeps):
        for i in range(n):                  # bisection on offset i, the others fixed
            bisect_share(offset, i, span, iterations, sizes, target[i])  # later: smaller
        offset -= offset.mean()
        err = float(np.max(np.abs(sizes(offset) - target) / np.maximum(target, 1.0)))
        if err < best_err:
            best, best_err = offset.copy(), err
    return np.argmin(cost + best[:, None], axis=0), best_err


def _centres(free: np.ndarray, work: np.ndarray, n: int, graph: MoveGraph,
             rounds: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """``n`` centre cells spread over ``work`` (farthest-point sampling over the radius-1
    move graph, then ``rounds`` of moving each to the work cell nearest its region's mean)
    and their ``(n, M)`` steps to the work cells."""
    ys, xs = np.nonzero(work)

    def field(k: int) -> np.ndarray:     # steps from work cell k to every work cell
        f = StepField(graph, graph.cells_bits([(int(xs[k]), int(ys[k]))])).array()[work]
        return np.where(f >= 0, f, FAR).astype(np.float64)

    first = field(0)
    centres = [int(np.argmax(np.where(first < FAR, first, -1)))]
    fields = []
    for _ in range(n):
        fields.append(field(centres[-1]))
        if len(centres) < n:
            nearest = np.min(fields, axis=0)
            centres.append(int(np.argmax(np.where(nearest < FAR, nearest, -1))))
    for _ in range(rounds):
        cost = np.asarray(fields)
        labels, _ = _balanced_labels(cost, np.full(n, len(xs) / n))
        moved = []
        for k in range(n):
            mine = np.flatnonzero(labels == k)
            if not len(mine):
                moved.append(centres[k])
                continue
            mx, my = xs[mine].mean(), ys[mine].mean()
            moved.append(int(mine[np.argmin((xs[mine] - mx) ** 2 + (ys[mine] - my) ** 2)]))
        if moved == centres:
            break
        centres = moved
        fields = [field(k) for k in centres]
    return np.asarray(centres), np.asarray(fields)


def detour(free: np.ndarray, uncovered: np.ndarray, pos: list[Cell], radii: list[int],
           t: Optional[np.ndarray] = None) -> float:
    """How much the walls lengthen the way to what is left: per UAV, the mean over the cells
    still to cover that it can reach of its steps over the move graph against the straight
    steps ``ceil(chebyshev / r)``; the mean over the UAVs (1.0 on an open map)."""
    t = arrival_steps(free, pos, radii) if t is None else t
    ys, xs = np.nonzero(uncovered)
    if not len(xs):
        return 1.0
    out = []
    for k, (p, r) in enumerate(zip(pos, radii)):
        straight = np.maximum(np.ceil(np.maximum(np.abs(xs - p[0]), np.abs(ys - p[1]))
                                      / max(r, 1)), 1)
        steps = t[k][ys, xs]
        ok = steps < FAR
        if ok.any():
            out.append(float(np.mean(steps[ok] / straight[ok])))
    return float(np.mean(out)) if out else 1.0


def region_masks(free: np.ndarray, uncovered: np.ndarray, pos: list[Cell],
                 radii: list[int], balance: float = 0.5,
                 t: Optional[np.ndarray] = None) -> list[np.ndarray]:
    """Per UAV index: the ``(H, W)`` bool cells still to cover that are its own: the cells
    each UAV reaches soonest, its arrival times shifted so that the regions' sizes follow the
    sweep rates. Where that cannot be balanced (a region off by more than ``balance`` of its
    share: a team launched from one site leaves by one door, and every arrival time differs
    by the same steps) the work is cut into balanced regions around spread centres
    (``_centres``), each given to the UAV that reaches it soonest."""
    n = len(pos)
    t = arrival_steps(free, pos, radii) if t is None else t
    work = uncovered & (t < FAR).any(axis=0)
    if n == 1 or np.count_nonzero(work) <= n:
        return [work & (t[k] < FAR) if k == 0 else np.zeros_like(work) for k in range(n)]
    rates = np.array([sweep_rate(r) for r in radii], dtype=np.float64)
    m = np.count_nonzero(work)
    # ties of arrival break by the straight distance (below half a step): UAVs that leave by
    # the same door arrive everywhere the same steps apart, and only this splits their cells
    ys, xs = np.nonzero(work)
    straight = np.hypot(xs[None, :] - np.array([p[0] for p in pos])[:, None],
                        ys[None, :] - np.array([p[1] for p in pos])[:, None])
    cost = t[:, work] + 0.5 * straight / (straight.max() + 1.0)
    labels, miss = _balanced_labels(cost, m * rates / rates.sum())
    if miss > balance:
        labels = _assign_regions(free, work, t, rates)
    cells = np.argwhere(work)
    out = []
    for k in range(n):
        mask = np.zeros_like(work)
        sel = cells[labels == k]
        mask[sel[:, 0], sel[:, 1]] = True
        out.append(mask & (t[k] < FAR))
    return out


def _assign_regions(free: np.ndarray, work: np.ndarray, t: np.ndarray,
                    rates: np.ndarray) -> np.ndarray:
    """``(M,)`` UAV labels of the work cells: regions around spread centres, each given to
    the UAV that reaches it soonest (greedily, pairs by their first arrival), then balanced
    again to their owners' sweep rates."""
    n = len(rates)
    m = np.count_nonzero(work)
    _, cost = _centres(free, work, n, MoveGraph(free, 1))
    regions, _ = _balanced_labels(cost, np.full(n, m / n))
    arrive = t[:, work]                                   # (N UAVs, M cells)
    pair = np.full((n, n), FAR)                           # [UAV, region] first arrival
    for j in range(n):
        mine = regions == j
        if mine.any():
            pair[:, j] = arrive[:, mine].min(axis=1)
    owner = np.arange(n)
    for _ in range(n):
        i, j = np.unravel_index(np.argmin(pair), pair.shape)
        if pair[i, j] >= FAR:
            break
        owner[j] = i
        pair[i, :] = FAR
        pair[:, j] = FAR
    if len(set(rates.tolist())) > 1:
        regions, _ = _balanced_labels(cost, m * rates[owner] / rates.sum())
    return owner[regions]
