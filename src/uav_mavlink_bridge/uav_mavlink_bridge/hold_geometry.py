"""The geometry of the hold watch (``flow._watch_hold``): where a vehicle carried off its
cell stands against the geofence, and how far it would still drift while it goes down. No
ROS here. ``fence``: a ``geo.Geofence`` (None: no grid yet); points and directions in grid
cells."""
from __future__ import annotations

import math

LOW_ALT_M = 2.0              # [m] a vehicle that cannot hold goes down to this first
DESCENT_MPS = 3.0            # [m/s] about the descent to LOW_ALT_M (ramps included)
DETECT_S = 1.0               # [s] ... plus the command's way to the vehicle
DRIFT_GAIN = 2.5             # [-] the gust goes on while it goes down: the drift speed grows


def past_half_margin(fence, p) -> bool:
    """Whether grid point ``p`` lies past half the geofence's margin (outside the grid)."""
    if fence is None:
        return False
    x0, x1, y0, y1 = fence.bounds
    half = 0.5 * fence.margin_m / fence.cell_size_m
    return not (x0 + half <= p[0] <= x1 - half and y0 + half <= p[1] <= y1 - half)


def to_fence_m(fence, p, d) -> float:
    """[m] from grid point ``p`` along grid direction ``d`` to the geofence (inf: none)."""
    n = math.hypot(*d)
    if fence is None or n < 1e-9:
        return math.inf
    x0, x1, y0, y1 = fence.bounds
    t = math.inf
    for q, u, lo, hi in ((p[0], d[0] / n, x0, x1), (p[1], d[1] / n, y0, y1)):
        if abs(u) > 1e-9:
            t = min(t, ((hi if u > 0 else lo) - q) / u)
    return max(t, 0.0) * fence.cell_size_m


def drift_m(alt_m: float, away_mps: float) -> float:
    """[m] how far a vehicle at ``alt_m`` carried off at ``away_mps`` goes on while it gets
    down out of the wind (the descent to LOW_ALT_M + 1 at about DESCENT_MPS, the gust going
    on)."""
    down_s = max(0.0, alt_m - LOW_ALT_M - 1.0) / DESCENT_MPS + DETECT_S
    return DRIFT_GAIN * max(away_mps, 0.0) * down_s
