"""The rollout teacher: one-step policy improvement over the expert, for offline teaching.

For UAV ``i`` at step ``t`` (the UAVs before it in the decision order have claimed their
cells) the expert (``planners.expert``) scores every candidate. The best ``k`` unblocked ones
by the expert's Q (the expert's own pick first) are each flown ahead headless: UAV ``i`` takes
the candidate, the UAVs after it in this step and the whole team in the steps after decide as
the expert would (a ``fork`` of the expert's plan, the chain of ``planners.base``), up to
``horizon`` steps or until C >= tau. The candidate whose rollout reaches tau first wins (ties:
the one the expert ranks higher); a rollout cut at the horizon counts its steps plus the
steps its lane plan still has to fly (the longest remaining route: a cost-to-go estimate).

The rollout flies a model of the world built from the Snapshot alone, so it runs wherever a
planner runs and the same snapshots give the same decisions (no randomness): the obstacles
stay as they are now, no failure or join comes, the decision order stays the snapshot's.
Where that model is the world (static obstacles, no events, the ``id`` order) and the horizon
is the whole mission, the rollout of the expert's own pick is the expert's flight from there,
so the chosen move never needs more steps than the expert would from the same state (the
classical rollout improvement; ``tests/test_rollout_teacher.py`` holds it).

Values (a teacher's ``ActionValues``): a rolled-out candidate scores
``Q = 100 * exp(-(cost - best))`` with cost in steps (one step slower: about 37; the winner
100, a tie below it 99.99); the other unblocked candidates keep the expert's order below the
worst rolled-out one; blocked cells 0. Each reason says what its rollout gave.

Cost per decision: ``k`` rollouts of up to ``horizon`` team steps, each step one expert
decision per UAV (``benchmarks/bench_rollout.py`` measures it). A rollout that is a flight
already flown this step (the expert's own pick is mostly the flight of the cell the UAV before
took) is not flown again, and on large missions a decision's rollouts go to worker processes
(``planners.rollout_pool``; ``benchmarks/bench_rollout_large.py`` measures both on the
161 x 63 warehouse).

Defaults, by measurement (docs/teacher.md; 2026-12-24, Table III x 20 and the general
suite's first 3 missions a family): ``k = 8``, ``horizon = 60`` (every Table III mission
whole), ``plans`` on: 1.590x the area bound, 0.941x the expert on Table III x 20 (k = 4 without
``plans``: 1.623x, 0.961x; k = 16: 1.587x at twice the cost; 17 partition settings instead of
6: no gain) and 0.895x the expert on the general suite (k = 4: 0.933x; ``dynamic`` 0.954x
against 1.032x), never more steps than the expert, 22 ms a decision on Table III and 51 ms on
the general suite. A 20-step horizon with the plan's cost-to-go was worse (Table III x 5:
0.983x the expert, 3 missions slower than it). Options: ``budget`` caps the UAV decisions of
a rollout; ``replan`` also flies each candidate with a new expert plan at the next step;
``plans`` picks the partition settings at the first decision by their whole flights
(``PLAN_VARIANTS``). All keep the expert's own pick among those compared, so the improvement
above holds.
"""
from __future__ import annotations

import math
from typing import Optional


from ..world.grid import Cell
from ..world.snapshot import Snapshot
from .base import ActionValues, Planner, blocked_cells
from .expert import ExpertPlanner
from .fly_ahead import scenario_threshold  # noqa: F401  (the rollout's tests read it here)
from .rollout_pool import RolloutPool, StepFlights

DEFAULT_K = 8            # candidates rolled out per decision
DEFAULT_HORIZON = 60     # [steps] a rollout flies at most (Table III missions: all of it)
DEFAULT_REPLAN = False   # True: also roll each candidate out with a new plan at the next step
DEFAULT_BUDGET = None    # UAV decisions a rollout may take: horizon <= budget // UAVs
DEFAULT_PLANS = True     # the partition settings chosen by whole flights at the first decision
DEFAULT_MIN_Q = 0.0      # roll out only candidates the expert scores at least this (its pick always)
BASE_KIND = "auto"       # the base expert's plan kind: the detour rule (a rollout replans often; flown
                         # would fly every kind whole at each of its plans)
# ``plans``: the partition settings (``expert_lanes.make_plan``) whose whole expert flights are
# compared at the first decision; the best becomes the base expert (the default first: ties)
PLAN_VARIANTS = ({}, {"efficiency": 0.5}, {"efficiency": 0.7}, {"efficiency": 0.9},
                 {"efficiency": 1.0}, {"cut_candidates": 8, "budget": 400})


class RolloutPlanner(Planner):
    """One-step rollout over the expert (module docstring). ``k``: candidates rolled out per
    decision (>= 1; 1 flies as the expert); ``horizon``: steps [steps] a rollout flies at most
    (None: to tau or ``step_limit``); ``step_limit``: the step [steps] at which a rollout that
    has not reached tau stops (the missions' default ``max_steps``); ``workers``: processes
    that fly a large decision's rollouts (``planners.rollout_pool``; None: one per core, 1 in
    a worker process; the decisions are the same whatever the number); ``reuse``: a rollout
    that is a flight already flown this step is not flown again (the same decisions; off: for
    measuring it)."""

    name = "rollout"

    def __init__(self, k: int = DEFAULT_K, horizon: Optional[int] = DEFAULT_HORIZON,
                 step_limit: int = 300, replan: bool = DEFAULT_REPLAN,
                 budget: Optional[int] = DEFAULT_BUDGET, plans: bool = DEFAULT_PLANS,
                 min_q: float = DEFAULT_MIN_Q, workers: Optional[int] = None,
                 reuse: bool = True):
        if int(k) < 1:
            raise ValueError(f"k must be >= 1, got {k}")
        if horizon is not None and int(horizon) < 1:
            raise ValueError(f"horizon must be >= 1 step (or None: the whole mission), got {horizon}")
        self.k = int(k)
        self.horizon = None if horizon is None else int(horizon)
        self.step_limit = int(step_limit)
        if budget is not None and int(budget) < 1:
            raise ValueError(f"budget must be >= 1 UAV decision (or None), got {budget}")
        self.replan = bool(replan)
        self.plans = bool(plans)
        self.plan_choice: dict = {}          # the settings chosen (``plans``)
        self.budget = None if budget is None else int(budget)
        if not 0.0 <= float(min_q) <= 100.0:
            raise ValueError(f"min_q must be a Q value in [0, 100], got {min_q}")
        self.min_q = float(min_q)
        self.base = ExpertPlanner(plan_kind=BASE_KIND)
        self._replan_at: Optional[int] = None   # the step at which the base plans anew
        self.pool = RolloutPool(workers)
        self.reuse = bool(reuse)
        self.step_flights = StepFlights()   # this step's flights, for the UAVs after
        self.reused = 0             # rollouts not flown: a flight of this step was the same
        self.rollouts = 0           # rollouts flown since reset
        self.rollout_steps = 0      # team steps flown in them
        self.last: dict = {}        # the last score's rollouts: {"expert": .., "chosen": ..}

    def reset(self, seed: int = 0) -> None:
        self.base = ExpertPlanner(plan_kind=BASE_KIND)
        self.plan_choice = {}
        self._replan_at = None
        self.step_flights = StepFlights()
        self.rollouts = self.rollout_steps = self.reused = 0

    def close(self) -> None:
        """Stop the worker processes (they start again when needed)."""
        self.pool.close()

    def _sync(self, snap: Snapshot) -> None:
        """A new plan chosen for this step (``replan``): the base expert forgets its plan."""
        if self._replan_at is not None and snap.step >= self._replan_at:
            self.base.reset()
            self._replan_at = None
        if self.plans and self.base._state is None:   # noqa: SLF001 - no plan yet
            flown = self._fly([(snap, ExpertPlanner(plan_search=v, plan_kind=BASE_KIND), {}, False)
                               for v in PLAN_VARIANTS])
            self.plan_choice = PLAN_VARIANTS[min((o[0], i) for i, o in enumerate(flown))[1]]
            self.base = ExpertPlanner(plan_search=self.plan_choice, plan_kind=BASE_KIND)

    def prepare(self, snap: Snapshot, uav_id: int) -> None:
        self._sync(snap)
        self.base.prepare(snap, uav_id)

    # ------------------------------------------------------------------ rollouts
    def rollout(self, snap: Snapshot, expert: ExpertPlanner, claimed: dict[int, Cell],
                replan: bool = False) -> tuple:
        """Fly ahead from ``snap`` with the UAVs of ``claimed`` on their claims and the rest of
        the team deciding as ``expert`` (a fork: it is changed); ``rollout_pool.fly_rollout``.
        Returns ``(cost, steps, reached)``; ``replan``: a new plan at the next step."""
        return self._fly([(snap, expert, claimed, replan)])[0][:3]

    def _fly(self, todo: list[tuple]) -> list[tuple]:
        """``fly_rollout`` of each ``(snap, expert, claims, replan)``, in workers where that
        pays; counted."""
        jobs = [(s, e, c, self.horizon, self.budget, self.step_limit, p) for s, e, c, p in todo]
        out = self.pool.run(jobs)
        self.rollouts += len(out)
        self.rollout_steps += sum(o[1] for o in out)
        return out

    def _flights(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell], cells: list,
                 tried: list[tuple]) -> dict:
        """The outcome of each tried ``(candidate, replan)``: a flight of this step that was
        the same (``rollout_pool.StepFlights``), else flown (in workers where that pays)."""
        self.step_flights.at(snap, self.base, self.base._state)   # noqa: SLF001 - its plan
        flown, todo = {}, []
        for k, p in tried:
            claims = {**claimed, uav_id: cells[k]}
            same = None if p or not self.reuse else self.step_flights.find(claims)
            if same is not None:
                flown[(k, p)] = same
                self.reused += 1
            else:
                todo.append(((k, p), claims))
        for ((k, p), claims), outcome in zip(todo, self._fly(
                [(snap, self.base.fork(), claims, replan) for (_, replan), claims in todo])):
            flown[(k, p)] = outcome
            if not p:
                self.step_flights.keep(claims, outcome)
        return flown

    # ------------------------------------------------------------------- scoring
    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        self._sync(snap)
        base = self.base.score(snap, uav_id, claimed)
        cells = base.cells
        if not cells:
            return ActionValues(uav_id, (), (), (), self.name)
        blocked = blocked_cells(snap, uav_id, claimed)
        free_k = [k for k, c in enumerate(cells) if c not in blocked]
        ranked = sorted(free_k, key=lambda k: (-base.scores[k], k))   # the expert's pick first
        top = [k for k in ranked[:self.k] if k == ranked[0] or base.scores[k] >= self.min_q]
        self.last = {}
        if len(top) < 2:                   # nothing to compare: the expert's values
            return ActionValues(uav_id, cells, base.scores,
                                tuple(f"expert: {r}" for r in base.reasons), self.name)
        pending = self._replan_at == snap.step + 1
        plans = (pending,) if pending or not self.replan else (False, True)
        tried = [(k, p) for k in top for p in plans]        # the expert's own pick first
        flown = self._flights(snap, uav_id, claimed, cells, tried)
        first = min(tried, key=lambda kp: (flown[kp][0], tried.index(kp)))
        best, new_plan = first
        outcome = {k: min((flown[(k, p)] for p in plans), key=lambda o: o[0]) for k in top}
        outcome[best] = flown[first]        # each candidate by its better plan
        if new_plan and not pending:
            self._replan_at = snap.step + 1
        best_cost = outcome[best][0]
        expert_steps = flown[tried[0]][1]
        self.last = {"expert": flown[tried[0]][:3], "chosen": outcome[best][:3], "cell": cells[best],
                     "new_plan": new_plan}
        scores = [0.0] * len(cells)
        reasons = list(base.reasons)
        for k in top:
            cost, steps, reached = outcome[k][:3]
            q = 100.0 * math.exp(-max(0.0, cost - best_cost))
            scores[k] = q if k == best else min(q, 99.99)
            what = f"tau in {steps} step(s)" if reached else f"{steps} step(s) flown, ~{cost:.0f} to tau"
            rel = "the expert's pick" if k == top[0] else f"expert's pick: {expert_steps}"
            if k == best and new_plan and not pending:
                rel += "; then a new plan"
            reasons[k] = f"rollout: {what} ({rel})"
        floor = 0.99 * min(scores[k] for k in top)
        kth = base.scores[top[-1]]
        for k in ranked[len(top):]:
            scores[k] = floor * base.scores[k] / kth if kth > 0 else 0.0
            reasons[k] = f"not rolled out (expert rank {ranked.index(k) + 1}): {base.reasons[k]}"
        return ActionValues(uav_id, cells, tuple(scores), tuple(reasons), self.name)
