"""Read mission bags back: every step's ``AgentStates`` as the Snapshot the deciders saw
(``msg_codec.snapshot_from_states``), the intents of the step in arrival order with the values
of every candidate, and the status. The values come with the intent on ``/swarm/intents``
(older bags, headless recordings) or, where the chain's intents carry none (live swarms, to
save radio), from the same intent on ``/swarm/intent_values``. ``iter_decisions`` turns a mission into training rows.

Sources: bags with a metadata.yaml, and bags cut off by a kill (an ``.mcap`` without one),
decoded with the definitions stored in the bag. MCAP files are streamed with the ``mcap``
StreamReader (up to the cut, if cut); other storages (sqlite3) go through rosbags' AnyReader.
``read_mission`` merges every bag under a folder into one mission (rotated parts, a recovered
part and its continuation); a message seen twice (same step, and for intents same UAV and
attempt) counts once. ``read_missions`` gives one mission per bag (a ``collect`` folder).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, NamedTuple, Optional

import yaml
from rosbags.highlevel import AnyReader

from ..planners.base import ActionValues
from ..world.grid import Cell
from ..world.msg_codec import snapshot_from_states
from ..world.snapshot import Snapshot
from .recover import scan_mcap
from ..topics import INTENT_VALUES_TOPIC
from .typestore import INTENT_TOPIC, STATE_TOPIC, STATUS_TOPIC, mission_typestore

MISSION_TOPIC_NAMES = (STATE_TOPIC, INTENT_TOPIC, STATUS_TOPIC, INTENT_VALUES_TOPIC)


@dataclass(frozen=True)
class IntentRecord:
    """One ``Intent``: UAV ``uav_id`` chose ``cell`` [grid cell] for ``step`` at attempt
    ``attempt`` (0 first, k after k rejections); ``values`` scores every candidate [Q 0..100];
    ``decision_time_ms`` [ms]; ``t_ns`` the bag timestamp [ns since the epoch]."""

    step: int
    uav_id: int
    cell: Cell
    attempt: int
    source: str
    decision_time_ms: float
    values: ActionValues
    t_ns: int


@dataclass
class MissionStep:
    """Step t of a mission: the Snapshot decided on, the AgentStates message it came from
    (dead UAVs included), the intents in arrival order, and the step's MissionStatus (or
    None). The final state (mission over) has an empty decision order: no agents, no intents."""

    step: int
    snapshot: Snapshot
    states: object
    intents: list[IntentRecord] = field(default_factory=list)
    status: Optional[object] = None
    t_ns: int = 0


@dataclass
class MissionRecord:
    """A mission read from bag(s) at ``path``: ``steps`` in step order.

    sources:     the bag folders / cut ``.mcap`` files read.
    custom_data: metadata.yaml's custom_data of the complete bags (merged).
    recovered:   part of it came from a cut-off MCAP file (read up to the cut).
    orphans:     intents whose step has no state in the bags (not in ``steps``).
    """

    path: Path
    sources: list[Path]
    steps: list[MissionStep]
    custom_data: dict[str, str] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    recovered: bool = False
    orphans: list[IntentRecord] = field(default_factory=list)

    @property
    def decisions(self) -> int:
        """Intents recorded (all attempts)."""
        return sum(len(s.intents) for s in self.steps)

    @property
    def rows(self) -> int:
        """Scored (state, UAV, candidate) triples of first-attempt decisions."""
        return sum(len(r.values.cells) for r in iter_decisions(self))

    @property
    def final_status(self):
        for s in reversed(self.steps):
            if s.status is not None:
                return s.status
        return None


class DecisionRow(NamedTuple):
    """One training example: the Snapshot, the deciding UAV, the cells claimed by the UAVs
    before it in the decision order {uav id: cell}, the values of every candidate, and the
    cell it chose."""

    snapshot: Snapshot
    uav_id: int
    claimed: dict[int, Cell]
    values: ActionValues
    chosen: Cell


# ---------------------------------------------------------------------- finding bags
def find_bags(root: str | Path) -> list[Path]:
    """Every bag under ``root`` (itself included), sorted: folders with a metadata.yaml, and
    ``.mcap`` files in folders without one (cut off). Hidden folders are skipped."""
    root = Path(root)
    if root.is_file():
        if root.suffix != ".mcap":
            raise ValueError(f"{root} is not a bag: give a bag folder, a folder of bags or an "
                             ".mcap file")
        return [root]
    if not root.is_dir():
        raise FileNotFoundError(f"no bag at {root}: the path does not exist")
    found: list[Path] = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        here = Path(dirpath)
        if "metadata.yaml" in filenames:
            found.append(here)
            dirnames[:] = []          # a bag's folder holds no further bags
        else:
            found += [here / f for f in sorted(filenames) if f.endswith(".mcap")]
    return sorted(found)


def _fallback_typestore():
    """For a bag without stored definitions only (ours always store them)."""
    try:
        return mission_typestore()
    except FileNotFoundError:
        return None


def _metadata(bag_dir: Path) -> dict:
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)   # the C parser where built
    meta = yaml.load((bag_dir / "metadata.yaml").read_text(), Loader=loader) or {}
    return meta.get("rosbag2_bagfile_information") or {}


def _decoded_mcap(file: Path, wanted, out: list) -> bool:
    """Append (t_ns, topic, message) of ``file`` to ``out``; False if the file is cut off."""
    scan = scan_mcap(file)
    store = scan.typestore()
    for cid, t, data in scan.messages:
        topic = scan.topic_of(cid)
        if topic in wanted:
            out.append((t, topic, store.deserialize_cdr(data, scan.msgtype_of(cid))))
    return scan.complete


def _decoded(source: Path, wanted) -> tuple[list[tuple[int, str, object]], bool]:
    """(t_ns, topic, message object) of the mission topics of one source, and whether all of
    it was complete. MCAP files are streamed with ``mcap`` (a compiled typestore shared by
    every bag of the same definitions); other storages go through rosbags' AnyReader."""
    out: list = []
    if source.is_file():
        return out, _decoded_mcap(source, wanted, out)
    info = _metadata(source)
    files = [source / f for f in info.get("relative_file_paths") or []]
    if info.get("storage_identifier") == "mcap" and files and all(f.is_file() for f in files):
        complete = [_decoded_mcap(f, wanted, out) for f in files]
        return out, all(complete)
    with AnyReader([source], default_typestore=_fallback_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, t, raw in reader.messages(connections=conns):
            out.append((t, conn.topic, reader.deserialize(raw, conn.msgtype)))
    return out, True


def _custom_data(bag_dir: Path) -> dict[str, str]:
    return {str(k): str(v) for k, v in (_metadata(bag_dir).get("custom_data") or {}).items()}


def _values(msg) -> ActionValues:
    return ActionValues(
        uav_id=int(msg.uav_id),
        cells=tuple((int(v.x), int(v.y)) for v in msg.values),
        scores=tuple(float(v.score) for v in msg.values),
        reasons=tuple(str(v.reason) for v in msg.values),
        source=str(msg.source))


def read_mission(path: str | Path) -> MissionRecord:
    """The mission in the bag(s) at ``path`` (a bag folder, a folder of bags, or an .mcap
    file), merged in time order."""
    path = Path(path)
    sources = find_bags(path)
    if not sources:
        raise FileNotFoundError(f"no bag under {path}: expected a folder with metadata.yaml "
                                "and an .mcap file, or a folder of such bags")
    wanted = set(MISSION_TOPIC_NAMES)
    messages = []
    custom: dict[str, str] = {}
    recovered = False
    for src in sources:
        try:
            if src.is_dir():
                custom.update(_custom_data(src))
            decoded, complete = _decoded(src, wanted)
            recovered |= not complete
            for t, topic, msg in decoded:
                messages.append((t, len(messages), topic, msg))
        except Exception as e:  # noqa: BLE001 - name the bag that could not be read
            raise ValueError(f"cannot read bag {src}: {e}") from e
    messages.sort(key=lambda m: (m[0], m[1]))
    counts = {t: 0 for t in MISSION_TOPIC_NAMES}
    steps: dict[int, MissionStep] = {}
    statuses: dict[int, tuple[int, object]] = {}
    intents: list[IntentRecord] = []
    seen_intents: set[tuple[int, int, int]] = set()
    valued: dict[tuple[int, int, int], ActionValues] = {}
    for t, _, topic, msg in messages:
        step = int(msg.step)
        if topic == STATE_TOPIC:
            if step not in steps:        # a repeated state (merged parts) counts once
                steps[step] = MissionStep(step, snapshot_from_states(msg), msg, t_ns=t)
                counts[topic] += 1
        elif topic == INTENT_TOPIC:
            key = (step, int(msg.uav_id), int(msg.attempt))
            if key in seen_intents:
                continue
            seen_intents.add(key)
            intents.append(IntentRecord(step, int(msg.uav_id), (int(msg.x), int(msg.y)),
                                        int(msg.attempt), str(msg.source),
                                        float(msg.decision_time_ms), _values(msg), t))
            counts[topic] += 1
        elif topic == INTENT_VALUES_TOPIC:
            key = (step, int(msg.uav_id), int(msg.attempt))
            if key not in valued:
                valued[key] = _values(msg)
                counts[topic] += 1
        else:
            if step not in statuses:
                counts[topic] += 1
            statuses[step] = (t, msg)    # the last one of a step wins (the final "done")
    orphans = []
    for k, rec in enumerate(intents):
        extra = valued.get((rec.step, rec.uav_id, rec.attempt))
        if extra is not None and not rec.values.cells:
            rec = intents[k] = IntentRecord(rec.step, rec.uav_id, rec.cell, rec.attempt,
                                            rec.source, rec.decision_time_ms, extra, rec.t_ns)
        if rec.step in steps:
            steps[rec.step].intents.append(rec)
        else:
            orphans.append(rec)
    for step, (_, msg) in statuses.items():
        if step in steps:
            steps[step].status = msg
    return MissionRecord(path, sources, [steps[k] for k in sorted(steps)], custom, counts,
                         recovered, orphans)


def read_missions(root: str | Path) -> Iterator[MissionRecord]:
    """One MissionRecord per bag under ``root`` (e.g. a ``collect`` folder: one per episode)."""
    for src in find_bags(root):
        yield read_mission(src)


# ---------------------------------------------------------------------- training rows
def iter_decisions(record: MissionRecord, attempts: str = "first") -> Iterator[DecisionRow]:
    """The decisions of every step in decision order, each with the cells of the UAVs before
    it in that order (what the decider was told was claimed). An intent recorded without
    values (a live drone that did not publish them) claims its cell but gives no row.

    attempts: ``first`` uses each UAV's first intent of the step (attempt 0), as decided in
              the chain; ``final`` its last one (after corrective re-queries), with the earlier
              UAVs' final cells as claims. UAVs not in the step's decision order are skipped.
    """
    if attempts not in ("first", "final"):
        raise ValueError(f"attempts must be 'first' or 'final', got {attempts!r}")
    for step in record.steps:
        snap = step.snapshot
        if not snap.agents:
            continue
        chosen: dict[int, IntentRecord] = {}
        for rec in step.intents:                     # arrival order
            if rec.uav_id not in snap.by_id:
                continue
            if attempts == "final":
                chosen[rec.uav_id] = rec
            elif rec.attempt == 0 and rec.uav_id not in chosen:
                chosen[rec.uav_id] = rec
        claimed: dict[int, Cell] = {}
        for uid in snap.order:
            rec = chosen.get(uid)
            if rec is None:
                continue        # no intent (missing in the round): nothing to learn from
            if rec.values.cells:
                yield DecisionRow(snap, uid, dict(claimed), rec.values, rec.cell)
            claimed[uid] = rec.cell
