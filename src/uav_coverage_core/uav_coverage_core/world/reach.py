"""Distances over the move graph: how many steps a UAV of radius r needs, around walls.

A UAV of radius ``r`` [cells] moves in one step to any free cell within Chebyshev ``r``, so
the cells it can reach in ``k`` steps grow by that rule, never through an obstacle wider than
``r`` (for ``r = 1`` a wall one cell thick blocks). Every planner distance and the encoder's
``uncovered_dist`` read these fields instead of the Chebyshev distance, which sees the nearest
uncovered cell through a wall.

How: a breadth-first search whose every level is one masked Chebyshev dilation of the whole
frontier, on the grid packed into one Python integer (bit ``y * S + x``, row stride
``S = W + r``: the ``r`` guard columns keep a shift along x from wrapping into the next row).
A level of a 64 × 64 grid is a dozen integer operations on 4 kbit numbers, a few microseconds,
whatever the frontier holds. Written here rather than taken from a library: scipy's csgraph
would need the graph of ``(2r+1)^2`` edges a cell rebuilt whenever an obstacle moves, and
scikit-image's geodesic tools know only the 8-neighbour step.

``StepField`` is lazy: it searches only as many levels as the cells asked about need, so a
field that every UAV of a step shares (``Snapshot.cover_steps``) costs what the farthest
question costs.
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Iterable, Optional, Sequence

import numpy as np

from .grid import Cell

UNREACHABLE = -1   # the step count of a cell no path reaches


class MoveGraph:
    """The free cells of a grid as one packed integer, for a UAV of radius ``radius``."""

    def __init__(self, free: np.ndarray, radius: int):
        if radius < 0:
            raise ValueError(f"a move graph needs a radius >= 0 cells, got {radius}")
        self.height, self.width = free.shape
        self.radius = int(radius)       # 0: the UAV can only stay
        self.stride = self.width + max(self.radius, 1)
        self.nbits = self.height * self.stride
        self.free = self.pack(free)
        self.grid = self.pack(np.ones(free.shape, dtype=bool))

    # ------------------------------------------------------------------ packing
    def pack(self, mask: np.ndarray) -> int:
        """The ``(H, W)`` bool mask as an integer (bit ``y * stride + x``)."""
        padded = np.zeros((self.height, self.stride), dtype=bool)
        padded[:, :self.width] = mask
        return int.from_bytes(np.packbits(padded.ravel(), bitorder="little").tobytes(), "little")

    def unpack(self, bits: int) -> np.ndarray:
        """The ``(H, W)`` bool mask of an integer of ``pack``'s layout (bits off the grid
        dropped)."""
        bits &= self.grid
        raw = bits.to_bytes((self.nbits + 7) // 8, "little")
        flat = np.unpackbits(np.frombuffer(raw, dtype=np.uint8), bitorder="little",
                             count=self.nbits)
        return flat.reshape(self.height, self.stride)[:, :self.width].astype(bool)

    def bit(self, cell: Cell) -> int:
        return cell[1] * self.stride + cell[0]

    def cells_bits(self, cells: Iterable[Cell]) -> int:
        out = 0
        for c in cells:
            out |= 1 << self.bit(c)
        return out

    # ---------------------------------------------------------------- dilation
    def dilate(self, bits: int, radius: Optional[int] = None) -> int:
        """Every cell within Chebyshev ``radius`` (default the graph's) of a set bit, inside
        the grid (not masked by the free cells)."""
        r = self.radius if radius is None else radius
        if r > self.radius:
            raise ValueError(f"dilation by {r} exceeds the guard of {self.radius} columns")
        s = self.stride
        row = bits
        for k in range(1, r + 1):
            row |= (bits << k) | (bits >> k)
        out = row
        for k in range(1, r + 1):
            out |= (row << (k * s)) | (row >> (k * s))
        return out & self.grid

    def step(self, bits: int) -> int:
        """The free cells one move of a UAV on a set bit reaches (staying included)."""
        return self.dilate(bits) & self.free

    def components(self) -> np.ndarray:
        """``(H, W)`` int32: a label per set of free cells that reach each other (0 on
        obstacles, 1.. on free cells, in row-major order of their first cell)."""
        labels = np.zeros((self.height, self.width), dtype=np.int32)
        left = self.free
        n = 0
        while left:
            n += 1
            seen = left & -left          # the lowest free cell not labelled yet
            while True:
                grown = self.step(seen) | seen
                if grown == seen:
                    break
                seen = grown
            labels[self.unpack(seen)] = n
            left &= ~seen
        return labels


_GRAPHS: dict = {}      # (shape, free bytes, radius) -> (MoveGraph, components or None)
GRAPHS_MAX = 64
GRAPH_CELLS_MAX = 2_000_000   # [cells] and at most this many cells over all kept graphs: on a
                              # 500 x 500 map whose free cells change every step (dynamic
                              # obstacles) 64 graphs held 6 MB


def move_graph(free: np.ndarray, radius: int) -> MoveGraph:
    """The move graph of ``free`` for ``radius``, kept for the next caller with the same free
    cells (the snapshots of one mission, a rollout's steps: the obstacles rarely change)."""
    return _graph_entry(free, radius)[0]


def components(free: np.ndarray, radius: int) -> np.ndarray:
    """``MoveGraph.components`` of ``free`` for ``radius``, kept as ``move_graph`` is (read
    only: do not change it)."""
    entry = _graph_entry(free, radius)
    if entry[1] is None:
        entry[1] = entry[0].components()
        entry[1].flags.writeable = False
    return entry[1]


def _graph_entry(free: np.ndarray, radius: int) -> list:
    key = (free.shape, np.packbits(free).tobytes(), int(radius))
    entry = _GRAPHS.get(key)
    if entry is None:
        if len(_GRAPHS) >= min(GRAPHS_MAX, max(1, GRAPH_CELLS_MAX // max(free.size, 1))):
            _GRAPHS.clear()
        entry = _GRAPHS[key] = [MoveGraph(free, radius), None]
    return entry


_TO_FIELDS: "OrderedDict[tuple, tuple]" = OrderedDict()   # (id(graph), cell) -> (graph, StepField)
TO_FIELDS_MAX = 1024     # the fields to one cell kept, least recently asked dropped first
TO_FIELDS_BYTES = 64 << 20   # [bytes] and their levels and arrays at most about this much,
                             # checked every TO_FIELDS_CHECK new fields (they grow after)
TO_FIELDS_CHECK = 32
_to_added = 0


def field_to(graph: MoveGraph, cell: Cell) -> StepField:
    """The steps from every free cell to ``cell`` on ``graph``, kept for the next caller (it
    depends on the free cells alone, not on coverage: a UAV nearing its waypoint asks for the
    same field step after step, and every rollout of a decision asks for the same ones). Grown
    only as far as asked (``StepField``); the last ``TO_FIELDS_MAX`` kept, fewer where their
    levels pass ``TO_FIELDS_BYTES`` (a large map whose fields are searched whole)."""
    global _to_added
    key = (id(graph), tuple(cell))
    entry = _TO_FIELDS.get(key)
    if entry is not None and entry[0] is graph:
        _TO_FIELDS.move_to_end(key)
        return entry[1]
    f = StepField(graph, graph.cells_bits([cell]))
    _TO_FIELDS[key] = (graph, f)
    if len(_TO_FIELDS) > TO_FIELDS_MAX:
        _TO_FIELDS.popitem(last=False)
    _to_added += 1
    if _to_added % TO_FIELDS_CHECK == 0:
        sizes = [e[1].nbytes() for e in _TO_FIELDS.values()]
        total = sum(sizes)
        for size in sizes:
            if total <= TO_FIELDS_BYTES or len(_TO_FIELDS) <= 1:
                break
            _TO_FIELDS.popitem(last=False)
            total -= size
    return f


class StepField:
    """Steps [moves] from each free cell to the nearest cell of ``seeds`` for a UAV of the
    graph's radius (0 on a seed; ``UNREACHABLE`` where no path reaches one, and on
    obstacles). Searched level by level as far as the questions asked need."""

    def __init__(self, graph: MoveGraph, seeds: int):
        self.graph = graph
        frontier = seeds & graph.free
        self.levels: list[int] = [frontier] if frontier else []
        self._seen = frontier
        self._frontier = frontier
        self.done = not frontier
        self._array: Optional[np.ndarray] = None     # ``array``'s answer, once asked

    def nbytes(self) -> int:
        """About the bytes the field holds: its levels' bits and ``array``'s answer."""
        g = self.graph
        return (len(self.levels) * ((g.nbits + 7) // 8)
                + (0 if self._array is None else self._array.nbytes))

    def _grow(self) -> bool:
        """One more level; False once the search is exhausted."""
        if self.done:
            return False
        nxt = self.graph.step(self._frontier) & ~self._seen
        if not nxt:
            self.done = True
            return False
        self.levels.append(nxt)
        self._seen |= nxt
        self._frontier = nxt
        return True

    def at(self, cells: Sequence[Cell]) -> np.ndarray:
        """``(K,)`` int64 steps of each cell (``UNREACHABLE`` where none). The cells asked
        are found level by level in the grid's bits, then read in a window from the lowest of
        them up (a UAV's candidates lie within a few rows: small-integer tests)."""
        g = self.graph
        out = [UNREACHABLE] * len(cells)
        if not cells:
            return np.asarray(out, dtype=np.int64)
        stride = g.stride
        pos = [c[1] * stride + c[0] for c in cells]
        base = min(pos)
        rel = [p - base for p in pos]
        want = 0
        for b in rel:
            want |= 1 << b
        left = (want << base) & g.free
        levels = self.levels
        level = 0
        while left:
            if level >= len(levels) and not self._grow():
                break
            hit = levels[level] & left
            if hit:
                left ^= hit
                hit >>= base
                for k, b in enumerate(rel):
                    if hit >> b & 1:
                        out[k] = level
            level += 1
        return np.asarray(out, dtype=np.int64)

    def array(self) -> np.ndarray:
        """``(H, W)`` int32 steps of every cell (searches the whole field); a new array each
        call, from one kept after the first (a field shared by ``field_to``)."""
        if self._array is None:
            while self._grow():
                pass
            g = self.graph
            flat = np.full(g.nbits, UNREACHABLE, dtype=np.int32)
            size = (g.nbits + 7) // 8
            for step, bits in enumerate(self.levels):   # the levels are disjoint
                hit = np.unpackbits(np.frombuffer(bits.to_bytes(size, "little"), dtype=np.uint8),
                                    bitorder="little", count=g.nbits).view(bool)
                flat[hit] = step
            self._array = flat.reshape(g.height, g.stride)[:, :g.width].copy()
        return self._array.copy()


def cover_field(free: np.ndarray, todo: np.ndarray, radius: int,
                graph: Optional[MoveGraph] = None) -> StepField:
    """Steps until a UAV of ``radius`` on each free cell has a cell of ``todo`` in its
    footprint: the field from the free cells within Chebyshev ``radius`` of ``todo``."""
    graph = graph or MoveGraph(free, radius)
    return StepField(graph, graph.dilate(graph.pack(todo)) & graph.free)


def travel_lower_bound(free: np.ndarray, starts: Sequence[Cell], radii: Sequence[int],
                       need: int) -> Optional[int]:
    """The travel lower bound on steps until ``need`` free cells are covered: a UAV of
    radius ``r`` starting at ``s`` covers no cell ``c`` before it stands within Chebyshev
    ``r`` of ``c``, which takes at least the steps of the move graph from ``s``; at step ``t``
    the team can have covered only the free cells some UAV's ``t``-step reach sees, so ``t``
    must let that set hold ``need`` cells. None when no number of steps does (cells no UAV
    can reach). The obstacles of ``free`` only (a mission's static map)."""
    if need <= 0:
        return 0
    graphs: dict[int, MoveGraph] = {}
    reach, seen_at = [], []
    for s, r in zip(starts, radii):
        g = graphs.get(int(r)) or graphs.setdefault(int(r), MoveGraph(free, int(r)))
        start = g.cells_bits([tuple(s)]) & g.free
        reach.append((g, start))
        seen_at.append(start)
    # every graph packs with its own stride: count the union in the layout of a common one
    common = MoveGraph(free, max(graphs))
    free_bits = common.free
    t = 0
    while True:
        union = 0
        for (g, _), seen in zip(reach, seen_at):
            seen_mask = g.dilate(seen) & g.grid
            union |= seen_mask if g.stride == common.stride else common.pack(g.unpack(seen_mask))
        if (union & free_bits).bit_count() >= need:
            return t
        grown = [g.step(seen) | seen for (g, _), seen in zip(reach, seen_at)]
        if grown == seen_at:
            return None
        seen_at = grown
        t += 1
