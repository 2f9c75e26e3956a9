"""Random scenarios following the paper's Table II: grid sides W and H each drawn from
{20, 25, 30, 35} [cells], 1 to 7 UAVs, Chebyshev radii in {1, 2, 3} [cells], tau = 0.99.

``random_scenario(seed)`` is a pure function of its arguments (same seed, same scenario). The
keyword flags add what the paper's training episodes did not have: a few static obstacles,
dynamic obstacles, a UAV failure and a UAV join. Every result passes the loader's validation.

``family_scenario(family, seed)`` draws missions of the ``FAMILIES`` outside Table II (large
grids, large teams, obstacle blocks and walls, dynamic obstacles, a failure, a join, long thin
grids): the generalisation suite (``bench.general``) flies them on fixed seeds, and training
may widen its draw with them on other seeds.

``MAP_FAMILIES`` are families of their own, for training data and held-out tests of
coverage around walls (``scenario.procedural``): rooms with doors, mazes, warehouse aisles and
random obstacles (10-35 %), 4-16 UAVs of mixed radii launched from one site (the free cells
nearest a corner, ``scenario.maps.launch``) or scattered. ``family_scenario`` draws them too;
the general suite does not fly them, and the maps suite (``bench.maps``) flies the public
MovingAI maps instead.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .area_bound import lower_bound_steps
from .loader import scenario_from_dict
from .maps.launch import launch_cells
from .model import DynamicObstacles, Event, Scenario, UavSpec
from .procedural import layout

TABLE2_SIDES = (20, 25, 30, 35)   # [cells] choices for W and for H
TABLE2_RADII = (1, 2, 3)          # [cells] Chebyshev coverage radii
TABLE2_UAVS = (1, 7)              # smallest and largest team
TABLE2_THRESHOLD = 0.99

START_CHOICES = ("drawn", "given", "mixed")


def team_range(value, name: str = "uavs") -> tuple[int, int]:
    """``value`` as the smallest and largest team ``(lo, hi)``, 1 <= lo <= hi; ValueError
    naming ``name`` otherwise (``collect --uavs``, ``train --dagger-uavs``)."""
    team = tuple(int(n) for n in value)
    if len(team) != 2 or team[0] < 1 or team[1] < team[0]:
        raise ValueError(f"{name} must be the smallest and largest team, 1 <= lo <= hi (e.g. "
                         f"1,12), got {','.join(map(str, team))}")
    return team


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
    if not sides or not radii:
        raise ValueError("sides and radii must be non-empty")
    uavs = team_range(uavs)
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


# ------------------------------------------------------------------ families beyond Table II
@dataclass(frozen=True)
class Family:
    """A kind of mission outside Table II's draw (``family_scenario``). Sides are drawn as
    integers in ``sides`` (both W and H) or, for ``thin``, one side in ``sides`` and the
    other in ``short``; ``blocks`` is the range of the grid's share under obstacle blocks and
    walls (for ``layout`` ``scatter``: the share of blocked cells); ``dynamic``, ``fail`` and
    ``join`` as ``random_scenario``'s flags. ``layout``: a ``scenario.procedural`` map instead
    of blocks; ``launch``: ``scattered`` (starts drawn by the world), ``site`` (the free cells
    nearest a corner drawn from the seed) or ``mixed`` (either, half the time); ``min_steps``:
    the smallest step limit."""

    name: str
    sides: tuple[int, int] = (20, 35)
    uavs: tuple[int, int] = (3, 7)
    short: Optional[tuple[int, int]] = None
    blocks: Optional[tuple[float, float]] = None
    dynamic: bool = False
    fail: bool = False
    join: bool = False
    layout: Optional[str] = None
    launch: str = "scattered"
    min_steps: int = 300


FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("large", sides=(40, 60), uavs=(3, 7)),
    Family("team", sides=(25, 45), uavs=(8, 12)),
    Family("blocks", sides=(25, 50), uavs=(3, 8), blocks=(0.05, 0.20)),
    Family("dynamic", sides=(26, 50), uavs=(3, 8), dynamic=True),
    Family("failure", sides=(26, 50), uavs=(3, 8), fail=True),
    Family("join", sides=(26, 50), uavs=(2, 8), join=True),
    Family("thin", sides=(40, 60), short=(6, 14), uavs=(2, 6)),
)}

MAP_FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("rooms", sides=(24, 48), uavs=(4, 16), layout="rooms", launch="mixed", min_steps=600),
    Family("maze", sides=(23, 40), uavs=(4, 16), layout="maze", launch="mixed", min_steps=600),
    Family("aisles", sides=(30, 64), uavs=(4, 16), layout="aisles", launch="mixed",
           min_steps=600),
    Family("random_obstacles", sides=(24, 56), uavs=(4, 16), layout="scatter",
           blocks=(0.10, 0.35), launch="mixed", min_steps=600),
)}


def _reach(free: np.ndarray, seed_cell: tuple[int, int]) -> np.ndarray:
    """Free cells 8-connected to ``seed_cell`` ((y, x)), by repeated dilation."""
    seen = np.zeros_like(free)
    seen[seed_cell] = True
    while True:
        p = np.pad(seen, 1)
        grown = p[1:-1, 1:-1].copy()
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                grown |= p[dy:dy + free.shape[0], dx:dx + free.shape[1]]
        grown &= free
        if (grown == seen).all():
            return seen
        seen = grown


def obstacle_blocks(rng: np.random.Generator, width: int, height: int,
                    share: float) -> np.ndarray:
    """An ``(H, W)`` bool map with about ``share`` of the cells under obstacle blocks
    (rectangles 2-7 cells a side) and walls (1-2 cells thick, a quarter to two thirds of the
    grid long), placed at random; a piece that would cut the free cells in two is not placed,
    so every free cell stays reachable."""
    blocked = np.zeros((height, width), dtype=bool)
    target = int(round(share * width * height))
    tries = 0
    while blocked.sum() < target and tries < 400:
        tries += 1
        if rng.random() < 0.6:
            bw, bh = int(rng.integers(2, 8)), int(rng.integers(2, 8))
        else:
            length = int(rng.integers(max(2, width // 4), max(3, 2 * width // 3) + 1))
            thick = int(rng.integers(1, 3))
            bw, bh = (length, thick) if rng.random() < 0.5 else (thick, min(length, height - 2))
        bw, bh = min(bw, width - 1), min(bh, height - 1)
        x, y = int(rng.integers(0, width - bw + 1)), int(rng.integers(0, height - bh + 1))
        trial = blocked.copy()
        trial[y:y + bh, x:x + bw] = True
        free = ~trial
        if free.sum() < 0.5 * width * height:
            continue
        ys, xs = np.nonzero(free)
        if _reach(free, (int(ys[0]), int(xs[0]))).sum() != free.sum():
            continue
        blocked = trial
    return blocked


def family_scenario(family: str | Family, seed: int, *, max_steps: Optional[int] = None,
                    name: Optional[str] = None) -> Scenario:
    """A random, valid mission of ``family`` (a ``FAMILIES`` name or a ``Family``) drawn from
    ``seed``: radii in {1, 2, 3}, tau = 0.99, starts drawn by the world from the seed.
    ``max_steps`` defaults to ``max(300, 5 x`` the area lower bound``)`` (large grids with small
    teams need more than Table II's 300)."""
    known = {**FAMILIES, **MAP_FAMILIES}
    if isinstance(family, str) and family not in known:
        raise ValueError(f"unknown family {family!r}; choose one of {', '.join(known)}")
    fam = known[family] if isinstance(family, str) else family
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xFA31]))
    long_side = int(rng.integers(fam.sides[0], fam.sides[1] + 1))
    if fam.short is not None:
        short = int(rng.integers(fam.short[0], fam.short[1] + 1))
        width, height = (long_side, short) if rng.random() < 0.5 else (short, long_side)
    else:
        width, height = long_side, int(rng.integers(fam.sides[0], fam.sides[1] + 1))
    blocked = np.zeros((height, width), dtype=bool)
    if fam.layout is not None:
        share = float(rng.uniform(*fam.blocks)) if fam.blocks is not None else 0.0
        blocked = layout(fam.layout, rng, width, height, share)
    elif fam.blocks is not None:
        blocked = obstacle_blocks(rng, width, height, float(rng.uniform(*fam.blocks)))
    ys, xs = np.nonzero(blocked)
    static = tuple((int(x), int(y)) for x, y in zip(xs, ys))
    n = int(rng.integers(fam.uavs[0], fam.uavs[1] + 1))
    radii = [int(rng.choice(TABLE2_RADII)) for _ in range(n)]
    free = width * height - len(static)
    dyn = DynamicObstacles()
    movers = 0
    if fam.dynamic:
        movers = int(rng.integers(2, max(3, free // 150) + 1))
        appear = float(rng.choice((0.0, 0.001, 0.002))) if rng.random() < 0.5 else 0.0
        dyn = DynamicObstacles(count=movers, move_prob=round(float(rng.uniform(0.2, 0.8)), 2),
                               appear_rate=appear, lifetime=int(rng.integers(3, 12)))
    bound = lower_bound_steps(free - movers, TABLE2_THRESHOLD, radii)
    limit = int(max_steps) if max_steps is not None else max(fam.min_steps, 5 * bound)
    events: list[Event] = []
    if fam.fail:
        lo, hi = 3, max(4, bound // 2)
        events.append(Event(step=int(rng.integers(lo, hi + 1)), fail=int(rng.integers(n))))
    if fam.join:
        lo, hi = 3, max(4, bound // 2)
        events.append(Event(step=int(rng.integers(lo, hi + 1)),
                            join=UavSpec(id=n, radius=int(rng.choice(TABLE2_RADII)))))
    starts: list = [None] * n
    launch = fam.launch
    if fam.layout is not None and launch == "mixed":
        launch = "site" if rng.random() < 0.5 else "scattered"
    if launch == "site":            # the free cells nearest a corner
        corner = [(0, 0), (width - 1, 0), (0, height - 1), (width - 1, height - 1)][
            int(rng.integers(4))]
        starts = launch_cells(blocked, corner, n)
    label = f"{fam.name}-{launch}" if fam.layout is not None else fam.name
    scenario = Scenario(name=name or f"{label}-{int(seed)}", seed=int(seed), width=width,
                        height=height, uavs=tuple(UavSpec(id=i, radius=r, start=starts[i])
                                                  for i, r in enumerate(radii)),
                        threshold=TABLE2_THRESHOLD, max_steps=limit, static_obstacles=static,
                        dynamic=dyn, events=tuple(events))
    return scenario_from_dict(scenario.to_dict(), source=f"family_scenario({fam.name}, {seed})")
