"""The lane planner's fast paths (issue 14) leave its plans exactly as they were.

``make_plan`` on fixed seeded problems (the paper's sizes up to 12 UAVs on 60 x 60, with
obstacles, covered patches and one-UAV plans) must give the very plans, bit for bit, that
it gave before it was made faster: their CRC-32s were recorded with the planner of commit
d4c3889. A change of what the planner plans must record them again, on purpose. The scalar
lane-model time equals the vectorised one on random rectangles.
"""
from __future__ import annotations

import zlib

import numpy as np

from uav_coverage_core.planners.expert_lanes import make_plan
from uav_coverage_core.planners.expert_partition import _leaf_time_one, leaf_time_vec

# make_plan of _cases(), as _digest gives, at d4c3889 (before the speed-ups)
RECORDED = [2067733419, 172709541, 3759525266, 4281494109, 860958074, 3466944358, 210549727]


def _cases():
    rng = np.random.default_rng(14)
    for w, h, n in ((12, 9, 2), (30, 35, 6), (24, 20, 4), (60, 60, 10), (50, 44, 12),
                    (40, 18, 3), (60, 60, 1)):
        free = rng.random((h, w)) > 0.08
        covered = np.zeros((h, w), bool)
        for _ in range(int(rng.integers(0, 6))):
            x, y = int(rng.integers(w)), int(rng.integers(h))
            covered[max(y - 6, 0):y + 6, max(x - 9, 0):x + 9] = True
        pos = [(int(rng.integers(w)), int(rng.integers(h))) for _ in range(n)]
        radii = [int(rng.integers(1, 4)) for _ in range(n)]
        yield free & ~covered, pos, radii, int(rng.integers(0, 20))


def _digest(plan) -> int:
    text = repr(([(r.x0, r.x1, r.y0, r.y1) if r else None for r in plan.regions],
                 [[tuple(map(int, c)) for c in rt] for rt in plan.routes], plan.estimate))
    return zlib.crc32(text.encode())


def test_plans_are_the_ones_recorded_before_the_speed_ups():
    got = [_digest(make_plan(u, p, r, allowed=a)) for u, p, r, a in _cases()]
    assert got == RECORDED


def test_scalar_lane_time_equals_the_vectorised_one():
    rng = np.random.default_rng(7)
    for _ in range(500):
        x0, y0 = (int(v) for v in rng.integers(0, 50, 2))
        x1, y1 = x0 + int(rng.integers(1, 40)), y0 + int(rng.integers(1, 40))
        p = (int(rng.integers(0, 90)), int(rng.integers(0, 90)))
        r = int(rng.integers(1, 4))
        want = float(leaf_time_vec((x0, x1, y0, y1), p, r))
        got = _leaf_time_one((x0, x1, y0, y1), p, r)
        assert type(got) is float and got == want


def test_help_targets_leave_out_the_cells_the_other_routes_sweep():
    """A UAV whose route is done helps where no other route's next 400 waypoints sweep."""
    from uav_coverage_core.planners.expert import ExpertPlanner
    from uav_coverage_core.scenario.model import Scenario, UavSpec
    from uav_coverage_core.world.world import World

    rng = np.random.default_rng(3)
    for trial in range(6):
        w, h, n = int(rng.integers(12, 40)), int(rng.integers(10, 30)), int(rng.integers(2, 8))
        cells = rng.choice(w * h, n, replace=False)
        uavs = tuple(UavSpec(i, int(rng.integers(1, 4)), (int(c % w), int(c // w)))
                     for i, c in enumerate(cells))
        snap = World(Scenario("help", trial, w, h, uavs, max_steps=50)).snapshot()
        expert = ExpertPlanner()
        expert.plan_costs(snap, 0)
        st = expert._state
        done = [i for i in st.tracks if i % 2 == 0]
        for i in done:                       # these UAVs' routes are done
            st.tracks[i].ptr = len(st.tracks[i].route)
        expert._ctx = None
        ctx = expert._prepare(snap)
        uncovered = ~snap.obstacles & ~snap.covered
        for i in done:
            swept = np.zeros_like(uncovered)
            for j, tr in st.tracks.items():
                if j != i:
                    for x, y in tr.route[tr.ptr:tr.ptr + 400]:
                        r = tr.radius
                        swept[max(y - r, 0):y + r + 1, max(x - r, 0):x + r + 1] = True
            want = uncovered & ~swept
            want = want if want.any() else uncovered
            assert np.array_equal(ctx.help_target[i], want), (trial, i)


def _prune_by_definition(uncovered, p, r, route):
    """``prune`` as first written: every pass looks at every waypoint not yet pinned."""
    h, w = uncovered.shape
    pts = [tuple(p)] + list(route)
    cnt = np.where(uncovered, 0, 1 << 24).astype(np.int64)
    for x, y in pts:
        cnt[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1] += 1
    pinned = [False] * len(pts)
    changed = True
    while changed:
        changed = False
        k = 1
        while k < len(pts):
            x, y = pts[k]
            sl = (slice(max(0, y - r), y + r + 1), slice(max(0, x - r), x + r + 1))
            if not pinned[k] and (cnt[sl] <= 1).any():
                pinned[k] = True
            elif not pinned[k] and (k == len(pts) - 1 or max(
                    abs(pts[k + 1][0] - pts[k - 1][0]), abs(pts[k + 1][1] - pts[k - 1][1])) <= r):
                cnt[sl] -= 1
                del pts[k], pinned[k]
                changed = True
                continue
            k += 1
    return pts[1:]


def test_prune_drops_the_waypoints_its_definition_drops():
    """The pre-pinned, look-again-only-when-changed prune equals the plain passes, on
    random walks (dense and sparse uncovered cells, every radius)."""
    from uav_coverage_core.planners.expert_lanes import prune

    rng = np.random.default_rng(21)
    dropped = 0
    for _ in range(600):
        w, h, r = int(rng.integers(4, 40)), int(rng.integers(4, 40)), int(rng.integers(1, 4))
        uncovered = rng.random((h, w)) < rng.uniform(0.2, 1.0)
        cur = p = (int(rng.integers(w)), int(rng.integers(h)))
        route = []
        for _ in range(int(rng.integers(1, 40))):
            cur = (int(np.clip(cur[0] + rng.integers(-r, r + 1), 0, w - 1)),
                   int(np.clip(cur[1] + rng.integers(-r, r + 1), 0, h - 1)))
            route.append(cur)
        want = _prune_by_definition(uncovered, p, r, route)
        assert prune(uncovered, p, r, list(route)) == want
        dropped += len(route) - len(want)
    assert dropped > 500     # the walks overlap: prune has work to do
