"""A world state as bytes, for a drone that takes the agreed state from a peer (resync).

``encode_world`` writes every field a ``World`` changes while flying (positions, paths,
coverage per UAV, the dynamic obstacles and both generators, the pending events, the logs)
as deflated JSON with the grids one bit per cell; ``decode_world`` puts them onto a fresh
``World`` of the receiver's own scenario. Nothing is executed from the bytes (no pickle):
a malformed or foreign state raises ``ValueError`` and the receiver keeps its own."""
from __future__ import annotations

import base64
import json
import zlib

import numpy as np

from ..scenario.model import Event, Scenario, UavSpec
from ..world.world import UavState, World

VERSION = 2
MAX_STATE_BYTES = 1 << 20    # [bytes] inflated; larger is refused


def _bits(grid: np.ndarray) -> str:
    return base64.b64encode(np.packbits(np.asarray(grid, dtype=bool).ravel())).decode()


def _grid(text: str, w: int, h: int) -> np.ndarray:
    raw = np.frombuffer(base64.b64decode(text), dtype=np.uint8)
    if raw.size != (w * h + 7) // 8:
        raise ValueError("grid of the wrong size")
    return np.unpackbits(raw, count=w * h).reshape(h, w).astype(bool)


def _path(path) -> list:
    """``[x0, y0, moves]``: the start and every move as int8 (dx, dy) pairs, base64."""
    a = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    moves = np.diff(a, axis=0).astype(np.int8)
    return [int(a[0, 0]), int(a[0, 1]), base64.b64encode(moves.tobytes()).decode()]


def _unpath(v) -> list:
    moves = np.frombuffer(base64.b64decode(v[2]), dtype=np.int8).reshape(-1, 2)
    cells = np.vstack([[int(v[0]), int(v[1])], moves.astype(np.int64)]).cumsum(axis=0)
    return [(int(x), int(y)) for x, y in cells.tolist()]


def _floats(values) -> str:
    return base64.b64encode(np.asarray(values, dtype="<f8").tobytes()).decode()


def _unfloats(text: str) -> list:
    return np.frombuffer(base64.b64decode(text), dtype="<f8").tolist()


def _event(e: Event) -> list:
    j = e.join
    return [e.step, e.fail, None if j is None else [j.id, j.radius,
                                                   None if j.start is None else list(j.start)]]


def _unevent(v) -> Event:
    step, fail, j = v
    join = None if j is None else UavSpec(int(j[0]), int(j[1]),
                                          None if j[2] is None else (int(j[2][0]), int(j[2][1])))
    return Event(int(step), None if fail is None else int(fail), join)


def encode_world(world: World, extra: dict | None = None) -> bytes:
    """The deflated state of ``world`` (and ``extra``, JSON-able: the replica's own fields)."""
    dyn = world.dynamic
    data = {
        "v": VERSION, "name": world.scenario.name, "seed": world.scenario.seed,
        "w": world.width, "h": world.height, "step": world.step,
        "uavs": [[u.id, u.radius, list(u.cell), _path(u.path), _bits(u.marked),
                  bool(u.alive)] for u in world.uavs.values()],
        "covered": _bits(world.covered),
        "history": _floats(world.coverage_history),
        "rejected": dict(world.rejected), "log": world.events_log,
        "events": [_event(e) for e in world._events], "blocked": sorted(world._blocked),
        "vanished": list(world.vanished_steps),
        "place_rng": world._place_rng.bit_generator.state,
        "dyn_rng": dyn.rng.bit_generator.state,
        "movers": [list(c) for c in dyn.movers],
        "transient": [[c[0], c[1], end] for c, end in dyn.transient.items()],
        "extra": extra or {},
    }
    return zlib.compress(json.dumps(data, separators=(",", ":")).encode(), 6)


def decode_world(scenario: Scenario, blob: bytes) -> tuple[World, dict]:
    """``(world, extra)`` of ``encode_world`` bytes, on a fresh World of ``scenario``;
    ValueError when they are not a state of this scenario."""
    try:
        d = zlib.decompressobj()
        text = d.decompress(bytes(blob), MAX_STATE_BYTES)
        if d.unconsumed_tail:
            raise ValueError("state too large")
        data = json.loads(text)
        if data.get("v") != VERSION:
            raise ValueError(f"state version {data.get('v')!r}, expected {VERSION}")
        if (data["name"], data["seed"], data["w"], data["h"]) != (
                scenario.name, scenario.seed, scenario.width, scenario.height):
            raise ValueError("the state is of another mission")
        return _apply(World(scenario), data), dict(data.get("extra") or {})
    except (zlib.error, json.JSONDecodeError, KeyError, TypeError, IndexError,
            ValueError) as e:
        raise ValueError(f"not a world state: {e}") from None


def _apply(world: World, d: dict) -> World:
    w, h = world.width, world.height
    world.step = int(d["step"])
    world.uavs = {}
    for uid, radius, cell, path, marked, alive in d["uavs"]:
        world.uavs[int(uid)] = UavState(int(uid), int(radius), (int(cell[0]), int(cell[1])),
                                        _unpath(path),
                                        _grid(marked, w, h), bool(alive))
    world.covered = _grid(d["covered"], w, h)
    world.coverage_history = [float(c) for c in _unfloats(d["history"])]
    world.rejected = {str(k): int(v) for k, v in d["rejected"].items()}
    world.events_log = list(d["log"])
    world._events = [_unevent(e) for e in d["events"]]
    world._blocked = {int(b) for b in d["blocked"]}
    world.vanished_steps = [int(s) for s in d["vanished"]]
    world._place_rng.bit_generator.state = d["place_rng"]
    dyn = world.dynamic
    dyn.rng.bit_generator.state = d["dyn_rng"]
    dyn.movers = [(int(c[0]), int(c[1])) for c in d["movers"]]
    dyn.transient = {(int(x), int(y)): int(end) for x, y, end in d["transient"]}
    dyn._transient_mask = np.zeros_like(world.static)
    for (x, y) in dyn.transient:
        dyn._transient_mask[y, x] = True
    world.obstacles = world.static | dyn.mask()
    return world
