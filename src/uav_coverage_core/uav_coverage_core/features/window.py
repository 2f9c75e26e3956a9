"""The encoder's local window (numpy only): every per-candidate count of a UAV of radius r
read from the ``L x L`` cells around it (``L = 4r + 3``), by small matrix products and gathers
whose indices depend on r alone and are made once.

A candidate lies within r of the ego, its footprint within 2r, and the cells just outside that
footprint within 2r + 1: all inside the window centred on the ego, so each count is one
product of the cropped map with a fixed 0/1 matrix instead of a summed-area table per map
(the encoder's actions took about half the time this way). Cells are ``(x, y)``; windows are
indexed ``[y, x]`` and flattened row-major; cells outside the grid read False (the footprints
are clipped to the grid). ``tests/test_window.py`` holds every count to a brute-force count
(they replaced summed-area tables of the whole grid per map, bit for bit).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@dataclass(frozen=True)
class Geometry:
    """The matrices and gather indices of radius ``r`` into a flattened ``L x L`` window,
    ``L = 4r + 3``, the ego at its centre ``(2r + 1, 2r + 1)``; candidate row p is the offset
    ``(p % (2r + 1) - r, p // (2r + 1) - r)`` from the ego (row-major, as ``snap.actions``).

    footprint: (P, A) the cells within r of each candidate (P = A = (2r + 1)^2).
    footprint_matrix: (L * L + 1, P) float32, 1 where the cell is in the candidate's footprint:
        a cropped map times it counts every footprint at once (one small matrix product).
    perimeter_matrix: (4 L * L, P) float32: the stacked window maps [cells, boundary edges,
        horizontal pairs, vertical pairs] times it give per candidate the True cells of its
        footprint (first block) and the change of the boundary if it were removed (the rest:
        pairs across the footprint's sides added, its cells' boundary edges taken away).
    centre: (P,) each candidate's own cell.
    neighbours: (P, 9) the cells within 1 of each candidate.
    """

    r: int
    size: int
    footprint: np.ndarray
    footprint_matrix: np.ndarray
    perimeter_matrix: np.ndarray
    centre: np.ndarray
    neighbours: np.ndarray


@lru_cache(maxsize=None)
def geometry(r: int) -> Geometry:
    """The gathers of radius ``r >= 0`` (made once per radius)."""
    r = int(r)
    size, centre = 4 * r + 3, 2 * r + 1
    offs = np.arange(-r, r + 1)
    cy, cx = np.meshgrid(offs, offs, indexing="ij")
    cx, cy = cx.ravel() + centre, cy.ravel() + centre             # (P,) window coords
    dy, dx = np.meshgrid(offs, offs, indexing="ij")
    footprint = (cy[:, None] + dy.ravel()) * size + cx[:, None] + dx.ravel()
    n1 = np.arange(-1, 2)
    ny, nx = np.meshgrid(n1, n1, indexing="ij")
    neighbours = (cy[:, None] + ny.ravel()) * size + cx[:, None] + nx.ravel()
    p_all = np.arange(len(cx))[:, None]
    matrix = np.zeros((size * size + 1, len(cx)), dtype=np.float32)
    matrix[footprint, p_all] = 1.0
    cells = size * size
    perim = np.zeros((4 * cells, len(cx)), dtype=np.float32)
    perim[footprint, p_all] = 1.0                              # cells
    perim[cells + footprint, p_all] = -1.0                     # their boundary edges
    row = (cy[:, None] + offs) * size                          # rows of the box, per candidate
    perim[2 * cells + row + (cx - r - 1)[:, None], p_all] = 1.0   # pair (x, x + 1) left side
    perim[2 * cells + row + (cx + r)[:, None], p_all] = 1.0       # right side
    col = cx[:, None] + offs
    perim[3 * cells + (cy - r - 1)[:, None] * size + col, p_all] = 1.0   # pair (y, y + 1) top
    perim[3 * cells + (cy + r)[:, None] * size + col, p_all] = 1.0       # bottom
    return Geometry(r, size, footprint, matrix, perim, cy * size + cx, neighbours)


def crop(maps, centre: tuple[int, int], r: int) -> np.ndarray:
    """``(M, L * L + 1)`` bool copies of the ``(H, W)`` maps' window around ``centre`` (x, y),
    flattened, False outside the grid, and one more cell that is always False."""
    h, w = maps[0].shape
    size = 4 * r + 3
    half = 2 * r + 1
    x, y = int(centre[0]), int(centre[1])
    out = np.zeros((len(maps), size * size + 1), dtype=bool)
    x0, x1 = max(x - half, 0), min(x + half + 1, w)
    y0, y1 = max(y - half, 0), min(y + half + 1, h)
    if x0 < x1 and y0 < y1:
        view = out[:, :-1].reshape(len(maps), size, size)
        for i, m in enumerate(maps):
            view[i, y0 - y + half:y1 - y + half, x0 - x + half:x1 - x + half] = m[y0:y1, x0:x1]
    return out


def marks(cells, centre: tuple[int, int], r: int) -> np.ndarray:
    """``(L * L + 1,)`` bool: True on each of ``cells`` (x, y) inside the window around
    ``centre``; cells outside it are left out (no candidate is within 1 of them)."""
    size, half = 4 * r + 3, 2 * r + 1
    out = np.zeros(size * size + 1, dtype=bool)
    ex, ey = int(centre[0]) - half, int(centre[1]) - half
    for x, y in cells:
        u, v = x - ex, y - ey
        if 0 <= u < size and 0 <= v < size:
            out[v * size + u] = True
    return out


def rows_of(cells: np.ndarray, centre: tuple[int, int], r: int) -> np.ndarray:
    """The ``Geometry`` rows of candidate ``cells`` (K, 2), all within r of ``centre``."""
    side = 2 * r + 1
    return (cells[:, 1] - centre[1] + r) * side + cells[:, 0] - centre[0] + r


def box_counts(flat: np.ndarray, geo: Geometry, rows: np.ndarray) -> np.ndarray:
    """``(M, K)`` float32 (whole numbers): the True cells of each cropped map ``flat``
    (M, L * L + 1) in the footprint of each candidate row."""
    return (flat.astype(np.float32) @ geo.footprint_matrix)[:, rows]


def near_obstacle(flat_obstacles: np.ndarray, geo: Geometry, rows: np.ndarray) -> np.ndarray:
    """``(K,)`` bool: an obstacle within 1 of the candidate (the cropped obstacle map)."""
    return flat_obstacles[geo.neighbours[rows]].any(axis=1)


def perimeter_and_counts(flat: np.ndarray, geo: Geometry, rows: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """``(perimeter delta, True cells in the footprint)`` per candidate row of the cropped
    mask ``flat`` (L * L + 1,) bool: how the mask's boundary length [cell edges] changes if
    the candidate's footprint is removed from it (one product with ``geo.perimeter_matrix``)."""
    size = geo.size
    m = flat[:-1].reshape(size, size)
    z = np.zeros((4, size, size), dtype=np.float32)   # cells, boundary edges, h / v pairs
    z[0] = m
    mf = z[0]
    inner = mf[:-2, 1:-1] + mf[2:, 1:-1] + mf[1:-1, :-2] + mf[1:-1, 2:]
    z[1, 1:-1, 1:-1] = (4.0 - inner) * mf[1:-1, 1:-1]
    z[2, :, :-1] = m[:, :-1] & m[:, 1:]
    z[3, :-1] = m[:-1] & m[1:]
    counts = z[0].reshape(-1) @ geo.perimeter_matrix[:size * size]
    delta = z[1:].reshape(-1) @ geo.perimeter_matrix[size * size:]
    return delta[rows].astype(np.int64), counts[rows].astype(np.int32)
