"""Box counts on grids (numpy only), the encoder's fast paths: summed-area tables, counts of
True cells within a Chebyshev radius of many cells (on the window of their boxes), the
distance to the nearest True cell, and the change of a mask's boundary when a box is removed
(``perimeter_delta``). Cells are ``(x, y)``; maps are indexed ``[y, x]``. Each is checked
against a brute-force count in ``tests/test_fast_paths.py``.
"""
from __future__ import annotations

import numpy as np


def _tables(masks: np.ndarray) -> np.ndarray:
    """Summed-area tables ``(M, h + 1, w + 1)`` of boolean maps ``(M, h, w)``."""
    m, h, w = masks.shape
    sat = np.zeros((m, h + 1, w + 1), dtype=np.int32)
    np.cumsum(np.cumsum(masks, axis=1, dtype=np.int32), axis=2, out=sat[:, 1:, 1:])
    return sat


def _box_sums(sat: np.ndarray, cells: np.ndarray, radius) -> np.ndarray:
    """Per table of ``sat`` (M, h+1, w+1), the count of True cells within Chebyshev ``radius``
    (an int, or one per cell) of each of ``cells`` (K, 2), clipped to the grid: (M, K)."""
    h, w = sat.shape[1] - 1, sat.shape[2] - 1
    x0 = np.maximum(cells[:, 0] - radius, 0)
    x1 = np.minimum(cells[:, 0] + radius + 1, w)
    y0 = np.maximum(cells[:, 1] - radius, 0)
    y1 = np.minimum(cells[:, 1] + radius + 1, h)
    return sat[:, y1, x1] - sat[:, y0, x1] - sat[:, y1, x0] + sat[:, y0, x0]


def _window(cells: np.ndarray, radius: int, w: int, h: int) -> tuple[int, int, int, int]:
    """``(x0, x1, y0, y1)``: the bounding box, clipped to the ``w x h`` grid, of every cell
    within Chebyshev ``radius`` of one of ``cells`` (K, 2), K >= 1. Box counts of those cells
    read on this window alone equal those read on the whole grid."""
    return (max(int(cells[:, 0].min()) - radius, 0), min(int(cells[:, 0].max()) + radius + 1, w),
            max(int(cells[:, 1].min()) - radius, 0), min(int(cells[:, 1].max()) + radius + 1, h))


def _window_box_sums(maps: list[np.ndarray], cells: np.ndarray, radius: int) -> np.ndarray:
    """``_box_sums`` of the ``(h, w)`` bool ``maps`` at ``cells`` (K >= 1), each summed-area
    table made of the window of those boxes only (``_window``): (M, K)."""
    h, w = maps[0].shape
    x0, x1, y0, y1 = _window(cells, radius, w, h)
    sat = _tables(np.stack([m[y0:y1, x0:x1] for m in maps]))
    return _box_sums(sat, cells - np.array([x0, y0]), radius)


NEAREST_FIRST = 8   # radii tried at once first by ``_nearest_distance`` (the block doubles)


def _nearest_distance(sat: np.ndarray, cells: np.ndarray, limit: int) -> np.ndarray:
    """Chebyshev distance [cells] from each of ``cells`` to the nearest True cell of the one
    map whose table is ``sat`` (1, h+1, w+1): the smallest radius up to ``limit`` whose box
    holds a True cell (``limit`` when none does). Box counts of every cell at a block of radii
    at once, the block doubling for the cells not yet hit."""
    h, w = sat.shape[1] - 1, sat.shape[2] - 1
    table = sat[0]
    limit = int(limit)
    out = np.full(len(cells), limit, dtype=np.int64)
    left = np.arange(len(cells))
    start, size = 0, NEAREST_FIRST
    while len(left) and start <= limit:
        radii = np.arange(start, min(start + size, limit + 1))
        cx, cy = cells[left, :1], cells[left, 1:]
        x0, x1 = np.maximum(cx - radii, 0), np.minimum(cx + radii + 1, w)
        y0, y1 = np.maximum(cy - radii, 0), np.minimum(cy + radii + 1, h)
        hit = (table[y1, x1] - table[y0, x1] - table[y1, x0] + table[y0, x0]) > 0
        found = hit.any(axis=1)
        out[left[found]] = radii[hit[found].argmax(axis=1)]
        left = left[~found]
        start, size = start + size, 2 * size
    return out


def _cheb_to_nearest(cells: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Chebyshev distance [cells] from each of ``cells`` (K, 2) to its nearest of ``targets``
    (M, 2), M >= 1."""
    d = np.abs(cells[:, None, :] - targets[None, :, :]).max(axis=2)
    return d.min(axis=1)


def perimeter_delta(mask: np.ndarray, cells: np.ndarray, radius: int) -> np.ndarray:
    """Per candidate of ``cells`` (K, 2): how the boundary length of ``mask`` (H, W) bool
    changes [cell edges] if the box of Chebyshev ``radius`` around the candidate is removed
    from it. The boundary counts the 4-neighbour edges between a True cell and a False one or
    the grid's edge. Removing the box drops the boundary edges of its True cells and adds the
    edges between its True cells and the True cells just outside it. Computed on the window
    of the boxes (``_window``) and a margin of one cell (False outside the grid)."""
    return _perimeter_and_counts(mask, cells, radius)[0]


def _perimeter_and_counts(mask: np.ndarray, cells, radius: int):
    """``(perimeter_delta, the True cells of mask in each box)`` from the same window (the
    counts are ``_window_box_sums([mask], cells, radius)[0]``)."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if not len(cells):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int32)
    h, w = mask.shape
    wx0, wx1, wy0, wy1 = _window(cells, radius, w, h)
    ch, cw = wy1 - wy0, wx1 - wx0
    sub = np.zeros((ch + 2, cw + 2), dtype=np.int32)        # the window and its margin
    ya, yb, xa, xb = max(wy0 - 1, 0), min(wy1 + 1, h), max(wx0 - 1, 0), min(wx1 + 1, w)
    sub[ya - wy0 + 1:yb - wy0 + 1, xa - wx0 + 1:xb - wx0 + 1] = mask[ya:yb, xa:xb]
    m = sub[1:-1, 1:-1]
    inner = sub[:-2, 1:-1] + sub[2:, 1:-1] + sub[1:-1, :-2] + sub[1:-1, 2:]
    own = _tables(np.stack([(4 - inner) * m, m]))           # boundary edges, cells
    local = cells - np.array([wx0, wy0])
    removed, counts = _box_sums(own, local, radius)
    hpair = sub[1:-1, :-1] & sub[1:-1, 1:]                  # [:, x]: (x-1, x) both True
    vpair = sub[:-1, 1:-1] & sub[1:, 1:-1]                  # [y, :]: (y-1, y) both True
    col = np.zeros((ch + 1, cw + 1), dtype=np.int32)
    np.cumsum(hpair, axis=0, out=col[1:, :])                # cumulative over y
    row = np.zeros((ch + 1, cw + 1), dtype=np.int32)
    np.cumsum(vpair, axis=1, out=row[:, 1:])                # cumulative over x
    x0 = np.maximum(local[:, 0] - radius, 0)
    x1 = np.minimum(local[:, 0] + radius + 1, cw)
    y0 = np.maximum(local[:, 1] - radius, 0)
    y1 = np.minimum(local[:, 1] + radius + 1, ch)
    added = (col[y1, x0] - col[y0, x0] + col[y1, x1] - col[y0, x1]
             + row[y0, x1] - row[y0, x0] + row[y1, x1] - row[y1, x0])
    return (added - removed).astype(np.int64), counts
