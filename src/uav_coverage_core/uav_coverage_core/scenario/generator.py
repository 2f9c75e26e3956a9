"""Random scenarios following the paper's Table II: grid sides W and H each drawn from
{20, 25, 30, 35} [cells], 1 to 7 UAVs, Chebyshev radii in {1, 2, 3} [cells], tau = 0.99.

``random_scenario(seed)`` is a pure function of its arguments (same seed, same scenario). The
keyword flags add what the paper's training episodes did not have: a few static obstacles,
dynamic obstacles, a UAV failure and a UAV join. Every result passes the loader's validation.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from .loader import scenario_from_dict
from .model import DynamicObstacles, Event, Scenario, UavSpec

TABLE2_SIDES = (20, 25, 30, 35)   # [cells] choices for W and for H
TABLE2_RADII = (1, 2, 3)          # [cells] Chebyshev coverage radii
TABLE2_UAVS = (1, 7)              # smallest and largest team
TABLE2_THRESHOLD = 0.99

START_CHOICES = ("drawn", "given", "mixed")


def random_scenario(seed: int, *, static: bool = False, dynamic: bool = False,
                    fail: bool = False, join: bool = False, starts: str = "drawn",
                    sides: tuple[int, ...] = TABLE2_SIDES, radii: tuple[int, ...] = TABLE2_RADII,
                    uavs: tuple[int, int] = TABLE2_UAVS, threshold: float = TABLE2_THRESHOLD,
                    max_steps: int = 300, on_failure: str = "lose_coverage",
                    name: Optional[str] = None) -> Scenario:
    """A random, valid scenario drawn from ``seed`` (an int >= 0).

    static:   a few static obstacle cells (up to ~4% of the grid, in short walls).
    dynamic:  moving obstacles (about one per 150 cells) and, half of the time, transient ones.
    fail:     one of the starting UAVs fails at a step in [5, max_steps // 4] (never the
              last one flying unless it is the only one).
    join:     a new UAV (next free id) joins at a step in [5, max_steps // 3].
    starts:   ``drawn`` (no start: the world draws them from the seed), ``given`` (every UAV
              gets a distinct free start) or ``mixed`` (each UAV one or the other).
    sides, radii, uavs: the Table II ranges, replaceable (e.g. small grids for crowded tests).
    The scenario's own ``seed`` is ``seed``; its name is ``random-<seed>`` unless given.
    """
    if starts not in START_CHOICES:
        raise ValueError(f"starts must be one of {', '.join(START_CHOICES)}, got {starts!r}")
    if not sides or not radii or uavs[0] < 1 or uavs[1] < uavs[0]:
        raise ValueError("sides and radii must be non-empty and uavs a range (lo, hi), 1 <= lo <= hi")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5CE7]))
    width = int(rng.choice(sides))
    height = int(rng.choice(sides))
    cells = width * height
    blocked = np.zeros((height, width), dtype=bool)

    static_cells: list[tuple[int, int]] = []
    if static:
        budget = min(int(rng.integers(1, max(2, cells // 25) + 1)), cells - 1)
        while len(static_cells) < budget:
            x, y = int(rng.integers(width)), int(rng.integers(height))
            dx, dy = ((1, 0), (0, 1))[int(rng.integers(2))]
            for k in range(int(rng.integers(1, 6))):      # a short wall from (x, y)
                cx, cy = x + k * dx, y + k * dy
                if cx >= width or cy >= height or blocked[cy, cx] or len(static_cells) >= budget:
                    break
                blocked[cy, cx] = True
                static_cells.append((cx, cy))
    free = cells - len(static_cells)

    movers = 0
    dyn = DynamicObstacles()
    if dynamic:
        movers = int(rng.integers(1, max(1, cells // 150) + 1))
        appear = float(rng.choice((0.0, 0.001, 0.002, 0.005))) if rng.random() < 0.5 else 0.0
        dyn = DynamicObstacles(count=movers, move_prob=round(float(rng.uniform(0.1, 0.8)), 2),
                               appear_rate=appear, lifetime=int(rng.integers(3, 16)))

    extra = 1 if join else 0
    n = int(rng.integers(uavs[0], uavs[1] + 1))
    n = max(1, min(n, free - movers - extra))
    if n + movers + extra > free:       # a tiny grid: fewer movers, then no join
        movers = max(0, free - n - extra)
        dyn = DynamicObstacles(movers, dyn.move_prob, dyn.appear_rate, dyn.lifetime)
        if n + movers + extra > free:
            extra, join = 0, False

    free_ys, free_xs = np.nonzero(~blocked)
    order = rng.permutation(len(free_xs))
    pool = [(int(free_xs[k]), int(free_ys[k])) for k in order]   # distinct free cells
    team = []
    for i in range(n):
        given = starts == "given" or (starts == "mixed" and rng.random() < 0.5)
        start = pool.pop() if given else None
        team.append(UavSpec(id=i, radius=int(rng.choice(radii)), start=start))

    events: list[Event] = []
    if fail:
        hi = max(5, max_steps // 4)
        step = int(rng.integers(min(5, max_steps), min(hi, max_steps) + 1))
        events.append(Event(step=step, fail=int(rng.integers(n))))
    if join:
        hi = max(5, max_steps // 3)
        step = int(rng.integers(min(5, max_steps), min(hi, max_steps) + 1))
        start = pool.pop() if (rng.random() < 0.5 and pool) else None
        events.append(Event(step=step, join=UavSpec(id=n, radius=int(rng.choice(radii)),
                                                     start=start)))

    scenario = Scenario(name=name or f"random-{int(seed)}", seed=int(seed), width=width,
                        height=height, uavs=tuple(team), threshold=float(threshold),
                        max_steps=int(max_steps), on_failure=on_failure,
                        static_obstacles=tuple(static_cells), dynamic=dyn, events=tuple(events))
    # the loader's checks are the definition of valid: never hand out one that fails them
    return scenario_from_dict(scenario.to_dict(), source=f"random_scenario({seed})")
