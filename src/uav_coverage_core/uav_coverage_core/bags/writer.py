"""Mission bags: rosbag2 bags (metadata.yaml version 9, MCAP storage) written with ``rosbags``,
no rclpy and no rosbag2 needed.

``MissionBagWriter`` records ``/swarm/state`` (``AgentStates``), ``/swarm/intents``
(``Intent`` with every candidate's ``ActionValue``) and ``/swarm/status`` (``MissionStatus``),
the topics the student is trained from, plus any other topic opened on it (the ROS recorder
hands in raw CDR bytes). Timestamps [ns since the epoch] are strictly increasing when the
writer stamps them itself, so readers that sort by time see a step's state before its intents.

A SIGKILL leaves no metadata.yaml; what can be recovered (``bags.recover``) is what reached the
file. rosbags keeps a 1 MiB chunk in memory; this writer closes a chunk once it holds
``chunk_size`` bytes (or is ``flush_s`` old) and flushes it to the file, bounding the loss.

A recorder node holding raw CDR bytes from its subscriptions::

    bag = MissionBagWriter(path, connections=[("/swarm/state", STATES_TYPE, [qos_profile()])],
                           flush_s=1.0)
    bag.write("/swarm/state", None, raw_bytes, t_ns)   # or a new topic: pass its msgtype
    bag.tick()                                          # from a timer; bag.close() at the end
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Iterable, Mapping, Optional, Sequence, Union

import numpy as np
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter

from ..planners.base import ActionValues
from ..world.grid import Cell
from ..world.msg_codec import states_fields
from ..world.snapshot import Snapshot
from .typestore import (ACTION_VALUE_TYPE, AGENT_STATE_TYPE, INTENT_TOPIC, INTENT_TYPE,
                        MISSION_TOPICS, STATE_TOPIC, STATES_TYPE, STATUS_TOPIC, STATUS_TYPE,
                        mission_typestore)

FRAME = "map"
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
_INFINITE = QosTime(2147483647, 4294967295)   # rosbag2's "infinite" duration


def qos_profile(reliable: bool = True, transient_local: bool = False, depth: int = 10) -> Qos:
    """One entry of a topic's ``offered_qos_profiles`` in metadata.yaml."""
    return Qos(QosHistory.KEEP_LAST, int(depth),
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               _INFINITE, _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False)


class _SmallChunkMcapWriter(McapWriter):
    """rosbags' MCAP storage with a chunk closed (and the file flushed) at ``chunk_size``
    bytes or ``flush_s`` seconds, instead of 1 MiB."""

    chunk_size = 64 * 1024
    flush_s: Optional[float] = None

    def write(self, connection, timestamp: int, data) -> None:
        fresh = not self.chunk.msgs
        super().write(connection, timestamp, data)
        if fresh:
            self._first_at = time.monotonic()     # when the pending chunk got its first message
        self.maybe_flush()

    def maybe_flush(self) -> None:
        """Flush the pending chunk if it is full or older than ``flush_s``."""
        if not self.chunk.msgs:
            return
        old = self.flush_s is not None and time.monotonic() - self._first_at >= self.flush_s
        if old or self.chunk.bio.tell() >= self.chunk_size:
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Close the pending chunk (if it holds messages) and push it to the file."""
        if self.chunk.msgs:
            self.close_chunk()
            self.bio.flush()


class _Writer(Writer):
    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _SmallChunkMcapWriter}


Connection = Union[tuple[str, str], tuple[str, str, Sequence[Qos]]]


class MissionBagWriter:
    """A new bag at ``path`` (a folder that must not exist yet; its parent is created).

    connections: ``(topic, msgtype)`` or ``(topic, msgtype, [Qos, ...])`` opened now; the
                 mission topics by default. More can be opened later (``add_connection``).
    chunk_size:  [bytes] MCAP chunk size: about the most a SIGKILL can lose.
    flush_s:     [s] also close a chunk this old (None: by size only).
    storage:     ``mcap`` (default) or ``sqlite3``.
    custom_data: strings stored in metadata.yaml (``custom_data``), e.g. the scenario.
    Use as a context manager, or call ``close()``: only a closed bag has its metadata.yaml.
    """

    def __init__(self, path: str | Path, *, connections: Iterable[Connection] = MISSION_TOPICS,
                 typestore=None, chunk_size: int = 64 * 1024, flush_s: Optional[float] = None,
                 storage: str = "mcap", custom_data: Optional[Mapping[str, str]] = None):
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {', '.join(STORAGES)}, got {storage!r}")
        if int(chunk_size) < 1:
            raise ValueError(f"chunk_size must be >= 1 byte, got {chunk_size}")
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(f"bag folder {self.path} exists already: give a new path "
                                  "(a bag is never overwritten)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.typestore = typestore if typestore is not None else mission_typestore()
        self._writer = _Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(str(key), str(value))
        self._writer.open()
        if isinstance(self._writer.storage, _SmallChunkMcapWriter):
            if not hasattr(self._writer.storage, "chunk"):   # rosbags internals we rely on
                self._writer.close()
                raise RuntimeError("this rosbags version's MCAP writer has no pending chunk; "
                                   "install the pinned rosbags==0.11.9")
            self._writer.storage.chunk_size = int(chunk_size)
            self._writer.storage.flush_s = flush_s
        self._connections: dict[str, object] = {}
        self._last_ns = 0
        self.counts: dict[str, int] = {}
        for conn in connections:
            topic, msgtype, *rest = conn
            self.add_connection(topic, msgtype, qos=rest[0] if rest else None)

    # ------------------------------------------------------------------ generic
    @property
    def closed(self) -> bool:
        return self._writer.storage is None

    @property
    def topics(self) -> dict[str, str]:
        """{topic: msgtype} of the open connections."""
        return {t: c.msgtype for t, c in self._connections.items()}

    def add_connection(self, topic: str, msgtype: str,
                       qos: Optional[Sequence[Qos]] = None) -> None:
        """Open ``topic`` of ``msgtype`` (``pkg/msg/Name``); ``qos``: the offered QoS profiles
        (default: one reliable, volatile, depth 10). Opening it again with the same type is a
        no-op."""
        if topic in self._connections:
            have = self._connections[topic].msgtype
            if have != msgtype:
                raise ValueError(f"topic {topic} is open with type {have}, not {msgtype}")
            return
        if msgtype not in self.typestore.fielddefs:
            raise ValueError(f"type {msgtype} of topic {topic} is unknown to the bag's "
                             "typestore: register its .msg definition first")
        offered = list(qos) if qos is not None else [qos_profile()]
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore, offered_qos_profiles=offered)
        self.counts[topic] = 0

    def stamp(self) -> int:
        """A new timestamp [ns since the epoch]: now, but always after the last one written."""
        return max(time.time_ns(), self._last_ns + 1)

    def write(self, topic: str, msgtype: Optional[str], msg, t_ns: Optional[int] = None) -> int:
        """Write one message: CDR bytes (as a raw ROS subscription hands them over) or a
        rosbags message object of the typestore. ``msgtype`` opens the topic if needed (None:
        it must be open). ``t_ns`` [ns since the epoch] defaults to ``stamp()``. Returns the
        timestamp written."""
        if self.closed:
            raise ValueError(f"bag {self.path} is closed")
        if topic not in self._connections:
            if msgtype is None:
                raise ValueError(f"topic {topic} is not open: pass its msgtype")
            self.add_connection(topic, msgtype)
        conn = self._connections[topic]
        if msgtype is not None and msgtype != conn.msgtype:
            raise ValueError(f"topic {topic} is open with type {conn.msgtype}, not {msgtype}")
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data = bytes(msg)
        elif getattr(msg, "__msgtype__", None) == conn.msgtype:
            data = self.typestore.serialize_cdr(msg, conn.msgtype)
        else:
            raise TypeError(f"message for {topic} must be CDR bytes or a rosbags "
                            f"{conn.msgtype} object, got {type(msg).__name__}")
        t = self.stamp() if t_ns is None else int(t_ns)
        self._writer.write(conn, t, data)
        self._last_ns = max(self._last_ns, t)
        self.counts[topic] += 1
        return t

    def flush(self) -> None:
        """Push what is buffered to the file now (MCAP: close the pending chunk)."""
        storage = self._writer.storage
        if isinstance(storage, _SmallChunkMcapWriter):
            storage.flush_chunk()

    def tick(self) -> None:
        """Flush the pending chunk if it is older than ``flush_s`` (call from a timer: a quiet
        topic then loses at most ``flush_s`` of messages too)."""
        storage = self._writer.storage
        if isinstance(storage, _SmallChunkMcapWriter):
            storage.maybe_flush()

    def set_custom_data(self, key: str, value: str) -> None:
        """A string stored in metadata.yaml's ``custom_data`` when the bag closes."""
        self._writer.set_custom_data(str(key), str(value))

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml. Safe to call twice."""
        if not self.closed:
            self._writer.close()
            self._writer.storage = None

    def __enter__(self) -> "MissionBagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()   # also on an exception: what was written stays a readable bag

    # ------------------------------------------------------------ mission topics
    def _new(self, msgtype: str, **fields):
        """A rosbags message of ``msgtype``; fields its definition lacks (an interface folder
        of an older version) are left out."""
        cls = self.typestore.types[msgtype]
        known = getattr(cls, "__dataclass_fields__", fields)
        return cls(**{k: v for k, v in fields.items() if k in known})

    def _header(self, t_ns: int):
        T = self.typestore.types
        stamp = T["builtin_interfaces/msg/Time"](sec=int(t_ns // 1_000_000_000),
                                                 nanosec=int(t_ns % 1_000_000_000))
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=FRAME)

    def write_states(self, snap: Snapshot, *, dead: Sequence[dict] = (), deciding: bool = True,
                     t_ns: Optional[int] = None) -> int:
        """``/swarm/state`` for ``snap`` (``msg_codec.states_fields``, unpacked, no wait lists:
        strict chaining). ``dead``: failed UAVs as ``{id, x, y, radius, alive=False, path}``
        dicts; ``deciding=False`` (the mission is over) sends an empty decision order, as the
        simulator does."""
        f = states_fields(snap, list(dead))
        t = self.stamp() if t_ns is None else int(t_ns)
        agents = [self._new(AGENT_STATE_TYPE, id=int(a["id"]), x=int(a["x"]), y=int(a["y"]),
                            radius=int(a["radius"]), alive=bool(a["alive"]),
                            path=np.asarray(a["path"], dtype=np.int32),
                            moves=np.asarray(a["moves"], dtype=np.int8))
                  for a in f["agents"]]
        none = np.zeros(0, dtype=np.uint32)
        msg = self._new(
            STATES_TYPE, header=self._header(t), step=int(f["step"]),
            decision_order=np.asarray(f["decision_order"] if deciding else [], dtype=np.uint32),
            agents=agents, width=int(f["width"]), height=int(f["height"]),
            threshold=float(f["threshold"]),
            obstacles=np.ascontiguousarray(f["obstacles"], dtype=np.uint8),
            covered=np.ascontiguousarray(f["covered"], dtype=np.uint8),
            coverage_history=np.asarray(f["coverage_history"], dtype=np.float32),
            packed=False, compressed=False, plan_epoch=int(f["plan_epoch"]), wait_count=none,
            wait_for=none)
        return self.write(STATE_TOPIC, STATES_TYPE, msg, t)

    def write_intent(self, step: int, values: ActionValues, cell: Cell, *, attempt: int = 0,
                     decision_time_ms: float = 0.0, source: Optional[str] = None,
                     plan_fingerprint: int = 0, topic: str = INTENT_TOPIC,
                     t_ns: Optional[int] = None) -> int:
        """``/swarm/intents``: UAV ``values.uav_id`` moves to ``cell`` [grid cell] at ``step``,
        with the score [Q 0..100] and reason of every candidate; ``source`` defaults to
        ``values.source``; ``decision_time_ms`` [ms] the backend's wall time;
        ``plan_fingerprint`` that of the onboard plan (0: none); ``topic`` another intent topic
        (``/swarm/intent_values``)."""
        T = self.typestore.types
        t = self.stamp() if t_ns is None else int(t_ns)
        items = []
        for (x, y), score, reason in zip(values.cells, values.scores, values.reasons):
            score = float(score)
            if not np.isfinite(score):
                raise ValueError(f"UAV {values.uav_id} step {step}: score of cell {(x, y)} is "
                                 f"{score}; scores must be finite (Q in [0, 100])")
            items.append(T[ACTION_VALUE_TYPE](x=int(x), y=int(y), score=score,
                                              reason=str(reason)))
        msg = self._new(INTENT_TYPE, header=self._header(t), step=int(step),
                        uav_id=int(values.uav_id), x=int(cell[0]), y=int(cell[1]),
                        attempt=min(int(attempt), 255),
                        source=str(source if source is not None else values.source),
                        decision_time_ms=float(decision_time_ms), values=items,
                        plan_fingerprint=int(plan_fingerprint) & 0xFFFFFFFF,
                        state_fingerprint=0)
        return self.write(topic, INTENT_TYPE, msg, t)

    def write_status(self, step: int, coverage: float, threshold: float, *,
                     steps_to_threshold: Optional[int] = None, reached: Optional[bool] = None,
                     done: bool = False,
                     alive: Iterable[int] = (), missing: Iterable[int] = (),
                     rejected: Iterable[int] = (), round_time_ms: float = 0.0,
                     plan_disagreements: int = 0, t_ns: Optional[int] = None) -> int:
        """``/swarm/status`` at ``step``: coverage C(t) and tau [fractions 0..1], the first step
        that reached tau (None: not yet), the UAV ids alive / missing / rejected in the last
        round, and the round's wall time [ms]. ``reached`` defaults to C(t) >= tau."""
        t = self.stamp() if t_ns is None else int(t_ns)
        msg = self._new(
            STATUS_TYPE, header=self._header(t), step=int(step), coverage=float(coverage),
            threshold=float(threshold), reached=bool(coverage >= threshold if reached is None else reached), done=bool(done),
            steps_to_threshold=-1 if steps_to_threshold is None else int(steps_to_threshold),
            alive=np.asarray(sorted(alive), dtype=np.uint32),
            missing=np.asarray(sorted(missing), dtype=np.uint32),
            rejected=np.asarray(sorted(rejected), dtype=np.uint32),
            round_time_ms=float(round_time_ms), plan_disagreements=int(plan_disagreements),
            coordination="ground", state_disagreements=0, resyncs=0, disagreement_rounds=0)
        return self.write(STATUS_TOPIC, STATUS_TYPE, msg, t)
