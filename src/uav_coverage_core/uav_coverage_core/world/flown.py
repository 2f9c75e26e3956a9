"""The world following the vehicles that fly it, ROS-free: coverage credited only from cells a
vehicle reached, and each UAV's cell corrected to where its vehicle is.

With MAVLink bridges, ``/swarm/state`` t commands every UAV's cell of step t; the vehicles fly
there while the round of step t is decided, and the round closes once they arrived (or the
arrival timeout ran out). ``Follower`` owns what the world then does (the simulator node only
feeds it the bridges' ``vehicle_state`` reports and arrival steps):

* nothing is credited when a cell is commanded; at the close of step t every UAV whose vehicle
  reached its cell (the bridge's ``arrived_step >= t``) gets its footprint credited there, and
  C(t) is recomputed. Step 0's start cells too: none is credited before a vehicle is there;
* a UAV whose vehicle did not reach its cell but is on its way (within ``ON_COURSE`` cells of
  the straight segment from the last cell it reached to the commanded one: a slow vehicle; or
  with no report, a lost link) is not credited and its cell of step t goes back to the last
  cell it reached (*lagging*; if another UAV stands there now, it keeps the commanded cell,
  still uncredited);
* a UAV whose vehicle is off its cell and off that course (wind, a pilot taking over) has
  *drifted*: its cell becomes the cell its vehicle is in (the nearest cell centre) if that
  cell is in the grid, free of obstacles and of other UAVs. It is credited for the commanded
  cell only if its vehicle reached it before it left.

The moves of the round are then applied from the corrected cells by ``World.apply`` (so they
are checked from where the UAVs really are; one that no longer fits stays) and the footprints
the world marks on the commanded cells are taken back (``after_step``). Positions are grid
points [cells] (integer values are cell centres, as the bridges publish them); times [s] are
the caller's clock; the flight figures go to ``summary.json`` (``figures``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Optional

import numpy as np

from .grid import Cell, footprint_slices, in_grid
from .world import World

TRACK_STEP = 0.2      # [cells] a track keeps a report once the vehicle moved this far
ON_COURSE = 0.75      # [cells] a late vehicle this close to its course is on its way


def course_distance(point, a: Cell, b: Cell) -> float:
    """Distance [cells] of grid point ``point`` from the segment a-b (cell centres)."""
    ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
    dx, dy = bx - ax, by - ay
    n = dx * dx + dy * dy
    k = 0.0 if n == 0 else min(1.0, max(0.0, ((point[0] - ax) * dx + (point[1] - ay) * dy) / n))
    return math.hypot(point[0] - ax - k * dx, point[1] - ay - k * dy)


def vehicle_cell(fx: float, fy: float) -> Cell:
    """The cell whose centre is nearest to grid point (fx, fy) [cells]."""
    return (int(math.floor(fx + 0.5)), int(math.floor(fy + 0.5)))


@dataclass
class StepFlown:
    """What the vehicles did in step ``step``: UAVs credited (reached), lagging {uav: the cell it
    is kept at}, drifted {uav: (the cell it reached, the cell its vehicle is in, followed)}."""

    step: int
    reached: list[int] = field(default_factory=list)
    lagging: dict[int, Cell] = field(default_factory=dict)
    drifted: dict[int, tuple[Cell, Cell, bool]] = field(default_factory=dict)


class Follower:
    """The vehicles' side of one mission; ``world`` has its start credit taken back at once."""

    def __init__(self, world: World, cell_size_m: float):
        self.cell_size_m = float(cell_size_m)
        self.shape = world.covered.shape
        self.mask = np.zeros(self.shape, dtype=bool)       # every cell ever credited
        self.marked: dict[int, np.ndarray] = {}            # per UAV: the cells it was credited
        self.positions: dict[int, tuple[float, float, float]] = {}   # uav -> (t, fx, fy)
        self.visited: dict[int, set[Cell]] = {}            # cells each vehicle was reported in
        self.tracks: dict[int, list[list[float]]] = {}     # uav -> [[t, fx, fy], ...]
        self.armed: dict[int, list[list]] = {}             # uav -> [[t, armed], ...] its changes
        self.last_reached: dict[int, Cell] = {}
        self.arrived_t: dict[int, float] = {}              # uav -> when its arrival came [s]
        self.max_error_m = 0.0
        self.t_start: Optional[float] = None
        self.t_last: Optional[float] = None
        self.rounds_waited = 0
        self.wait_s = 0.0
        self.timeouts = 0                                  # rounds closed by the timeout
        self.lag_events: list[dict] = []
        self.drift_events: list[dict] = []
        self.credited_without_visit = 0
        self.after_step(world)

    # ------------------------------------------------------------------ input
    def on_position(self, uav_id: int, fx: float, fy: float, t: float) -> None:
        """A position report of UAV ``uav_id``'s vehicle: grid point (fx, fy) [cells] at t [s]."""
        uid = int(uav_id)
        self.positions[uid] = (float(t), float(fx), float(fy))
        self.visited.setdefault(uid, set()).add(vehicle_cell(fx, fy))
        track = self.tracks.setdefault(uid, [])
        if not track or math.hypot(fx - track[-1][1], fy - track[-1][2]) >= TRACK_STEP:
            start = self.t_start if self.t_start is not None else t
            track.append([round(float(t) - start, 3), round(float(fx), 3), round(float(fy), 3)])

    def on_armed(self, uav_id: int, armed: bool, t: float) -> None:
        """UAV ``uav_id``'s vehicle is armed (or not) as of t [s]; a change is kept, at the
        tracks' time (0 before the first state)."""
        log = self.armed.setdefault(int(uav_id), [])
        if not log or log[-1][1] != bool(armed):
            start = self.t_start if self.t_start is not None else t
            log.append([round(max(float(t) - start, 0.0), 3), bool(armed)])

    def on_arrived(self, uav_id: int, step: int, t: float) -> None:
        """UAV ``uav_id``'s bridge says its vehicle reached its cell of ``step`` (at t [s]): a
        position report older than this may predate the arrival (it says nothing of a drift)."""
        self.arrived_t[int(uav_id)] = float(t)

    def started(self, t: float) -> None:
        """The first state went out at t [s] (the flight time counts from here)."""
        if self.t_start is None:
            self.t_start = float(t)

    def waited(self, seconds: float, timed_out: bool) -> None:
        """A round waited ``seconds`` for vehicles after its intents were in."""
        self.rounds_waited += 1
        self.wait_s += max(float(seconds), 0.0)
        self.timeouts += int(bool(timed_out))

    # ----------------------------------------------------------- the step
    def close_step(self, world: World, arrived: dict[int, int], lost: Iterable[int] = (),
                   t: Optional[float] = None) -> StepFlown:
        """The round of ``world.step`` closed: credit the UAVs whose vehicle reached its cell
        (``arrived``: uav -> the bridge's latest arrived step; ``lost``: links lost), correct
        the cells of the others. Call before ``World.apply``."""
        step, lost = world.step, set(lost)
        out = StepFlown(step)
        order = world.decision_order()
        commanded = {u: world.uavs[u].cell for u in order}
        taken = set(commanded.values())
        if t is not None:
            self.t_last = float(t)
        for u in order:
            c = commanded[u]
            pos = self.positions.get(u)
            if pos is not None:
                err = self.cell_size_m * math.hypot(pos[1] - c[0], pos[2] - c[1])
                self.max_error_m = max(self.max_error_m, err)
            v = vehicle_cell(pos[1], pos[2]) if pos is not None else c
            p = self.last_reached.get(u, c)
            reached = arrived.get(u, -1) >= step and u not in lost
            if reached:
                self._credit(world, u, c)
                self.last_reached[u] = c
                out.reached.append(u)
                if v == c or pos is None or pos[0] < self.arrived_t.get(u, float("-inf")):
                    continue        # on its cell, or no report since it arrived there
            taken.discard(c)
            if reached or (pos is not None and u not in lost
                           and course_distance(pos[1:], p, c) > ON_COURSE):
                follow = v != c and self._free(world, v, taken)
                cell = v if follow else c if reached or not self._free(world, p, taken) else p
                out.drifted[u] = (c, v, follow)
                self.drift_events.append({"step": step, "uav": u, "cell": list(c),
                                          "vehicle_cell": list(v), "followed": follow,
                                          "credited": reached})
            else:
                cell = p if p == c or self._free(world, p, taken) else c
                out.lagging[u] = cell
                self.lag_events.append({"step": step, "uav": u, "commanded": list(c),
                                        "kept": list(cell)})
            taken.add(cell)
            self._move(world, u, cell)
        self._refresh(world)
        return out

    def apply(self, world: World, moves: dict[int, Cell]):
        """``World.apply(moves)`` with nothing credited on the commanded cells."""
        result = world.apply(moves)
        self.after_step(world)
        return result

    def after_step(self, world: World) -> None:
        """Take back what the world marked on cells no vehicle reached (after ``apply``, a
        join, a failure); C(t) of the current step follows."""
        world.covered &= self.mask
        for uid, u in world.uavs.items():
            mine = self.marked.get(uid)
            if mine is None:
                u.marked[:] = False
            else:
                u.marked &= mine
        self._refresh(world)

    # ---------------------------------------------------------------- figures
    def credited_unreached(self, world: World) -> int:
        """Cells ever credited that lie in no footprint around a cell a vehicle was reported
        in (the check of the credit by the vehicles' own reports): must be 0."""
        reach = np.zeros(self.shape, dtype=bool)
        h, w = self.shape
        for uid, cells in self.visited.items():
            u = world.uavs.get(uid)
            if u is None:
                continue
            for c in cells:
                if in_grid(c, w, h):
                    reach[footprint_slices(c, u.radius, w, h)] = True
        return int(np.count_nonzero(self.mask & ~reach))

    def figures(self, world: World) -> dict:
        """The flight's figures (summary.json's ``flight``): flight time [s] (first state to
        the last round's close), the largest position error [m] (a vehicle's reported position
        at a round's close from the centre of its commanded cell), rounds that waited for
        vehicles and their wait [s], arrival timeouts, lagging and drift events, cells credited
        that no vehicle reached, the vehicles' tracks and the changes of their armed flags."""
        flight = (self.t_last - self.t_start) if None not in (self.t_start, self.t_last) else 0.0
        return {"flight_time_s": round(flight, 3), "max_position_error_m": round(self.max_error_m, 3),
                "rounds_waited": self.rounds_waited, "wait_s": round(self.wait_s, 3),
                "arrival_timeouts": self.timeouts, "lagging": len(self.lag_events),
                "drifts": len(self.drift_events),
                "credited_unreached": self.credited_unreached(world),
                "credited_without_visit": self.credited_without_visit,
                "cell_size_m": self.cell_size_m, "lag_events": self.lag_events[-200:],
                "drift_events": self.drift_events[-200:],
                "tracks": {str(u): tr for u, tr in sorted(self.tracks.items())},
                "armed": {str(u): log for u, log in sorted(self.armed.items())}}

    # ---------------------------------------------------------------- helpers
    def _credit(self, world: World, uid: int, cell: Cell) -> None:
        u = world.uavs[uid]
        h, w = self.shape
        sl = footprint_slices(cell, u.radius, w, h)
        free = ~world.obstacles[sl]
        if cell not in self.visited.get(uid, ()):
            self.credited_without_visit += 1
        mine = self.marked.setdefault(uid, np.zeros(self.shape, dtype=bool))
        for grid in (self.mask, mine, world.covered, u.marked):
            view = grid[sl]
            view |= free

    @staticmethod
    def _free(world: World, cell: Cell, taken: set) -> bool:
        return (in_grid(cell, world.width, world.height) and not world.obstacles[cell[1], cell[0]]
                and cell not in taken)

    @staticmethod
    def _move(world: World, uid: int, cell: Cell) -> None:
        u = world.uavs[uid]
        if u.cell != cell:
            u.cell = cell
            u.path[-1] = cell

    @staticmethod
    def _refresh(world: World) -> None:
        if len(world.coverage_history) == world.step + 1:
            world.coverage_history[-1] = world.coverage()


def closest_approach(tracks: dict, cell_size_m: float, rate_hz: float = 10.0) -> float:
    """The least horizontal distance [m] between two vehicles at one time, from their tracks
    ({uav: [[t_s, x, y], ...]}, grid points [cells]; linear in time between the points, each
    track held at its ends), sampled at ``rate_hz`` over the common span. inf: fewer than two
    tracks."""
    series = [np.asarray(tr, dtype=float).reshape(-1, 3) for tr in tracks.values() if len(tr)]
    if len(series) < 2:
        return math.inf
    t0, t1 = max(s[0, 0] for s in series), max(s[-1, 0] for s in series)
    ts = np.arange(t0, max(t1, t0) + 1e-9, 1.0 / rate_hz)
    pos = [np.stack([np.interp(ts, s[:, 0], s[:, 1]), np.interp(ts, s[:, 0], s[:, 2])], axis=1)
           for s in series]
    best = math.inf
    for i in range(len(pos)):
        for j in range(i + 1, len(pos)):
            best = min(best, float(np.min(np.linalg.norm(pos[i] - pos[j], axis=1))))
    return best * float(cell_size_m)
