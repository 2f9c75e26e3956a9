"""Distances over the move graph (``world.reach``) against a plain breadth-first search, the
travel lower bound against its definition, and walls that block a radius-1 UAV only."""
import numpy as np

from move_graph_ref import bfs_steps, cover_steps, random_map
from uav_coverage_core.world.reach import (UNREACHABLE, MoveGraph, StepField, cover_field,
                                           travel_lower_bound)


def test_step_fields_equal_a_plain_breadth_first_search():
    rng = np.random.default_rng(11)
    for _ in range(150):
        h, w = (int(v) for v in rng.integers(1, 28, 2))
        r = int(rng.integers(0, 4))
        free = random_map(rng, h, w, float(rng.random() * 0.6))
        seeds = rng.random((h, w)) < rng.choice([0.005, 0.05, 0.4])
        graph = MoveGraph(free, r)
        want = bfs_steps(free, seeds, r)
        assert np.array_equal(StepField(graph, graph.pack(seeds)).array(), want)
        cells = [(int(rng.integers(w)), int(rng.integers(h))) for _ in range(12)]
        got = StepField(graph, graph.pack(seeds)).at(cells)     # lazy: only what is asked
        assert got.tolist() == [int(want[y, x]) for x, y in cells]
        todo = free & (rng.random((h, w)) < 0.05)
        assert np.array_equal(cover_field(free, todo, r).array(), cover_steps(free, todo, r))


def test_a_one_cell_wall_blocks_radius_one_and_not_radius_two():
    free = np.ones((5, 9), dtype=bool)
    free[:, 4] = False                        # a wall from top to bottom, one cell thick
    seeds = np.zeros_like(free)
    seeds[2, 8] = True
    one = StepField(MoveGraph(free, 1), MoveGraph(free, 1).pack(seeds))
    two = StepField(MoveGraph(free, 2), MoveGraph(free, 2).pack(seeds))
    assert one.at([(0, 2)]).tolist() == [UNREACHABLE]
    assert two.at([(0, 2)]).tolist() == [5]   # x: 0 -> 2 -> 3 -> 5 (over the wall) -> 7 -> 8
    labels = MoveGraph(free, 1).components()
    assert labels[2, 0] != labels[2, 8] and labels[2, 4] == 0
    assert len(np.unique(MoveGraph(free, 2).components()[free])) == 1


def brute_travel(free, starts, radii, need):
    """The smallest t at which the cells within r of some UAV's t-step reach hold ``need``
    free cells, from per-UAV distance fields."""
    h, w = free.shape
    cover_at = np.full((h, w), np.iinfo(np.int64).max)
    for (sx, sy), r in zip(starts, radii):
        seed = np.zeros((h, w), dtype=bool)
        seed[sy, sx] = True
        d = bfs_steps(free, seed, r)
        for y, x in zip(*np.nonzero(d >= 0)):
            box = (slice(max(0, y - r), y + r + 1), slice(max(0, x - r), x + r + 1))
            cover_at[box] = np.minimum(cover_at[box], d[y, x])
    times = np.sort(cover_at[free])
    if need > len(times) or times[need - 1] == np.iinfo(np.int64).max:
        return None
    return int(times[need - 1]) if need > 0 else 0


def test_travel_bound_equals_its_definition():
    rng = np.random.default_rng(5)
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(3, 24, 2))
        free = random_map(rng, h, w, float(rng.random() * 0.5))
        cells = list(zip(*np.nonzero(free)))
        n = int(rng.integers(1, 5))
        picks = rng.choice(len(cells), size=min(n, len(cells)), replace=False)
        starts = [(int(cells[k][1]), int(cells[k][0])) for k in picks]
        radii = [int(rng.integers(1, 4)) for _ in starts]
        need = int(np.ceil(0.99 * free.sum() - 1e-9))
        assert travel_lower_bound(free, starts, radii, need) == brute_travel(free, starts,
                                                                            radii, need)


def test_fields_to_a_cell_are_shared_per_graph_and_dropped_oldest_first(monkeypatch):
    from uav_coverage_core.world import reach

    rng = np.random.default_rng(5)
    free = random_map(rng, 20, 24, 0.3)
    g, other = MoveGraph(free, 1), MoveGraph(free.copy(), 1)
    cell = tuple(int(v) for v in np.argwhere(free)[0][::-1])
    f = reach.field_to(g, cell)
    assert reach.field_to(g, cell) is f and reach.field_to(other, cell) is not f
    assert np.array_equal(f.array(), StepField(g, g.cells_bits([cell])).array())
    monkeypatch.setattr(reach, "TO_FIELDS_MAX", 3)
    reach._TO_FIELDS.clear()
    cells = [tuple(int(v) for v in c[::-1]) for c in np.argwhere(free)[:4]]
    kept = [reach.field_to(g, c) for c in cells[:3]]
    assert reach.field_to(g, cells[0]) is kept[0]            # asked again: the newest now
    reach.field_to(g, cells[3])                              # the fourth drops the oldest (1)
    assert reach.field_to(g, cells[0]) is kept[0] and reach.field_to(g, cells[1]) is not kept[1]


def test_fields_to_a_cell_are_dropped_oldest_first_past_their_byte_budget(monkeypatch):
    from uav_coverage_core.world import reach

    free = np.ones((30, 30), dtype=bool)
    g = MoveGraph(free, 1)
    monkeypatch.setattr(reach, "TO_FIELDS_CHECK", 1)
    reach._TO_FIELDS.clear()
    first = reach.field_to(g, (0, 0))
    first.array()                                     # searched whole: 30 levels and an array
    monkeypatch.setattr(reach, "TO_FIELDS_BYTES", first.nbytes() + 10)
    second = reach.field_to(g, (5, 5))                # over budget: the oldest goes
    assert reach.field_to(g, (5, 5)) is second and reach.field_to(g, (0, 0)) is not first
