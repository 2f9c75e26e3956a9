"""Reference geodesy for the MAVLink tests, independent of uav_mavlink_bridge.geo: Vincenty's
direct geodesic on WGS-84 and the grid's rotation written as a complex product. Test helper.
"""
from __future__ import annotations

import cmath
import math

A = 6378137.0
F = 1 / 298.257223563
B = A * (1 - F)


def vincenty_direct(lat1: float, lon1: float, azimuth_deg: float, s: float) -> tuple[float, float]:
    """(lat, lon) [deg] reached from (lat1, lon1) [deg] along the geodesic of initial azimuth
    ``azimuth_deg`` [deg from north, clockwise] after ``s`` [m] (Vincenty 1975)."""
    if s == 0:
        return lat1, lon1
    alpha1 = math.radians(azimuth_deg)
    u1 = math.atan((1 - F) * math.tan(math.radians(lat1)))
    sigma1 = math.atan2(math.tan(u1), math.cos(alpha1))
    sin_alpha = math.cos(u1) * math.sin(alpha1)
    cos2_alpha = 1 - sin_alpha ** 2
    u2 = cos2_alpha * (A * A - B * B) / (B * B)
    big_a = 1 + u2 / 16384 * (4096 + u2 * (-768 + u2 * (320 - 175 * u2)))
    big_b = u2 / 1024 * (256 + u2 * (-128 + u2 * (74 - 47 * u2)))
    sigma = s / (B * big_a)
    for _ in range(200):
        c2m = math.cos(2 * sigma1 + sigma)
        ds = big_b * math.sin(sigma) * (c2m + big_b / 4 * (
            math.cos(sigma) * (-1 + 2 * c2m ** 2)
            - big_b / 6 * c2m * (-3 + 4 * math.sin(sigma) ** 2) * (-3 + 4 * c2m ** 2)))
        new = s / (B * big_a) + ds
        if abs(new - sigma) < 1e-14:
            sigma = new
            break
        sigma = new
    ss, cs, c2m = math.sin(sigma), math.cos(sigma), math.cos(2 * sigma1 + sigma)
    t = math.sin(u1) * ss - math.cos(u1) * cs * math.cos(alpha1)
    lat2 = math.atan2(math.sin(u1) * cs + math.cos(u1) * ss * math.cos(alpha1),
                      (1 - F) * math.hypot(sin_alpha, t))
    lam = math.atan2(ss * math.sin(alpha1), math.cos(u1) * cs - math.sin(u1) * ss * math.cos(alpha1))
    c = F / 16 * cos2_alpha * (4 + F * (4 - 3 * cos2_alpha))
    dlon = lam - (1 - c) * F * sin_alpha * (sigma + c * ss * (c2m + c * cs * (-1 + 2 * c2m ** 2)))
    return math.degrees(lat2), lon1 + math.degrees(dlon)


def cell_offset(cell_size_m: float, heading_deg: float, x: float, y: float) -> tuple[float, float]:
    """(east, north) [m] of cell (x, y) from cell (0, 0): x along bearing ``heading_deg``, y 90
    deg to its left; as the complex number east + i north = c (x + i y) e^(i (90 - heading))."""
    z = cell_size_m * complex(x, y) * cmath.exp(1j * math.radians(90.0 - heading_deg))
    return z.real, z.imag


def cell_latlon(origin: tuple[float, float], cell_size_m: float, heading_deg: float,
                x: float, y: float) -> tuple[float, float]:
    """(lat, lon) [deg] of cell (x, y)'s centre: the geodesic from the origin along the offset."""
    e, n = cell_offset(cell_size_m, heading_deg, x, y)
    return vincenty_direct(origin[0], origin[1], math.degrees(math.atan2(e, n)), math.hypot(e, n))


def distance_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Horizontal distance [m] of two nearby (lat, lon) [deg] (local radii of curvature)."""
    lat = math.radians((a[0] + b[0]) / 2)
    e2 = F * (2 - F)
    w = 1 - e2 * math.sin(lat) ** 2
    m, n = A * (1 - e2) / w ** 1.5, A / math.sqrt(w)
    return math.hypot(math.radians(a[0] - b[0]) * m, math.radians(a[1] - b[1]) * n * math.cos(lat))


def nearest_cell(centres: dict, latlon) -> tuple[tuple[int, int], float]:
    """(cell, distance [m]) of the centre in ``centres`` nearest ``latlon``."""
    return min(((c, distance_m(p, latlon)) for c, p in centres.items()), key=lambda t: t[1])
