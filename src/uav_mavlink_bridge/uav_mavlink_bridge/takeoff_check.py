"""The wind check of a take-off (issue 24). No ROS here.

A vehicle that takes off into a wind it cannot hold at the mission altitude is carried off in
its first seconds up there: its velocity integrator starts at zero on the ground, and by the
time the watch (``flow._watch_hold``) has seen enough of the wind, it is descending through
the strongest of it. So the bridge takes off in two stages: up to ``takeoff_check_alt_m``
(3 m, where the wind is some 80 % of the wind at 10 m), a hover over the take-off cell while
the vehicle's wind reports (ArduPilot ``WIND``, PX4 ``WIND_COV``, 1 Hz) come in, and only
then the climb to ``altitude_m``.

The reports heard in the hover are averaged (as vectors) and carried up to ``altitude_m`` by
a logarithmic wind profile, u(z) proportional to ln(z / z0), with ``ROUGHNESS_M`` z0 = 0.03 m
(open flat terrain, the WMO's class for an airfield; the project's vehicle model uses the
same profile). It climbs once the wind up there is clearly below ``wind_limit_mps``; clearly
above, it stays low and lands (the UAV leaves the mission as one that cannot hold); close to
the limit the hover goes on, up to ``CHECK_REPORTS`` reports. A calm day costs
``EARLY_REPORTS`` seconds of hover, a wind near the limit twenty.

Measured on the project's vehicle model (an edge cell, the wind toward the near fence, 20 %
gusts, 2 m GNSS noise, 96 seeds each, lock-step): at 12 m/s the check kept 72 of 96 vehicles
low (the watch landed the others); 3 reported tracks went past the fence (at most 6.0 m) and
2 true positions (at most 3.2 m), against 32 and 28 (10.6 m, 11.3 m) without the check. At
8 m/s it kept none low. The hover stays within the simulator's default arrival timeout (30 s)."""
from __future__ import annotations

import math
from typing import Optional

ROUGHNESS_M = 0.03       # [m] z0 of the log profile (open flat terrain)
EARLY_REPORTS = 3        # reports enough when the wind up there is below half the limit
CLEAR_REPORTS = 8        # ... enough when it is CLEAR_MARGIN_MPS below or above the limit
CLEAR_MARGIN_MPS = 2.5   # [m/s]
CHECK_REPORTS = 20       # ... always enough: climb when FINAL_MARGIN_MPS below the limit
FINAL_MARGIN_MPS = 0.5   # [m/s]
CHECK_MAX_S = 25.0       # [s] hover no longer than this (no reports at all: climb, said in the log)
REACHED = 0.9            # [-] of takeoff_check_alt_m: the hover has begun


def profile_factor(from_m: float, to_m: float, roughness_m: float = ROUGHNESS_M) -> float:
    """The wind at ``to_m`` over the wind at ``from_m`` [m above the ground] (log profile)."""
    lo = max(from_m, 2.0 * roughness_m)
    return math.log(max(to_m, lo) / roughness_m) / math.log(lo / roughness_m)


class TakeoffWindCheck:
    """Feed it the vehicle's reports (``position``, ``wind``); ``verdict(now)`` says None (not
    decided yet), "climb" or "stay"; ``line`` says why, with the figures."""

    def __init__(self, check_alt_m: float, altitude_m: float, limit_mps: float):
        self.check_alt_m, self.altitude_m, self.limit = check_alt_m, altitude_m, limit_mps
        self.started: Optional[float] = None   # [s] when the vehicle reached the hover
        self.alt_m = 0.0                       # [m] its latest altitude
        self.reports: list[tuple[float, float, float]] = []   # (north, east [m/s], alt [m])
        self.line = ""

    def position(self, alt_m: float, now: float) -> None:
        self.alt_m = alt_m
        if self.started is None and alt_m >= REACHED * self.check_alt_m:
            self.started = now

    def wind(self, north: float, east: float) -> None:
        if self.started is not None:
            self.reports.append((north, east, self.alt_m))

    def predicted(self) -> tuple[float, float, float]:
        """(the reports' mean speed [m/s], their mean altitude [m], that speed carried up to
        ``altitude_m`` [m/s])."""
        n = len(self.reports)
        north = sum(r[0] for r in self.reports) / n
        east = sum(r[1] for r in self.reports) / n
        alt = sum(r[2] for r in self.reports) / n
        speed = math.hypot(north, east)
        return speed, alt, speed * profile_factor(alt, self.altitude_m)

    def verdict(self, now: float) -> Optional[str]:
        if self.started is None:
            return None
        n = len(self.reports)
        if n == 0:
            if now - self.started < CHECK_MAX_S:
                return None
            self.line = (f"no wind estimate from the vehicle in {CHECK_MAX_S:g} s at "
                         f"{self.alt_m:.1f} m: climbing to {self.altitude_m:g} m unchecked")
            return "climb"
        speed, alt, up = self.predicted()
        m = self.limit
        if n >= EARLY_REPORTS and up <= 0.5 * m:
            verdict = "climb"
        elif n >= CLEAR_REPORTS and abs(up - m) >= CLEAR_MARGIN_MPS:
            verdict = "climb" if up < m else "stay"
        elif n >= CHECK_REPORTS or now - self.started >= CHECK_MAX_S:
            verdict = "climb" if up <= m - FINAL_MARGIN_MPS else "stay"
        else:
            return None
        self.line = (f"wind at {alt:.1f} m {speed:.1f} m/s (mean of {n} reports), "
                     f"{up:.1f} m/s at {self.altitude_m:g} m (log profile, roughness "
                     f"{ROUGHNESS_M:g} m)")
        self.line += (f", below wind_limit_mps = {m:g}: climbing" if verdict == "climb"
                      else f", too close to or above wind_limit_mps = {m:g}")
        return verdict
