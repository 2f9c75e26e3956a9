"""Compact read-only grid masks for per-step history (a mission's step records).

A 500 x 500 bool map is 250 kB; a mission of that size runs about 50,000 steps, so keeping one
map per step cannot fit. ``CompactMask`` keeps a map as the cells where it differs from a base
map shared by every step (the static obstacles), or, when that list would be larger, as packed
bits (1 bit a cell); ``compact_masks`` also hands back the previous object when a map did not
change since the step before (a static map costs nothing per step). Indexing ``mask[y, x]``
reads one cell, as on the ``(H, W)`` array; ``to_array()`` gives the array back.
"""
from __future__ import annotations

from typing import Optional

import numpy as np


class CompactMask:
    """An ``(H, W)`` bool map: ``base`` (shared, not copied) with the cells of ``flips``
    (row-major indices) inverted, or the packed bits of the whole map."""

    __slots__ = ("shape", "_base", "_flips", "_bits")

    def __init__(self, mask: np.ndarray, base: Optional[np.ndarray] = None):
        mask = np.asarray(mask, dtype=bool)
        self.shape = mask.shape
        self._base = self._flips = self._bits = None
        if base is not None and base.shape == mask.shape:
            flips = np.flatnonzero(mask != base)
            if flips.size * 4 <= mask.size // 8:
                self._base, self._flips = base, flips.astype(np.int32)
                return
        self._bits = np.packbits(mask, axis=None)

    def __getitem__(self, yx) -> bool:
        y, x = (int(v) for v in yx)
        h, w = self.shape
        if not (0 <= y < h and 0 <= x < w):
            raise IndexError(f"cell ({x}, {y}) is outside the {w}x{h} map")
        i = y * w + x
        if self._bits is not None:
            return bool((self._bits[i >> 3] >> (7 - (i & 7))) & 1)
        k = int(np.searchsorted(self._flips, i))
        flipped = k < self._flips.size and int(self._flips[k]) == i
        return bool(self._base[y, x]) != flipped

    def to_array(self) -> np.ndarray:
        if self._bits is not None:
            return np.unpackbits(self._bits, count=self.shape[0] * self.shape[1]
                                 ).astype(bool).reshape(self.shape)
        out = self._base.copy()
        flat = out.reshape(-1)
        flat[self._flips] = ~flat[self._flips]
        return out

    @property
    def nbytes(self) -> int:
        """Bytes held by this mask alone (the shared base not counted)."""
        return int(self._bits.nbytes if self._bits is not None else self._flips.nbytes)


class compact_masks:
    """Turns a sequence of maps into ``CompactMask``s against ``base``, giving back the same
    object while the map stays equal to the one before (one object for a static map)."""

    def __init__(self, base: Optional[np.ndarray] = None):
        self.base = base
        self._last: Optional[np.ndarray] = None
        self._last_compact: Optional[CompactMask] = None

    def __call__(self, mask: np.ndarray) -> CompactMask:
        if self._last is not None and np.array_equal(self._last, mask):
            return self._last_compact
        self._last = np.array(mask, dtype=bool, copy=True)
        self._last_compact = CompactMask(self._last, self.base)
        return self._last_compact
