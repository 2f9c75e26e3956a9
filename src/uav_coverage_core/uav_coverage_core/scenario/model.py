"""The scenario data model: what a mission file describes, as frozen dataclasses.

Cells are ``(x, y)`` tuples of ints, ``0 <= x < width``, ``0 <= y < height``.
Loading and validation live in ``scenario.loader``; random scenarios in ``scenario.generator``.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional

ORDER_CHOICES = ("id", "waves")   # decision_order (world.order)
DEFAULT_MIN_SEPARATION = 1.0      # [cells] min_separation (world.separation)
MAX_MIN_SEPARATION = 3.0          # [cells] its largest value: the decision waves' reach

Cell = tuple[int, int]

ON_FAILURE_CHOICES = ("lose_coverage", "keep_coverage")


@dataclass(frozen=True)
class UavSpec:
    """One UAV: its id, Chebyshev coverage radius [cells] and start cell (None: drawn from the seed)."""

    id: int
    radius: int
    start: Optional[Cell] = None


@dataclass(frozen=True)
class DynamicObstacles:
    """Seeded dynamic obstacles.

    count:       moving obstacles placed at reset on random free cells.
    move_prob:   probability [0, 1] per step that a moving obstacle moves to a random free
                 8-neighbour (never onto a UAV, another obstacle or outside the grid).
    appear_rate: probability [0, 1] per step, per free cell without a UAV, that the cell turns
                 into a transient obstacle.
    lifetime:    steps a transient obstacle lasts before it vanishes.
    """

    count: int = 0
    move_prob: float = 0.0
    appear_rate: float = 0.0
    lifetime: int = 10

    @property
    def active(self) -> bool:
        return self.count > 0 or self.appear_rate > 0.0


@dataclass(frozen=True)
class Event:
    """Something that happens at the start of step ``step``: a UAV fails, or one joins."""

    step: int
    fail: Optional[int] = None
    join: Optional[UavSpec] = None


@dataclass(frozen=True)
class GroundFrame:
    """Where the grid lies on the ground, for the MAVLink bridges (their ``cell_size_m``,
    ``origin_lat``, ``origin_lon``, ``heading_deg`` parameters, ``uav_coverage_core.geo``):
    a cell's edge [m], cell (0, 0)'s centre [deg, WGS-84] and the bearing of the grid's x
    axis [deg from north, clockwise]. A GeoJSON survey area gives all four, a ROS map its
    cell size; None: the bridge's own value."""

    cell_size_m: Optional[float] = None
    origin_lat: Optional[float] = None
    origin_lon: Optional[float] = None
    heading_deg: Optional[float] = None

    def params(self) -> dict:
        """The bridge parameters this frame sets (the ones not None)."""
        return {k: float(v) for k, v in self.__dict__.items() if v is not None}


@dataclass(frozen=True)
class Scenario:
    """A whole mission: grid, obstacles, UAVs, events and the stopping rule."""

    name: str
    seed: int
    width: int
    height: int
    uavs: tuple[UavSpec, ...]
    threshold: float = 0.99
    max_steps: int = 300
    on_failure: str = "lose_coverage"
    static_obstacles: tuple[Cell, ...] = ()
    dynamic: DynamicObstacles = field(default_factory=DynamicObstacles)
    events: tuple[Event, ...] = ()
    min_separation: float = DEFAULT_MIN_SEPARATION   # [cells] closest two UAVs may pass in the air (world.separation)
    decision_order: str = "id"       # who decides first each step: "id" | "waves" (world.order)
    ground: Optional[GroundFrame] = None   # the grid on the ground (a map file's), for the bridges

    def with_overrides(self, seed: Optional[int] = None, max_steps: Optional[int] = None,
                       decision_order: Optional[str] = None,
                       min_separation: Optional[float] = None) -> "Scenario":
        """This scenario with the run's overrides (None: keep the scenario's), as the simulator
        node's parameters, a launch file's arguments and ``uav-coverage run`` give them: the
        one place that decides what an override changes. ValueError names a bad value."""
        changes: dict = {}
        if seed is not None:
            changes["seed"] = int(seed)
        if max_steps is not None:
            if int(max_steps) < 1:
                raise ValueError(f"max_steps must be at least 1, got {max_steps}")
            changes["max_steps"] = int(max_steps)
        if decision_order is not None:
            if decision_order not in ORDER_CHOICES:
                raise ValueError(f"decision_order must be one of {', '.join(ORDER_CHOICES)}, "
                                 f"got {decision_order!r}")
            changes["decision_order"] = decision_order
        if min_separation is not None:
            changes["min_separation"] = float(min_separation)
        return replace(self, **changes) if changes else self

    def to_dict(self) -> dict:
        """The scenario as the YAML mapping that ``scenario.loader`` reads back."""
        def uav(u: UavSpec) -> dict:
            d = {"id": u.id, "radius": u.radius}
            if u.start is not None:
                d["start"] = list(u.start)
            return d

        events = []
        for e in self.events:
            if e.fail is not None:
                events.append({"step": e.step, "fail": e.fail})
            if e.join is not None:
                events.append({"step": e.step, "join": uav(e.join)})
        return {
            "name": self.name,
            "seed": self.seed,
            "grid": {"width": self.width, "height": self.height},
            "threshold": self.threshold,
            "max_steps": self.max_steps,
            "on_failure": self.on_failure,
            "obstacles": {
                "static": [list(c) for c in self.static_obstacles],
                "dynamic": {
                    "count": self.dynamic.count,
                    "move_prob": self.dynamic.move_prob,
                    "appear_rate": self.dynamic.appear_rate,
                    "lifetime": self.dynamic.lifetime,
                },
            },
            "uavs": [uav(u) for u in self.uavs],
            "events": events,
            "min_separation": self.min_separation,
            **({} if self.decision_order == "id" else {"decision_order": self.decision_order}),
            **({} if self.ground is None else {"ground": self.ground.params()}),
        }
