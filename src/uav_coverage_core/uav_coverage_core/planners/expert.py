"""The built-in expert: a lane-sweep coverage plan, scored move by move as the teacher's Q values.

At the start of a mission (and whenever the snapshot disagrees with the plan) the expert splits
the uncovered cells among the UAVs and gives each a lane route (``expert_lanes``). Each step it
scores every candidate cell ``c`` of a UAV of radius ``r`` [cells] by a value in cells::

    v(c) = gain(c) - rate * J(c)            rate = 3r^2 + 2r (the most one step can gain)

``gain`` counts the free uncovered cells its footprint would cover there, outside the footprints
the UAVs earlier in the decision order have claimed; ``J`` is the number of steps [steps] the
move costs against the plan: 0 for the next waypoint, otherwise the steps still needed to reach
it. A UAV whose route is done helps: ``J`` is then the steps to the nearest uncovered cell not
swept by the routes of the others (any uncovered cell when there is none). Scores are
``Q = 100 * exp(-(max v - v) / rate)`` in (0, 100], the max over the cells not blocked: the best
free move scores 100, a move that loses one step's worth of coverage about 37. Blocked cells
(claimed, or held by a UAV that has not decided yet) score 0.

The plan is kept across steps but always checked against the snapshot: it is made again when
the UAVs (ids, radii) change (failure, join), when covered cells were lost (``lose_coverage``),
when a step was skipped or the planner was restarted, or when a UAV that did not follow the
expert's advice (another policy moved it) is far from its route and got no closer to its next
waypoint (a move towards a waypoint several moves away follows the plan), or when the snapshot's
``plan_epoch`` is not the one the plan was made at. A waypoint that stays out of reach
(blocked twice, or under an obstacle) is given up, and waypoints whose footprint holds no
uncovered cell any more are skipped.
"""
from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..world.grid import Cell, chebyshev, footprint_slices
from ..world.snapshot import Snapshot
from .base import ActionValues, Planner, blocked_cells, decide_one, first_unblocked
from .expert_lanes import make_plan, swept_by_routes
from .expert_regions import arrival_steps, detour, region_masks
from .expert_partition import Rect, rect_count
from .fly_ahead import fly
from ..world.reach import UNREACHABLE, cover_field
from .greedy import GreedyPlanner, box_counts, summed_area


# lanes: rectangles swept in lanes (``expert_lanes``); regions: shares of the move graph covered
# nearest first (``expert_regions``); nearest: no plan, every UAV makes for the nearest
# uncovered cells nobody else sweeps; greedy: the greedy planner's moves (``flown`` only);
# auto: regions where the walls lengthen the way to what is
# left by more than DETOUR_REGIONS (``expert_regions.detour``: mazes), lanes elsewhere; flown:
# the fastest of FLOWN_KINDS, each flown whole from the snapshot (``fly_ahead``)
PLAN_KINDS = ("flown", "auto", "lanes", "regions", "nearest")
FLOWN_KINDS = ("lanes", "regions", "nearest", "greedy")   # in this order: a tie keeps the first
DETOUR_REGIONS = 1.3
FLIGHT_LIMIT = 1000      # [steps] the first flight of ``flown`` stops here at the latest


def step_rate(r: int) -> int:
    """The most new cells one move of a UAV of radius r can add (a diagonal move)."""
    return 3 * r * r + 2 * r


@dataclass
class _Track:
    """One UAV's part of the plan: its route (cells) and the index of its next waypoint."""

    radius: int
    region: Optional[Rect]
    route: list[Cell]
    ptr: int = 0
    last_cell: Optional[Cell] = None
    stuck: int = 0
    on_route: Optional[Cell] = None  # the last cell where the UAV was where the plan said
    advised: Optional[Cell] = None   # the best unblocked cell the expert scored last
    area: Optional[np.ndarray] = None  # a region plan's cells (``expert_regions``): no route

    @property
    def target(self) -> Optional[Cell]:
        return self.route[self.ptr] if self.ptr < len(self.route) else None


@dataclass
class _State:
    key: tuple                      # (width, height, ((id, radius), ...))
    tracks: dict[int, _Track]
    step: int
    covered: np.ndarray
    epoch: int = 0                  # the snapshot's plan_epoch when the plan was made
    kind: str = ""                  # the plan's kind (PLAN_KINDS; ``flown``: the one chosen)


@dataclass
class _StepContext:
    snap: Snapshot
    uncovered: np.ndarray           # free & ~covered at this step
    help_target: dict[int, np.ndarray] = field(default_factory=dict)


def _closer(snap: Snapshot, a, wp: Optional[Cell], before: Optional[Cell]) -> bool:
    """A UAV that got closer to its next waypoint ``wp`` (over the move graph, from the cell
    ``before``) follows the plan: a transit to a waypoint several moves away passes cells that
    are not waypoints, and one round a wall may even lead away from it as the crow flies."""
    if wp is None or before is None:
        return False
    now, was = snap.steps_to(a.radius, wp).at([a.cell, before]).tolist()
    return 0 <= now and (was < 0 or now < was)


class ExpertPlanner(Planner):
    """Plan-following expert (see the module docstring). Deterministic: ``reset`` only
    forgets the plan."""

    name = "expert"

    def __init__(self, off_route_factor: int = 2, track_advice: bool = True,
                 plan_search: Optional[dict] = None, plan_kind: str = "flown",
                 refly_off_route: bool = True):
        if plan_kind not in PLAN_KINDS:
            raise ValueError(f"plan_kind must be one of {PLAN_KINDS}, got {plan_kind!r}")
        self.plan_kind = plan_kind
        if off_route_factor < 1:
            raise ValueError(f"off_route_factor must be >= 1, got {off_route_factor}")
        self.off_route_factor = off_route_factor  # off route: > factor * r cells from the route
        # remember each UAV's advised cell (a UAV that took it is not "off route"); off, the
        # plan depends on the snapshots alone (plan_tracker: the same in every node)
        self.track_advice = track_advice
        self.plan_search = dict(plan_search or {})   # make_plan's Partitioner settings
        # ``flown``: a UAV gone off its route gets a new plan after flying every kind again
        # (True) or a new plan of the kind in use (False: milliseconds, not seconds; the
        # onboard tracker's choice, plan_tracker)
        self.refly_off_route = refly_off_route
        self.reset()

    def reset(self, seed: int = 0) -> None:
        self._state: Optional[_State] = None
        self._ctx: Optional[_StepContext] = None
        self.plans_made = 0
        self.last_plan_kind = ""
        self.last_replan_reason = ""
        self.last_flights: dict[str, tuple[int, int]] = {}   # ``flown``: kind -> (steps, missing)

    def fork(self) -> "ExpertPlanner":
        """An independent copy that goes on from this plan and this step (the rollout teacher,
        ``planners.rollout``, flies it ahead without changing this one): each track is copied,
        the routes and the step's context are shared (neither is changed in place)."""
        twin = copy.copy(self)
        if self._state is not None:
            twin._state = dataclasses.replace(
                self._state, tracks={i: copy.copy(t) for i, t in self._state.tracks.items()})
        return twin

    # ------------------------------------------------------------------ planning
    @staticmethod
    def _key(snap: Snapshot) -> tuple:
        return (snap.width, snap.height, tuple((a.id, a.radius) for a in snap.agents))

    def _new_plan(self, snap: Snapshot, uncovered: np.ndarray,
                  kind: Optional[str] = None) -> dict[int, _Track]:
        """The tracks of a new plan of ``kind`` (default ``plan_kind``)."""
        pos, radii = [a.cell for a in snap.agents], [a.radius for a in snap.agents]
        kind, t = kind or self.plan_kind, None
        if kind == "flown":
            kind = self._flown_kind(snap)
        if kind in ("nearest", "greedy"):
            self.last_plan_kind = kind
            self.plans_made += 1
            return {a.id: _Track(a.radius, None, [], 0, a.cell, 0, a.cell) for a in snap.agents}
        if kind == "auto":
            t = arrival_steps(snap.free, pos, radii)
            kind = "regions" if detour(snap.free, uncovered, pos, radii, t) > DETOUR_REGIONS \
                else "lanes"
        self.last_plan_kind = kind
        if kind == "regions":
            masks = region_masks(snap.free, uncovered, pos, radii, t=t)
            self.plans_made += 1
            return {a.id: _Track(a.radius, None, [], 0, a.cell, 0, a.cell, area=masks[k])
                    for k, a in enumerate(snap.agents)}
        allowed = int((1.0 - snap.threshold) * np.count_nonzero(~snap.obstacles) + 1e-9)
        plan = make_plan(uncovered, [a.cell for a in snap.agents], [a.radius for a in snap.agents],
                         allowed=max(0, allowed), **self.plan_search)
        self.plans_made += 1
        return {a.id: _Track(a.radius, plan.regions[k], plan.routes[k], 0, a.cell, 0, a.cell)
                for k, a in enumerate(snap.agents)}

    def _flown_kind(self, snap: Snapshot) -> str:
        """The kind of ``FLOWN_KINDS`` whose expert flies the team from ``snap`` to tau in the
        fewest steps (``fly_ahead.fly``; a flight stops once it is no faster than the best so
        far, and one that missed tau loses to any that reached it: fewest cells missing). The
        flights are the expert teacher's own, advice tracked, whatever this planner tracks: a
        flight starts from the snapshot alone, so a lane-plan tracker (no memory of advice)
        still chooses as the teacher does."""
        best_kind, best = FLOWN_KINDS[0], None
        self.last_flights = {}
        for kind in FLOWN_KINDS:
            twin = GreedyPlanner() if kind == "greedy" else ExpertPlanner(
                self.off_route_factor, True, self.plan_search, plan_kind=kind)
            limit = snap.step + (best[1] if best is not None and best[0] == 0 else FLIGHT_LIMIT)
            steps, missing = fly(snap, twin, limit)
            self.last_flights[kind] = (steps, missing)
            if best is None or (missing, steps) < best:
                best_kind, best = kind, (missing, steps)
        return best_kind

    def _valid(self, st: Optional[_State], snap: Snapshot) -> bool:
        if st is None:
            reason = "no plan yet"
        elif st.key != self._key(snap):
            reason = "the UAVs changed"
        elif snap.step not in (st.step, st.step + 1):
            reason = f"the plan is for step {st.step}, the snapshot is step {snap.step}"
        elif (st.covered & ~snap.covered).any():
            reason = "covered cells were lost"
        elif st.epoch != snap.plan_epoch:
            reason = f"the swarm asked for new plans from step {snap.plan_epoch}"
        else:
            return True
        self.last_replan_reason = reason
        return False

    def _advance(self, st: _State, snap: Snapshot, uncovered: np.ndarray) -> bool:
        """Move every track's pointer past the waypoints reached or already swept. False when
        a UAV is far off its route (the plan must be made again)."""
        h, w = uncovered.shape
        sat = None        # summed-area table of ``uncovered``, made at the first swept check
        for a in snap.agents:
            tr = st.tracks[a.id]
            wp, before = tr.target, tr.last_cell
            window = tr.route[tr.ptr:tr.ptr + 3]
            if a.cell in window:
                tr.ptr += window.index(a.cell) + 1
                tr.stuck = 0
                tr.on_route = a.cell
            elif snap.step != st.step:
                tr.stuck = tr.stuck + 1 if a.cell == tr.last_cell else 0
                if tr.stuck >= 2:  # blocked twice in a row: give that waypoint up
                    tr.ptr += 1
                    tr.stuck = 0
            labels = snap.components(a.radius)
            home = labels[a.cell[1], a.cell[0]]
            while tr.ptr < len(tr.route):   # skip the waypoints swept, blocked or out of reach
                x, y = tr.route[tr.ptr]
                if labels[y, x] == home:
                    if sat is None:
                        sat = summed_area(uncovered)
                    rr = tr.radius
                    x0, x1 = max(x - rr, 0), min(x + rr + 1, w)
                    y0, y1 = max(y - rr, 0), min(y + rr + 1, h)
                    if rect_count(sat, x0, x1, y0, y1) > 0:
                        break
                tr.ptr += 1
            ahead = tr.route[tr.ptr:tr.ptr + 8]
            followed = a.cell in (tr.on_route, tr.advised, tr.last_cell)
            tr.last_cell = a.cell
            if ahead and not followed and min(
                    chebyshev(c, a.cell) for c in ahead) > self.off_route_factor * a.radius \
                    and not _closer(snap, a, wp, before):
                self.last_replan_reason = f"UAV {a.id} is off its route"
                return False
        return True

    def _prepare(self, snap: Snapshot) -> _StepContext:
        """Check (or make) the plan for this snapshot; once per snapshot."""
        if self._ctx is not None and self._ctx.snap is snap:
            return self._ctx
        uncovered = ~snap.obstacles & ~snap.covered
        st = self._state
        valid = self._valid(st, snap)
        if not valid or not self._advance(st, snap, uncovered):
            # off its route (valid, not advanced): the kind in use, unless the kinds fly again
            keep = (st.kind if valid and self.plan_kind == "flown" and not self.refly_off_route
                    else None)
            st = _State(self._key(snap), self._new_plan(snap, uncovered, keep), snap.step,
                        snap.covered.copy(), snap.plan_epoch, self.last_plan_kind)
            self._advance(st, snap, uncovered)
        st.step, st.covered = snap.step, snap.covered.copy()
        self._state = st
        self._ctx = ctx = _StepContext(snap, uncovered)
        for tr in st.tracks.values():
            if tr.area is not None:
                tr.area = tr.area & uncovered     # a new array: forks share the old one
        done = [i for i, tr in st.tracks.items()
                if tr.target is None and (tr.area is None or not tr.area.any())]
        if done:
            # a done UAV has neither route nor area left, so every done UAV helps where the
            # others' routes and areas do not reach: one table of all of them serves each
            swept = swept_by_routes(st.tracks.values(), uncovered.shape)
            for tr in st.tracks.values():
                if tr.area is not None:
                    swept |= tr.area
            for i in done:
                ctx.help_target[i] = self._help_target(uncovered, swept)
        return ctx

    @staticmethod
    def _help_target(uncovered: np.ndarray, swept: np.ndarray) -> np.ndarray:
        """Uncovered cells that no other UAV's remaining route sweeps (``swept``: cells in a
        footprint of the next 400 waypoints of another UAV's route); all uncovered cells if
        the routes sweep them all."""
        target = uncovered & ~swept
        return target if target.any() else uncovered

    # ------------------------------------------------------------------- scoring
    @staticmethod
    def _radius(snap: Snapshot, uav_id: int) -> int:
        r = snap.agent(uav_id).radius
        if r < 1:
            raise ValueError(f"UAV {uav_id} has radius {r}; the expert needs a radius >= 1 cell")
        return r

    def _cost(self, ctx: _StepContext, uav_id: int, cells: list[Cell], r: int) -> np.ndarray:
        """``J`` [steps] of the candidates ``cells`` of UAV ``uav_id`` (module docstring), over
        the move graph: around walls, never through them."""
        snap = ctx.snap
        track = self._state.tracks[uav_id]
        if track.target is not None:
            d = snap.steps_to(r, track.target).at(cells)
            if (d >= 0).all():
                return d.astype(float)
        if track.area is not None and track.area.any():
            d = cover_field(snap.free, track.area, r, snap.move_graph(r)).at(cells)
            if (d >= 0).all():
                return d.astype(float)
        goal = ctx.help_target.get(uav_id)
        if goal is None or not goal.any():
            goal = ctx.uncovered
            if not goal.any():
                return np.zeros(len(cells))
        d = cover_field(snap.free, goal, r, snap.move_graph(r)).at(cells)
        if (d == UNREACHABLE).any() and goal is not ctx.uncovered:
            d = snap.cover_steps(r).at(cells)    # nothing of its own to help with within reach
        return np.where(d < 0, 0, d).astype(float)

    _greedy = GreedyPlanner()       # the moves of a ``greedy`` plan (stateless)

    def _greedy_plan(self, snap: Snapshot) -> bool:
        """The plan for ``snap`` (checked or made) is the greedy planner's."""
        self._prepare(snap)
        return self._state.kind == "greedy"

    def prepare(self, snap: Snapshot, uav_id: int) -> None:
        """The plan checked, advanced or made for ``snap`` (claims do not change it)."""
        self._prepare(snap)

    def plan_costs(self, snap: Snapshot, uav_id: int) -> np.ndarray:
        """``J`` [steps] of each of ``snap.actions(uav_id)`` against the plan (checked or made
        for ``snap`` first); the earlier UAVs' claims do not change it. The greedy kind has
        no routes: as for ``nearest``, the steps to the nearest uncovered cell (greedy's own
        tie-break), so a student that reads the plan sees where greedy goes."""
        cells = snap.actions(uav_id)
        if not cells:
            return np.zeros(0)
        ctx = self._prepare(snap)
        return self._cost(ctx, uav_id, cells, self._radius(snap, uav_id))

    def _value_parts(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell],
                     cells: list[Cell]):
        """``(gains, cost, values)`` of ``cells`` (module docstring)."""
        ctx = self._prepare(snap)
        r = self._radius(snap, uav_id)
        rate = float(step_rate(r))
        # the footprints of the candidates lie within 2r of the UAV: count in that window
        ex, ey = snap.agent(uav_id).cell
        x0, y0 = max(ex - 2 * r, 0), max(ey - 2 * r, 0)
        x1, y1 = min(ex + 2 * r + 1, snap.width), min(ey + 2 * r + 1, snap.height)
        new = ctx.uncovered[y0:y1, x0:x1].copy()
        for j, c in claimed.items():
            other = snap.by_id.get(j)
            # a claimed footprint more than 2r + its radius away misses the window
            if other is not None and max(abs(c[0] - ex), abs(c[1] - ey)) <= 2 * r + other.radius:
                rows, cols = footprint_slices(tuple(c), other.radius, snap.width, snap.height)
                new[max(rows.start - y0, 0):max(rows.stop - y0, 0),
                    max(cols.start - x0, 0):max(cols.stop - x0, 0)] = False
        xs = np.fromiter((c[0] - x0 for c in cells), dtype=np.int64, count=len(cells))
        ys = np.fromiter((c[1] - y0 for c in cells), dtype=np.int64, count=len(cells))
        gains = box_counts(summed_area(new), xs, ys, r).astype(float)
        cost = self._cost(ctx, uav_id, cells, r)
        return gains, cost, gains - rate * cost

    def _values(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell], cells: list[Cell]):
        """``(gains, cost, values, blocked, free_k)`` of ``cells`` (module docstring); the
        best free one is remembered as the UAV's advised cell."""
        gains, cost, values = self._value_parts(snap, uav_id, claimed, cells)
        blocked = blocked_cells(snap, uav_id, claimed)
        free_k = [k for k, c in enumerate(cells) if c not in blocked]
        if self.track_advice:     # the first of the best free values (numpy: first maximum)
            self._state.tracks[uav_id].advised = (
                cells[free_k[int(np.argmax(values[free_k]))]] if free_k
                else snap.agent(uav_id).cell)
        return gains, cost, values, blocked, free_k

    def decide(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> Cell:
        """The cell ``decide_one`` would pick from ``score`` (the first best free candidate;
        staying when all are blocked), with the same bookkeeping, without the values and
        reasons (the rollout teacher flies the expert ahead with it): the candidates are
        tested for blocking best first, only as far as the first free one."""
        cells = snap.actions(uav_id)
        if not cells:
            return snap.agent(uav_id).cell
        if self._greedy_plan(snap):
            return decide_one(self._greedy, snap, uav_id, claimed).cell
        values = self._value_parts(snap, uav_id, claimed, cells)[2]
        k = first_unblocked(snap, uav_id, claimed, cells, np.argsort(-values, kind="stable").tolist())
        cell = snap.agent(uav_id).cell if k is None else cells[k]
        if self.track_advice:
            self._state.tracks[uav_id].advised = cell
        return cell

    def score(self, snap: Snapshot, uav_id: int, claimed: dict[int, Cell]) -> ActionValues:
        cells = snap.actions(uav_id)
        if not cells:
            return ActionValues(uav_id, (), (), (), self.name)
        if self._greedy_plan(snap):
            g = self._greedy.score(snap, uav_id, claimed)
            return ActionValues(uav_id, g.cells, g.scores,
                                tuple(f"greedy flight (fastest of {', '.join(FLOWN_KINDS)}): {r}"
                                      for r in g.reasons), self.name)
        gains, cost, values, blocked, free_k = self._values(snap, uav_id, claimed, cells)
        rate = float(step_rate(self._radius(snap, uav_id)))
        track = self._state.tracks[uav_id]
        target = track.target
        why_plan = (f"waypoint {track.ptr + 1}/{len(track.route)} of its lane sweep"
                    if target is not None else
                    "covering its region" if track.area is not None and track.area.any()
                    else "route done: helping")
        best = values[free_k].max() if free_k else values.max()
        q = 100.0 * np.exp(-np.maximum(0.0, best - values) / rate)  # the best free move: 100
        holder = {c: j for j, c in claimed.items()}
        holder.update({a.cell: a.id for a in snap.agents if a.id != uav_id and a.id not in claimed})
        scores, reasons = [], []
        for k, c in enumerate(cells):
            g = int(gains[k])
            if c in blocked:
                scores.append(0.0)
                j = holder.get(c)
                reasons.append(f"blocked: UAV {j} {'claimed it' if j in claimed else 'is here'}")
                continue
            scores.append(float(q[k]))
            if target is not None and cost[k] == 0:
                reasons.append(f"{why_plan}; +{g} new cells")
            elif target is not None:
                reasons.append(f"+{g} new cells; {int(cost[k])} step(s) to the next waypoint")
            else:
                reasons.append(f"{why_plan}; +{g} new cells; {int(cost[k])} step(s) to uncovered cells")
        return ActionValues(uav_id, tuple(cells), tuple(scores), tuple(reasons), self.name)
