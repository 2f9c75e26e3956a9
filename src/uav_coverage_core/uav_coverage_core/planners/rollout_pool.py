"""The rollout teacher's flights (``planners.rollout``): one rollout as a pure function of its
inputs, the flights of one decision shared out over worker processes, and the flights of one
step kept for the UAVs after it.

A rollout depends on nothing but the snapshot, the forked expert, the claims and the limits,
so a worker process flies it as this process would: the decisions are the same with one
worker or several (``tests/test_rollout_teacher.py`` holds it). Workers pay off on large
missions only (a rollout of the 161 x 63 warehouse with 10 UAVs is 0.1-0.3 s; on Table III 3
ms, less than a round trip to a worker), so a decision goes to them when its rollouts take at
least ``PARALLEL_MIN_DECISIONS`` UAV decisions each.

The step's flights (``StepFlights``): a rollout of UAV ``j`` whose claims (the UAVs before it in
the order and its candidate) are the first moves of a flight already flown this step, from the
same plan, is that flight: the UAVs after ``j`` decide as the expert did in it, from the same
state (the expert's bookkeeping of a UAV's advised cell is set by the same decision). The
expert's own pick for UAV ``j`` is mostly the flight of the cell UAV ``j - 1`` took.
"""
from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Optional

from ..world.grid import Cell
from ..world.snapshot import Snapshot
from .fly_ahead import flight, shortfall

TIE_WEIGHT = 0.5         # < 1: the shortfall-area tie-break never outweighs one step
PARALLEL_MIN_DECISIONS = 200   # [UAV decisions] a rollout at least, for a decision to go to workers
MAX_WORKERS = 4


def _plan_left(expert) -> int:
    """The steps [steps] the expert's lane plan still has to fly: its longest remaining route."""
    st = expert._state          # noqa: SLF001 - the expert's own bookkeeping, read only
    if st is None:
        return 0
    return max((len(t.route) - t.ptr for t in st.tracks.values()), default=0)


def fly_rollout(snap: Snapshot, expert, claimed: dict[int, Cell], horizon: Optional[int],
                budget: Optional[int], step_limit: int, replan: bool = False) -> tuple:
    """Fly ahead from ``snap`` with the UAVs of ``claimed`` on their claims and the rest of the
    team deciding as ``expert`` (a fork: it is changed). Returns ``(cost, steps, reached,
    first)``: ``steps`` [steps] flown, ``cost`` those plus the cost-to-go when cut at the
    horizon, plus ``TIE_WEIGHT`` times the mean shortfall share over the flight; ``first``: the
    team's cells after the first step. ``replan``: the expert makes a new plan at the next
    step; ``budget``: at most that many UAV decisions (the horizon shortened)."""
    need0 = max(shortfall(snap), 1)
    if budget is not None:
        horizon = max(1, min(horizon or budget, budget // max(len(snap.order), 1)))
    area = 0.0
    first = None
    for steps, world in enumerate(flight(snap, expert, claimed,
                                         after_first=expert.reset if replan else None), 1):
        if first is None:
            first = dict(world.cells)
        area += world.shortfall / need0
        if world.shortfall == 0 or world.step >= step_limit:
            break
        if horizon is not None and steps >= horizon:
            break
    reached = world.shortfall == 0
    cost = float(steps)
    if not reached and world.step < step_limit:
        expert.prepare(world.snapshot(), snap.order[0])   # the plan as of the last step
        cost += max(_plan_left(expert), 1)
    elif not reached:
        cost += world.shortfall / need0
    return cost + TIE_WEIGHT * area / steps, steps, reached, first


def _fly_job(job: tuple) -> tuple:
    return fly_rollout(*job)


def auto_workers() -> int:
    """Worker processes for the rollouts: the cores (at most ``MAX_WORKERS``), or 1 in a
    process that is itself a worker (a benchmark's or ``collect --jobs``': its siblings have
    the cores)."""
    if multiprocessing.parent_process() is not None:
        return 1
    return max(1, min(os.cpu_count() or 1, MAX_WORKERS))


class RolloutPool:
    """Flies a decision's rollouts, in worker processes where that pays (module docstring);
    the processes start at the first such decision and stop with ``close``."""

    def __init__(self, workers: Optional[int] = None):
        if workers is not None and int(workers) < 1:
            raise ValueError(f"workers must be >= 1 (or None: one per core), got {workers}")
        self.asked = None if workers is None else int(workers)
        self._executor: Optional[ProcessPoolExecutor] = None

    @property
    def workers(self) -> int:
        """The processes it flies in: as asked, or ``auto_workers()`` in the process it is in
        (a planner copied into a worker process flies there alone)."""
        return auto_workers() if self.asked is None else self.asked

    def run(self, jobs: list[tuple]) -> list[tuple]:
        """``fly_rollout(*job)`` of each job, in order."""
        if self.workers <= 1 or len(jobs) < 2 or not self._large(jobs[0]):
            return [fly_rollout(*j) for j in jobs]
        if self._executor is None:
            ctx = multiprocessing.get_context("fork" if os.name == "posix" else "spawn")
            self._executor = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)
        return list(self._executor.map(_fly_job, jobs))

    @staticmethod
    def _large(job: tuple) -> bool:
        snap, _, _, horizon, budget, step_limit = job[:6]
        per = len(snap.order) * (horizon or max(step_limit - snap.step, 1))
        return min(per, budget or per) >= PARALLEL_MIN_DECISIONS

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def __getstate__(self):        # a planner copied into a worker takes no processes along
        return {"asked": self.asked, "_executor": None}


class StepFlights:
    """The flights flown this step from one plan (module docstring): the UAVs whose cells
    were claimed, the team's cells after the first step, the outcome."""

    def __init__(self):
        self.key: tuple = ()
        self.flights: list[tuple[frozenset, dict, tuple]] = []

    def at(self, *key) -> None:
        """Forget the flights unless ``key`` (the snapshot, the expert, its plan: held, and
        compared by identity) is the one they were flown from."""
        if len(key) != len(self.key) or any(a is not b for a, b in zip(key, self.key)):
            self.key, self.flights = key, []

    def find(self, claims: dict[int, Cell]) -> Optional[tuple]:
        """The outcome of a flight with ``claims``: one whose claimed UAVs are among them and
        whose first step put every UAV of ``claims`` on its claim (None: none flown)."""
        for ids, first, outcome in self.flights:
            if ids <= claims.keys() and all(first.get(i) == c for i, c in claims.items()):
                return outcome
        return None

    def keep(self, claims: dict[int, Cell], outcome: tuple) -> None:
        self.flights.append((frozenset(claims), outcome[3], outcome))
