"""Snapshot <-> message fields, ROS-free and duck-typed.

``uav_coverage_msgs/AgentStates`` carries the world a decision is made on. The simulator fills a
message from ``states_fields(world_snapshot)``; the policy node and the training pipeline (which
reads the same messages back from bags with ``rosbags``) rebuild the Snapshot with
``snapshot_from_states(msg)``. Works on rclpy messages and on rosbags-deserialized ones alike,
so the policy node and training decide on identical inputs.

Packed states (``packed=True``, what the simulator sends over the radio): the two grids hold
one bit per cell (``numpy.packbits``, little bit order, row-major ``y*width+x``) and each
agent's ``path`` is empty, its ``moves`` holding ``dx, dy`` [cells] of every move since its
start (int8 pairs, oldest first; the start is ``(x, y)`` less their sum). Unpacked states (the
bags of older versions, the headless recorders) hold one byte per cell and the path as
row-major indices; both rebuild the same Snapshot. Compressed states (``compressed=True``,
packed ones only, the simulator's default) hold the two bit grids and each agent's moves as raw
DEFLATE streams (RFC 1951, ``zlib`` with ``wbits=-15``): a half-covered 50 x 50 grid of 313
bytes is about 80, a building's obstacle map about 25. Fields a message lacks (older bags) read
as their defaults: not packed, not compressed, ``plan_epoch`` 0.
"""
from __future__ import annotations

import zlib

import numpy as np

from .snapshot import AgentView, Snapshot


def deflate(data: bytes) -> bytes:
    """Raw DEFLATE (no zlib header or checksum: DDS already checks the sample)."""
    return zlib.compress(bytes(data), 9, wbits=-15)


def inflate(data) -> bytes:
    """The bytes of a ``deflate`` stream; ValueError if it is not one."""
    try:
        return zlib.decompress(np.asarray(data, dtype=np.uint8).tobytes(), wbits=-15)
    except zlib.error as e:
        raise ValueError(f"a compressed state field does not inflate: {e}") from None


def path_moves(path_indices, width: int) -> np.ndarray:
    """int8 ``[dx0, dy0, dx1, dy1, ...]`` [cells] of a path given as row-major indices."""
    idx = np.asarray(path_indices, dtype=np.int64)
    if idx.size < 2:
        return np.zeros(0, dtype=np.int8)
    xy = np.stack([idx % width, idx // width], axis=1)
    return np.diff(xy, axis=0).astype(np.int8).ravel()


def moves_path(x: int, y: int, moves, width: int) -> tuple:
    """The cells of a path that ends at ``(x, y)`` after ``moves`` (``path_moves``)."""
    d = np.asarray(moves, dtype=np.int64).reshape(-1, 2)
    steps = np.concatenate([np.zeros((1, 2), dtype=np.int64), np.cumsum(d, axis=0)])
    cells = steps - steps[-1] + np.array([int(x), int(y)])
    return tuple(zip(cells[:, 0].tolist(), cells[:, 1].tolist()))


def pack_grid(grid: np.ndarray) -> np.ndarray:
    """One bit per cell (row-major, little bit order), ``ceil(W*H / 8)`` bytes."""
    return np.packbits(np.asarray(grid, dtype=bool).ravel(), bitorder="little")


def unpack_grid(data, width: int, height: int) -> np.ndarray:
    """The ``(height, width)`` bool grid of ``pack_grid`` bytes."""
    bits = np.unpackbits(np.asarray(data, dtype=np.uint8), count=width * height,
                         bitorder="little")
    return bits.reshape(height, width).astype(bool)


def states_fields(snap: Snapshot, all_agents: list[dict] | None = None,
                  packed: bool = False, compressed: bool = False) -> dict:
    """The AgentStates fields of a snapshot. ``all_agents`` (optional) adds dead UAVs as dicts
    ``{id, x, y, radius, alive=False, path}``; alive ones come from ``snap.agents``.
    ``packed``: bit grids and paths as moves; ``compressed`` (with ``packed``): those
    deflated (module docstring)."""
    compressed = bool(compressed and packed)
    w = snap.width
    agents = [{"id": a.id, "x": a.cell[0], "y": a.cell[1], "radius": a.radius, "alive": True,
               "path": [c[1] * w + c[0] for c in a.path]} for a in snap.agents]
    if all_agents:
        alive = {a["id"] for a in agents}
        agents += [dict(a) for a in all_agents if a["id"] not in alive]
    agents.sort(key=lambda a: a["id"])
    for a in agents:
        a["moves"] = path_moves(a["path"], w) if packed else np.zeros(0, dtype=np.int8)
        if compressed:
            a["moves"] = np.frombuffer(deflate(a["moves"].tobytes()), dtype=np.int8)
        if packed:
            a["path"] = []
    grid = pack_grid if packed else (lambda g: g.astype(np.uint8).ravel())
    if compressed:
        grid = lambda g: np.frombuffer(deflate(pack_grid(g).tobytes()), dtype=np.uint8)  # noqa: E731
    return {
        "step": snap.step,
        "decision_order": list(snap.order),
        "agents": agents,
        "width": snap.width,
        "height": snap.height,
        "threshold": float(snap.threshold),
        "obstacles": grid(snap.obstacles),
        "covered": grid(snap.covered),
        "coverage_history": np.asarray(snap.coverage_history, dtype=np.float32),
        "packed": bool(packed),
        "compressed": compressed,
        "plan_epoch": int(snap.plan_epoch),
    }


def agent_moves(msg, a) -> np.ndarray:
    """The int8 moves of agent ``a`` of AgentStates ``msg`` (inflated if the state is
    compressed); empty for an unpacked state."""
    if not getattr(msg, "packed", False):
        return np.zeros(0, dtype=np.int8)
    if getattr(msg, "compressed", False):
        return np.frombuffer(inflate(np.asarray(a.moves, np.int8).view(np.uint8)), np.int8)
    return np.asarray(a.moves, dtype=np.int8)


def snapshot_from_states(msg) -> Snapshot:
    """Rebuild the Snapshot from an AgentStates message (rclpy or rosbags object)."""
    w, h = int(msg.width), int(msg.height)
    packed = bool(getattr(msg, "packed", False))
    compressed = packed and bool(getattr(msg, "compressed", False))
    if compressed:
        obstacles = unpack_grid(np.frombuffer(inflate(msg.obstacles), np.uint8), w, h)
        covered = unpack_grid(np.frombuffer(inflate(msg.covered), np.uint8), w, h)
    elif packed:
        obstacles, covered = unpack_grid(msg.obstacles, w, h), unpack_grid(msg.covered, w, h)
    else:
        obstacles = np.asarray(msg.obstacles, dtype=np.uint8).reshape(h, w).astype(bool)
        covered = np.asarray(msg.covered, dtype=np.uint8).reshape(h, w).astype(bool)
    by_id = {int(a.id): a for a in msg.agents}
    agents = []
    for uid in msg.decision_order:
        a = by_id[int(uid)]
        if not a.alive:
            continue
        if packed:
            path = moves_path(a.x, a.y, agent_moves(msg, a), w)
        else:
            idx = np.asarray(a.path, dtype=np.int64)
            path = tuple(zip((idx % w).tolist(), (idx // w).tolist())) or ((int(a.x), int(a.y)),)
        agents.append(AgentView(int(a.id), (int(a.x), int(a.y)), int(a.radius), path))
    # float32 on the wire: keep the history as the message holds it so both sides agree
    history = tuple(np.asarray(msg.coverage_history, dtype=np.float32).tolist())
    return Snapshot(int(msg.step), w, h, float(np.float32(msg.threshold)), obstacles, covered,
                    tuple(agents), history, plan_epoch=int(getattr(msg, "plan_epoch", 0)))


def snapshot_roundtrip(snap: Snapshot, packed: bool = False,
                       compressed: bool = False) -> Snapshot:
    """The snapshot as a receiver of its message sees it (float32 threshold and history).
    The headless runner decides on this, so headless and ROS missions are identical."""
    class _Msg:
        pass

    fields = states_fields(snap, packed=packed, compressed=compressed)
    m = _Msg()
    for k, v in fields.items():
        setattr(m, k, v)
    agents = []
    for a in fields["agents"]:
        o = _Msg()
        for k, v in a.items():
            setattr(o, k, v)
        agents.append(o)
    m.agents = agents
    return snapshot_from_states(m)
