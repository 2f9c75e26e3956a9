"""Arrival that fits the vehicle, and the watch on a vehicle that cannot hold its cell. No ROS.

* ``RadiusRead``: at connect (once the failsafe check passed) the bridge reads the vehicle's own
  waypoint acceptance radius, ArduPilot ``WPNAV_RADIUS`` [cm] or PX4 ``NAV_ACC_RAD`` [m], with
  ``PARAM_REQUEST_READ``; ``accepted(cell_size_m)`` is what the bridge takes as its arrival
  tolerance: the radius, at most half a cell (a vehicle that far from the centre is still in
  its cell), with a line saying so when it was clipped. No answer after the retries: the
  configured ``arrival_tolerance_m`` stays.
* ``ArrivalWindow``: arrival is decided on the reports of the last ``window_s`` seconds (at
  least ``min_reports`` of them), not on one: their mean position within the tolerance of the
  cell's centre horizontally and of the altitude vertically. A vehicle held near its cell
  with a noisy fix arrives; one sample of noise that lands inside does not make a drifting
  vehicle arrive.
* ``HoldWatch``: a vehicle that cannot hold its target (wind stronger than it can fly) is seen
  by its distance from the target growing: farther than ``limit_m`` and, over the last
  ``window_s`` seconds, farther by ``min_gain_m`` (0.5 m/s x the window) all through (it is
  carried away, not on its way there). The first ``window_s`` after a new target are not watched: a vehicle still
  braking from its last move moves away from the new target for a moment.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Callable, Optional

from . import mav_params as mp

RADIUS_PARAM = {"ardupilot": ("WPNAV_RADIUS", 0.01), "px4": ("NAV_ACC_RAD", 1.0)}  # name, to m


class RadiusRead:
    """Read the autopilot's acceptance radius (sans-IO: ``start``, ``on_message``, ``poll``)."""

    def __init__(self, send: Callable, encoder, target: tuple[int, int], autopilot: str,
                 timeout_s: float = 1.0, retries: int = 3):
        self.send, self.encoder, self.target = send, encoder, target
        self.name, self.scale = RADIUS_PARAM[autopilot]
        self.bytewise = mp.bytewise(autopilot)
        self.timeout_s, self.retries = timeout_s, retries
        self.attempts, self.deadline = 0, 0.0
        self.radius_m: Optional[float] = None
        self.finished = False

    def start(self, now: float) -> None:
        self._ask(now)

    def _ask(self, now: float) -> None:
        self.send(self.encoder.param_request_read_encode(*self.target, self.name.encode(), -1))
        self.attempts += 1
        self.deadline = now + self.timeout_s

    def on_message(self, msg, now: float) -> bool:
        if self.finished or mp.name_of(msg) != self.name:
            return False
        value = float(mp.decode(msg.param_value, int(msg.param_type), self.bytewise))
        self.radius_m = value * self.scale if math.isfinite(value) and value > 0 else None
        self.finished = True
        return True

    def poll(self, now: float) -> None:
        if self.finished or now < self.deadline:
            return
        if self.attempts > self.retries:
            self.finished = True
            return
        self._ask(now)

    def accepted(self, cell_size_m: float, fallback_m: float) -> tuple[float, str]:
        """(tolerance [m], one line saying where it came from)."""
        if self.radius_m is None:
            return fallback_m, (f"{self.name} not answered: arrival tolerance stays "
                                f"arrival_tolerance_m = {fallback_m:g} m")
        half = 0.5 * cell_size_m
        if self.radius_m > half:
            return half, (f"{self.name} = {self.radius_m:g} m is more than half a cell: "
                          f"arrival tolerance clipped to {half:g} m (cell {cell_size_m:g} m)")
        return self.radius_m, f"arrival tolerance {self.radius_m:g} m from {self.name}"


class ArrivalWindow:
    """Reports (t, x, y, alt): a position in any plane frame, altitude [m]; ``arrived``."""

    def __init__(self, window_s: float = 1.0, min_reports: int = 3):
        self.window_s, self.min_reports = float(window_s), int(min_reports)
        self.reports: deque = deque()

    def add(self, t: float, x: float, y: float, alt: float) -> None:
        self.reports.append((float(t), float(x), float(y), float(alt)))
        while self.reports and self.reports[0][0] < t - self.window_s:
            self.reports.popleft()

    def mean(self) -> Optional[tuple[float, float, float]]:
        if len(self.reports) < self.min_reports:
            return None
        n = len(self.reports)
        return tuple(sum(r[i] for r in self.reports) / n for i in (1, 2, 3))

    def arrived(self, distance_m: Callable[[tuple], float], altitude_m: float,
                tol_m: float) -> bool:
        """Whether the window's mean lies within ``tol_m`` of the goal (``distance_m`` of the
        mean (x, y) [m]) and of ``altitude_m``."""
        m = self.mean()
        if m is None:
            return False
        return distance_m(m[:2]) <= tol_m and abs(m[2] - altitude_m) <= tol_m


class HoldWatch:
    """Distance [m] from the target over time; ``carried_away()`` once it cannot hold."""

    def __init__(self, limit_m: float, window_s: float = 3.0, min_gain_m: Optional[float] = None):
        self.limit_m, self.window_s = limit_m, window_s
        self.min_gain_m = 0.5 * window_s if min_gain_m is None else min_gain_m   # 0.5 m/s
        self.dist: deque = deque()
        self.since: Optional[float] = None    # [s] when the target was set (None: at once)

    def reset(self, t: Optional[float] = None) -> None:
        """A new target at ``t`` [s]: watched from ``t + window_s`` on."""
        self.dist.clear()
        self.since = t

    def add(self, t: float, dist_m: float) -> None:
        if self.since is not None and t < self.since + self.window_s:
            return
        self.dist.append((float(t), float(dist_m)))
        while len(self.dist) > 1 and self.dist[1][0] <= t - self.window_s:
            self.dist.popleft()

    def watching(self, t: float) -> bool:
        """Whether ``t`` [s] is past the first ``window_s`` after the target was set."""
        return self.since is None or t >= self.since + self.window_s

    def carried_away(self) -> bool:
        if len(self.dist) < 3:
            return False
        (t0, d0), (t1, d1) = self.dist[0], self.dist[-1]
        if t1 - t0 < 0.9 * self.window_s or d1 <= self.limit_m:
            return False
        # growing all through the window (not a vehicle flying a long way back to its cell)
        return d1 - d0 >= self.min_gain_m and min(d for _, d in self.dist) >= d0 - 0.1
