"""The fingerprint of a world state: a CRC-32 of everything a round's result depends on.

Two replicas with the same fingerprint at the same step decide and apply the next round
alike: the step, every UAV (id, radius, alive, cell, path), the covered and obstacle grids,
the dynamic obstacles' generator, the pending scenario events, the coverage history, and the
replica's own coordination state (``extra``: the UAVs left out, the plan epoch). Never 0 (0
on an Intent means "no replica": ground coordination)."""
from __future__ import annotations

import zlib

import numpy as np

from ..world.world import World


def world_fingerprint(world: World, extra: tuple = ()) -> int:
    """CRC-32 (1..2**32-1) of ``world``'s state and ``extra`` (hashable plain data)."""
    h = zlib.crc32(repr((world.step, world.width, world.height, extra)).encode())
    for uid in sorted(world.uavs):
        u = world.uavs[uid]
        h = zlib.crc32(repr((uid, u.radius, bool(u.alive), tuple(u.cell))).encode(), h)
        h = zlib.crc32(np.asarray(u.path, dtype=np.int32).tobytes(), h)
    h = zlib.crc32(np.packbits(world.covered).tobytes(), h)
    h = zlib.crc32(np.packbits(world.obstacles).tobytes(), h)
    dyn = world.dynamic
    h = zlib.crc32(repr((dyn.movers, sorted(dyn.transient.items()),
                         dyn.rng.bit_generator.state["state"])).encode(), h)
    h = zlib.crc32(repr([(e.step, e.fail, e.join) for e in world._events]).encode(), h)
    h = zlib.crc32(np.asarray(world.coverage_history, dtype=np.float64).tobytes(), h)
    return h or 1
