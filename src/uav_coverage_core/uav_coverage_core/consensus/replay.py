"""The steps a replica skipped when it took a peer's state, rebuilt from that state's paths.

A replica that adopts a peer's state at step k jumps there from its own step j: the steps
between were never applied here. The ground observer records what it applies, so its bag
would hold no state of those steps. The adopted state carries every UAV's whole path, and the
world is deterministic given the moves (dynamic obstacles and events come from its own
generators), so the steps can be rebuilt: from a copy of the replica's own world at step j,
apply each step's moves read off the adopted paths, and keep the rebuilt steps only when the
result is the adopted state itself (its fingerprint). When the replica's own world is not a
past of the adopted one (it had diverged), or something happened that paths do not tell (a
failure in the gap, a swarm event applied between rounds), nothing is rebuilt."""
from __future__ import annotations

from typing import Callable, Optional, TypeVar

from ..world.world import World
from .fingerprint import world_fingerprint
from .world_codec import decode_world, encode_world

T = TypeVar("T")


def _is_past(start: World, target: World) -> bool:
    """Every UAV of ``start`` flies in ``target`` with ``start``'s path as the beginning of
    its own, and ``target`` is later."""
    if target.step <= start.step:
        return False
    for uid, u in start.uavs.items():
        v = target.uavs.get(uid)
        if v is None or not v.alive or not u.alive or v.path[:len(u.path)] != u.path:
            return False
    return True


def replay(start: World, target: World, visit: Callable[[World], T]) -> Optional[list[T]]:
    """``visit`` of the world at every step strictly between ``start.step`` and
    ``target.step``, rebuilt from ``target``'s paths on a copy of ``start`` (``start`` is not
    changed). None when ``target`` is not ``start``'s future under those moves."""
    if not _is_past(start, target):
        return None
    world = decode_world(start.scenario, encode_world(start))[0]
    out: list[T] = []
    for t in range(start.step, target.step):
        moves = {}
        for uid in world.alive_ids():
            v = target.uavs.get(uid)
            if v is None or not v.alive:
                return None
            i = len(v.path) - 1 - (target.step - (t + 1))   # v.path[-1] is at target.step
            if i < 1:
                return None
            moves[uid] = v.path[i]
        world.apply(moves)
        if world.step < target.step:
            out.append(visit(world))
    return out if world_fingerprint(world) == world_fingerprint(target) else None
